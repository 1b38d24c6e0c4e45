"""Drawings of plans in 3D (matplotlib, Agg): the UVMS -- hull, link capsules, thrusters
(failed ones marked) -- with the environment (obstacles, seabed) and the end-effector
path, at chosen instants (:func:`draw_instants`), as a posture strip of several methods
(:func:`posture_strip`, used by the comparison report) and as an animation
(:func:`animate_plan`, ``.gif`` or ``.mp4``). ``uvms-plan show`` is the command line.

:mod:`planner.drawing.pose` holds the numbers (kinematics and meshes, no matplotlib);
:mod:`planner.drawing.scene` draws one instant.
"""

from planner.drawing.animate import ANIMATION_FORMATS, animate_plan, frame_times
from planner.drawing.figures import STILL_FORMATS, draw_instants, posture_strip
from planner.drawing.pose import Pose, PoseModel
from planner.drawing.scene import Scene, instants

__all__ = [
    "ANIMATION_FORMATS",
    "STILL_FORMATS",
    "Pose",
    "PoseModel",
    "Scene",
    "animate_plan",
    "draw_instants",
    "frame_times",
    "instants",
    "posture_strip",
]

"""What a drawing of the UVMS needs at one instant, in NED numbers (no matplotlib here).

:class:`PoseModel` gives, for a configuration ``q``, the vehicle's rotation and position,
every link as the capsule the collision model checks (radius ``r_i`` around the segment
from its joint to ``L_i`` along the link frame's +x axis, as in :mod:`models.geometry`),
the end-effector and the thrusters (position and unit direction in NED), and the hull's
surface (:func:`hull_surface`, from the mesh helpers of :mod:`models.meshes`, which this
module re-exports), all in NED [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.kinematics import KinematicChain
from models.meshes import box_faces, capsule_mesh, cylinder_mesh, ellipsoid_mesh, yaw_matrix
from models.robot import HullShape, Robot

__all__ = [
    "Pose",
    "PoseModel",
    "box_faces",
    "capsule_mesh",
    "cylinder_mesh",
    "ellipsoid_mesh",
    "hull_surface",
    "yaw_matrix",
]


@dataclass(frozen=True)
class Pose:
    """The UVMS at one configuration, NED [m].

    Attributes
    ----------
    R_nb : (3, 3)
        Body-to-NED rotation of the vehicle.
    p_nb : (3,)
        Vehicle origin.
    links : (n, 2, 3)
        Start (joint) and end of every link's capsule axis.
    radii : (n,)
        Link capsule radii [m].
    ee : (3,)
        End-effector position.
    thruster_positions, thruster_directions : (p_t, 3)
        Thruster positions and unit thrust directions.
    """

    R_nb: np.ndarray
    p_nb: np.ndarray
    links: np.ndarray
    radii: np.ndarray
    ee: np.ndarray
    thruster_positions: np.ndarray
    thruster_directions: np.ndarray

    def points(self) -> np.ndarray:
        """(m, 3) points that bound the drawing of the arm: link ends and the end-effector."""
        return np.vstack([self.links.reshape(-1, 3), self.ee[None, :], self.p_nb[None, :]])


class PoseModel:
    """Forward kinematics of one robot for drawings: ``model(q) -> Pose``.

    One CasADi Function ``drawing_pose(q) -> (R_nb (3x3), link ends (3 x 2n), p_ee (3))``
    built from the robot's joints (origin, fixed rotation, axis, link length) and its
    end-effector offset.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        q = ca.SX.sym("q", robot.n_dof)
        chain = KinematicChain(robot)
        frames = chain.frames(q)
        R_nb = frames.bodies[0][0]
        ends = [end for axis in chain.link_axes(frames) for end in axis]
        p_ee = chain.end_effector(frames)
        link_ends = ca.horzcat(*ends) if ends else ca.SX(3, 0)
        self.function = ca.Function(
            "drawing_pose", [q], [R_nb, link_ends, p_ee], ["q"], ["R_nb", "link_ends", "p_ee"]
        )
        self._radii = np.array([j.link.radius for j in robot.joints], dtype=float)
        self._thr_pos = np.array([t.position for t in robot.thrusters], dtype=float).reshape(-1, 3)
        self._thr_dir = np.array([t.direction for t in robot.thrusters], dtype=float).reshape(-1, 3)

    def __call__(self, q: np.ndarray) -> Pose:
        """The :class:`Pose` at ``q`` (6+n,)."""
        q = np.asarray(q, dtype=float)
        R_nb, ends, p_ee = (np.asarray(v, dtype=float) for v in self.function(q))
        n = self._radii.size
        links = ends.T.reshape(n, 2, 3) if n else np.zeros((0, 2, 3))
        p_nb = q[0:3].copy()
        return Pose(
            R_nb=R_nb,
            p_nb=p_nb,
            links=links,
            radii=self._radii,
            ee=p_ee.ravel(),
            thruster_positions=p_nb + self._thr_pos @ R_nb.T,
            thruster_directions=self._thr_dir @ R_nb.T,
        )


def hull_surface(hull: HullShape, pose: Pose, n: int = 16) -> dict:
    """The hull of ``pose`` for drawing: ``{"grid": (X, Y, Z)}`` (ellipsoid, capsule),
    ``{"faces": (6, 4, 3)}`` (box), or ``{}`` (no hull)."""
    center = pose.p_nb + pose.R_nb @ np.asarray(hull.center, dtype=float)
    if hull.kind == "ellipsoid":
        return {"grid": ellipsoid_mesh(center, pose.R_nb, hull.size, n)}
    if hull.kind == "capsule":
        half, r = float(hull.size[0]), float(hull.size[1])
        x = pose.R_nb[:, 0] * half
        return {"grid": capsule_mesh(center - x, center + x, r, n)}
    if hull.kind == "box":
        return {"faces": box_faces(center, pose.R_nb, hull.size)}
    return {}

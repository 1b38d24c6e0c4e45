"""The CasADi Functions of a closed loop: the one builder of the still-water and current
variants.

A :class:`~planner.simulation.loop.ClosedLoop` flies its plans with a plant (the perturbed
robot's dynamics, thruster model and RK4 steps, :mod:`planner.simulation.plant`) and a
controller on the nominal model (computed torque, :mod:`planner.simulation.control`, and
for the saturation law its terms, :mod:`planner.simulation.saturation`). In still water
they are built with the loop; in a current (``current=True``: every Function takes the
current ``v_c`` (3,) NED [m/s] as its last input, the plant's the true one, the
controller's the one it knows) on the loop's first run in one.
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from planner.simulation.control import build_computed_torque
from planner.simulation.plant import Plant, build_plant
from planner.simulation.saturation import build_saturation_terms

__all__ = ["LoopFunctions", "build_loop_functions"]


class LoopFunctions(NamedTuple):
    """A closed loop's Functions (still water, or ``v_c`` the last input of each): the
    plant, computed torque and, for the saturation law, its terms."""

    plant: Plant
    computed_torque: ca.Function
    saturation_terms: ca.Function | None


def build_loop_functions(
    plant_robot: Robot,
    plant_dyn: Dynamics,
    nominal: Dynamics,
    thrusters: str,
    dt: float,
    n_sub: int,
    controller: str,
    current: bool = False,
) -> LoopFunctions:
    """The plant of ``plant_robot`` (its ``plant_dyn``, the ``thrusters`` model, ``n_sub``
    RK4 steps of ``dt`` [s] per control period) and the controller on ``nominal`` (with
    the saturation law's terms when ``controller`` is ``"saturation"``), in still water or
    (``current``) with the current as the last input."""
    plant = build_plant(plant_robot, plant_dyn, thrusters, dt, n_sub, current)
    terms = None
    if controller == "saturation":
        E = np.asarray(nominal.robot.allocation_matrix)
        terms = build_saturation_terms(nominal, E, current=current)
    return LoopFunctions(plant, build_computed_torque(nominal, current=current), terms)

"""How far a plan's start is from its task, and how long the vehicle needs to take that up.

Every method starts from the measured state, which need not lie on the task: a re-plan
from a vehicle that drifted, a task that starts moving while the robot is at rest. The
NLP relaxes its end-effector band for the time the vehicle needs (its catch-up window);
the plan check (:func:`planner.violations.task_violations`) judges every method's task
error only after that time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.spatial import rpy_matrix
from planner.methods.context import PlanningContext

__all__ = ["VELOCITY_TOL", "StartMismatch", "catch_up_time", "start_mismatch", "task_window"]

#: A start velocity mismatch below this [m/s] counts as none.
VELOCITY_TOL = 1e-3


@dataclass(frozen=True)
class StartMismatch:
    """The start against the task: ``position_error`` [m] and ``velocity_mismatch``
    [m/s] of the end-effector, and the NED ``direction`` to take them up along (the
    velocity mismatch when there is one, else the position error)."""

    position_error: float
    velocity_mismatch: float
    direction: np.ndarray


def start_mismatch(ctx: PlanningContext, t: np.ndarray, ee_ref: np.ndarray) -> StartMismatch:
    """How far the start state ``ctx.q0, ctx.w0`` is from the task at ``t[0]``
    (``ee_ref[0]`` its position there, NED [m])."""
    ee0 = np.asarray(ctx.dynamics.ee_position(ctx.q0)).ravel()
    e0 = float(np.linalg.norm(ee0 - ee_ref[0]))
    v_task = np.asarray(ctx.task.velocity(t[:1]))[0]
    v_ee = np.asarray(ctx.dynamics.ee_velocity(ctx.q0, ctx.w0)).ravel()
    mismatch = v_task - v_ee
    v0 = float(np.linalg.norm(mismatch))
    direction = mismatch if v0 > VELOCITY_TOL else ee_ref[0] - ee0
    return StartMismatch(e0, v0, direction)


def task_window(
    ctx: PlanningContext, t: np.ndarray, ee_ref: np.ndarray, tolerance: float, reserve: float = 0.0
) -> float:
    """The time [s] from ``t[0]`` after which a plan must follow its task to ``tolerance``
    [m]: 0 when the start is on the task (within ``tolerance``, velocity within 1 mm/s),
    else :func:`catch_up_time` of the start's mismatch (``inf`` without authority)."""
    start = start_mismatch(ctx, t, ee_ref)
    e0, v0 = start.position_error, start.velocity_mismatch
    if e0 <= tolerance and v0 <= VELOCITY_TOL:
        return 0.0
    return catch_up_time(ctx, start.direction, e0, v0, reserve)


def catch_up_time(
    ctx: PlanningContext, direction: np.ndarray, e0: float, v0: float, reserve: float = 0.0
) -> float:
    """The time [s] the vehicle alone needs to take up a start error ``e0`` [m] and a
    velocity mismatch ``v0`` [m/s] along ``direction`` (NED) at its largest acceleration
    there (bang-bang): ``(2 + sqrt 2) v0 / a + 2 sqrt(e0 / a)``, with
    ``a = sum_i |u . e_i| F_i / (u^T M_tt u)`` over the thrusters healthy at the start
    ``ctx.t[0]`` (reserve kept), ``u`` the direction in the body frame and ``M_tt`` the
    translational block of the mass matrix (rigid body, added mass and the arm). The arm
    helps, so this is an upper bound of what a plan needs (inf without authority along
    ``u``)."""
    robot, q0 = ctx.robot, ctx.q0
    norm = float(np.linalg.norm(direction))
    if norm == 0.0:
        return 0.0
    R_body_to_ned = np.asarray(rpy_matrix(*q0[3:6]), dtype=float)
    u = R_body_to_ned.T @ (direction / norm)
    healthy = robot.fault_mask(ctx.faults, float(ctx.t[0]))[: robot.n_thrusters] > 0
    lim = np.asarray(robot.actuator_limits, dtype=float)[: robot.n_thrusters]
    reach = np.maximum(np.abs(lim[:, 0]), np.abs(lim[:, 1]))
    directions = np.asarray(robot.thruster_matrix, dtype=float)[:3]
    force = float(np.sum(np.abs(u @ directions) * reach * healthy))
    force *= 1.0 - reserve
    mass = float(u @ np.asarray(ctx.dynamics.mass_matrix(q0), dtype=float)[:3, :3] @ u)
    if force <= 0.0:
        return math.inf
    a = force / mass
    return (2.0 + math.sqrt(2.0)) * v0 / a + 2.0 * math.sqrt(e0 / a)

"""``finish``: one way from a method's trajectory to a :class:`~planner.Plan`."""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.methods.base import MethodResult
from planner.methods.context import PlanningContext
from planner.metrics import plan_metrics
from planner.plan_result import Plan
from planner.violations import plan_violations

__all__ = ["finish"]


def finish(ctx: PlanningContext, method: str, result: MethodResult) -> Plan:
    """The :class:`Plan` of ``result``: end-effector paths, metrics, JSON-able stats.

    ``ee`` is the forward kinematics of ``result.q``, ``ee_ref`` the task at ``result.t``
    (which may be the method's own grid), ``stats["solve_time"]`` the time since the
    planning started [s]. ``stats["feasible"]`` is True when the plan violates nothing
    (:func:`planner.violations.plan_violations`: thrust, joint limits, collisions); then
    ``stats["status"]`` is ``"ok"``, else ``"violations"`` with ``stats["violations"]``
    saying what and when.
    """
    robot, dyn, task, t = ctx.robot, ctx.dynamics, ctx.task, result.t
    ee = np.asarray(dyn.ee_position(result.q))
    ee_ref = task.position(t)
    ee_raw = task.raw_position(t)
    metrics = plan_metrics(
        t,
        result.q,
        result.w,
        result.w_dot,
        result.F,
        ee,
        ee_ref,
        robot.actuator_limits,
        robot.actuator_names,
        drag=dyn.drag_vector(result.q, result.w),
        ee_raw=ee_raw,
        joint_limits=robot.joint_limits if robot.n_joints else None,
    )
    if result.reference is not None:
        metrics["reference_error_max"] = float(
            np.linalg.norm(ee - result.reference.position(t), axis=1).max()
        )
    violations, safety = plan_violations(robot, t, result.q, result.F, ctx.environment)
    metrics.update(safety)
    stats = dict(result.stats)
    if "status" in stats and stats["status"] != "ok":
        stats["solver_status"] = stats["status"]  # e.g. IPOPT's return status
    stats = {
        **stats,
        "status": "ok" if not violations else "violations",
        "feasible": not violations,
        "violations": violations,
        "solve_time": ctx.deadline.elapsed(),
    }
    return Plan(
        t=t,
        q=result.q,
        w=result.w,
        w_dot=result.w_dot,
        F=result.F,
        ee=ee,
        ee_ref=ee_ref,
        method=method,
        robot_name=robot.name,
        task_name=task.name,
        options=_jsonable(result.options),
        faults=tuple(ctx.faults),
        stats=_jsonable(stats),
        metrics=metrics,
        ee_raw=ee_raw,
        environment=ctx.environment.as_dict(),
    )


def _jsonable(d: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out

"""``finish``: one way from a method's trajectory to a :class:`~planner.Plan`.

A plan leaves here only when every array and every metric is finite: a method whose
trajectory overflowed (an integrator gone unstable, a request at the edge of its ranges)
raises :class:`~models.errors.SolverError` naming the arrays, never an "ok" plan holding
NaN or infinities.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from models.errors import SolverError
from models.json_codec import plain
from planner.methods.base import MethodResult
from planner.methods.context import PlanningContext
from planner.metrics import hermite_midpoints, plan_metrics
from planner.plan_result import Plan
from planner.violations import plan_violations, task_violations

__all__ = ["finish"]


def finish(ctx: PlanningContext, method: str, result: MethodResult) -> Plan:
    """The :class:`Plan` of ``result``: end-effector paths, metrics, JSON-able stats.

    ``ee`` is the forward kinematics of ``result.q``, ``ee_ref`` the task at ``result.t``
    (which may be the method's own grid), ``stats["solve_time"]`` the time since the
    planning started [s]. ``stats["feasible"]`` is True when the plan violates nothing
    (:func:`planner.violations.plan_violations`: thrust, joint limits, the free surface,
    collisions at and between the nodes; :func:`planner.violations.task_violations`:
    the task); then
    ``stats["status"]`` is ``"ok"``, else ``"violations"`` with ``stats["violations"]``
    saying what and when.
    """
    robot, dyn, task, t = ctx.robot, ctx.dynamics, ctx.task, result.t
    arrays = {"t": t, "q": result.q, "w": result.w, "w_dot": result.w_dot, "F": result.F}
    _require_finite(method, arrays)
    with np.errstate(all="ignore"):  # an overflow is reported below, not as a warning
        ee = np.asarray(dyn.ee_position(result.q))
        ee_ref = task.position(t)
        ee_raw = task.raw_position(t)
        ctx.deadline.check("computing the plan's metrics")  # 0.8 s so far at 4e5 nodes
        coarse = 1 < len(t) <= BETWEEN_NODES_MAX_INTERVALS + 1  # see the constant
        q_dot = np.asarray(dyn.qdot(result.q, result.w)) if coarse else None
        metrics = _metrics(ctx, result, ee, ee_ref, ee_raw, q_dot)
    _require_finite(method, {"ee": ee, "ee_ref": ee_ref, "ee_raw": ee_raw})
    _require_finite(method, {f"metrics.{k}": v for k, v in _numbers(metrics)})
    violations, safety = plan_violations(
        robot,
        t,
        result.q,
        result.F,
        ctx.environment,
        lambda: ctx.deadline.check("checking the plan for collisions"),
        q_dot,
    )
    metrics.update(safety)
    error = np.linalg.norm(ee - ee_ref, axis=1)
    violations += task_violations(t, error, result.task_tolerance, result.task_window)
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
        options=plain(result.options),
        faults=tuple(ctx.faults),
        stats=plain(stats),
        metrics=metrics,
        ee_raw=ee_raw,
        environment=ctx.environment.as_dict(),
        task_spec=task.spec,  # shared, not copied (a samples task's spec is large)
        task_origin=np.array(task.origin, dtype=float),
    )


#: Largest grid [intervals] whose path between nodes is checked (the task error at the
#: midpoints, collisions at :func:`planner.between_nodes.between_samples`): 0.1 s at
#: 20,000 for the rates and the kinematics; a grid finer than that (a closed form at a
#: task ``dt`` of 0.5 ms over 10 s) moves so little between nodes that its nodes are its
#: path, and the check would cost seconds the service's budget does not check.
BETWEEN_NODES_MAX_INTERVALS = 20_000


def _metrics(
    ctx: PlanningContext,
    result: MethodResult,
    ee: np.ndarray,
    ee_ref: np.ndarray,
    ee_raw: np.ndarray,
    q_dot: np.ndarray | None,
) -> dict[str, Any]:
    robot, dyn, t = ctx.robot, ctx.dynamics, result.t
    drag = dyn.drag_vector(result.q, result.w, current=ctx.environment.current_ned)
    ctx.deadline.check("computing the plan's metrics")  # the drag: 0.6 s at 4e5 nodes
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
        drag=drag,
        ee_raw=ee_raw,
        joint_limits=robot.joint_limits if robot.n_joints else None,
    )
    if q_dot is not None:
        metrics["ee_error_between_max"] = _between_node_error(ctx, result, q_dot)
    if result.reference is not None:
        metrics["reference_error_max"] = float(
            np.linalg.norm(ee - result.reference.position(t), axis=1).max()
        )
    return metrics


def _between_node_error(ctx: PlanningContext, result: MethodResult, q_dot: np.ndarray) -> float:
    """Largest end-effector error [m] against the task at the interval midpoints of the
    plan's cubic Hermite interpolant (:func:`planner.metrics.hermite_midpoints`, rates
    ``q' = B(q) w``). ``ee_error_max`` holds at the nodes only; on a grid as coarse as
    the NLP's the path between them can stray further (and further still if ``q`` is
    interpolated linearly: the chord of a curved path)."""
    t = result.t
    q_mid = hermite_midpoints(t, result.q, q_dot)
    ee_mid = np.asarray(ctx.dynamics.ee_position(q_mid)).reshape(-1, 3)
    return float(np.linalg.norm(ee_mid - ctx.task.position(0.5 * (t[:-1] + t[1:])), axis=1).max())


def _numbers(tree: Any, path: str = "") -> list[tuple[str, float]]:
    """Every number in a metrics dict (nested dicts and lists), with its dotted path."""
    if isinstance(tree, dict):
        return [n for k, v in tree.items() for n in _numbers(v, f"{path}.{k}" if path else k)]
    if isinstance(tree, list | tuple):
        return [n for i, v in enumerate(tree) for n in _numbers(v, f"{path}[{i}]")]
    if isinstance(tree, int | float | np.number) and not isinstance(tree, bool):
        return [(path, float(tree))]
    return []


def _require_finite(method: str, values: dict[str, Any]) -> None:
    """Raise :class:`SolverError` naming the values (arrays or numbers) that are not finite."""
    bad = [
        name
        for name, v in values.items()
        if v is not None and not np.all(np.isfinite(np.asarray(v, dtype=float)))
    ]
    if bad:
        raise SolverError(
            f"method {method!r} produced a plan with non-finite values in {bad[:6]} (the "
            "trajectory diverged: try a smaller task dt, smaller gains or a slower task)",
            field=bad[0],
        )

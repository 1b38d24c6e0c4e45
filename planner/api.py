"""``planner.plan``: one entry point for every method, returning a :class:`Plan`."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.errors import InvalidRequestError, PlanningTimeout, UnknownNameError
from models.robot import Robot
from models.robot_file import load_robot
from planner.closed_form import (
    ClosedFormOptions,
    _DragGradient,
    resolve_closed_form,
    udmp_weights,
)
from planner.feedforward import feedforward_forces
from planner.fourier import frequency_split
from planner.metrics import plan_metrics
from planner.plan_result import Plan
from planner.tasks import Task, load_task

__all__ = ["METHODS", "plan", "resolve_start_state"]

METHODS = {
    "pseudoinverse": "conventional: straight segments with parabolic blends, Moore-Penrose",
    "udmp-closed-form": "paper's UDMP: Fourier split, weighted pseudoinverses, drag gradient",
    "udmp-nlp": "multiple-shooting NLP (IPOPT), dynamically feasible by construction",
}


def resolve_start_state(robot: Robot, start_state: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, w0)`` from ``None`` (home, at rest) or ``{"q": [...], "w": [...]}``."""
    nd = robot.n_dof
    q0 = np.array(robot.home_q, dtype=float)
    w0 = np.zeros(nd)
    if start_state is None:
        return q0, w0
    if not isinstance(start_state, dict):
        raise InvalidRequestError(
            "start_state: must be {'q': [...], 'w': [...]}", field="start_state"
        )
    unknown = set(start_state) - {"q", "w"}
    if unknown:
        raise InvalidRequestError(
            f"start_state.{sorted(unknown)[0]}: unknown key; allowed: q, w",
            field=f"start_state.{sorted(unknown)[0]}",
        )
    for key, default in (("q", q0), ("w", w0)):
        if key in start_state:
            arr = np.asarray(start_state[key], dtype=float)
            if arr.shape != (nd,) or not np.all(np.isfinite(arr)):
                raise InvalidRequestError(
                    f"start_state.{key}: must be {nd} finite numbers for robot {robot.name!r}",
                    field=f"start_state.{key}",
                )
            default[:] = arr
    if abs(q0[4]) > np.radians(80):
        raise InvalidRequestError(
            "start_state.q[4]: pitch must be within +-80 deg (Euler singularity at 90 deg)",
            field="start_state.q",
        )
    lim = robot.joint_limits
    for i in range(robot.n_joints):
        if not lim[i, 0] <= q0[6 + i] <= lim[i, 1]:
            raise InvalidRequestError(
                f"start_state.q[{6 + i}]: joint {robot.joints[i].name} at {q0[6 + i]:.4g} rad "
                f"is outside its limits [{lim[i, 0]:.4g}, {lim[i, 1]:.4g}]",
                field="start_state.q",
            )
    return q0, w0


def plan(
    robot: Robot | str,
    task: Task | str | dict,
    method: str = "udmp-closed-form",
    *,
    faults: Any = (),
    options: dict | None = None,
    start_state: dict | None = None,
    actuator_limits: Any = None,
    time_budget: float | None = None,
    dynamics: Dynamics | None = None,
) -> Plan:
    """Plan a motion of ``robot`` that makes the end-effector follow ``task``.

    Parameters
    ----------
    robot
        A :class:`models.Robot` or a preset name / robot file path.
    task
        A :class:`Task`, a task name, or a task spec dict (see :func:`planner.load_task`).
        Named tasks are offsets from the end-effector's start: they are anchored there.
    method
        ``"pseudoinverse"``, ``"udmp-closed-form"`` or ``"udmp-nlp"``.
    faults
        ``[(actuator, time_s), ...]`` (index or name): failed from that time on.
    options
        Method options (see :class:`planner.closed_form.ClosedFormOptions`, and
        ``problems.trajectory_nlp`` for ``udmp-nlp``); unknown keys are errors.
    start_state
        ``{"q": (6+n,), "w": (6+n,)}``; default ``robot.home_q`` at rest.
    actuator_limits
        Overrides: (p, 2) array or ``{name: [min, max]}``.
    time_budget
        Wall-time budget [s]; :class:`models.errors.PlanningTimeout` past it.
    dynamics
        A prebuilt :class:`models.Dynamics` for this robot (saves the build).
    """
    t_start = time.perf_counter()
    if isinstance(robot, str):
        robot = load_robot(robot)
    if actuator_limits is not None:
        robot = robot.with_actuator_limits(actuator_limits)
    if method not in METHODS:
        raise UnknownNameError(
            f"method: unknown method {method!r}; available: {list(METHODS)}", field="method"
        )
    if not isinstance(task, Task):
        task = load_task(task)
    if time_budget is not None and not (isinstance(time_budget, int | float) and time_budget > 0):
        raise InvalidRequestError(
            f"allowed_planning_time: must be > 0 s, got {time_budget!r}",
            field="allowed_planning_time",
        )
    faults = robot.normalize_faults(faults)
    q0, w0 = resolve_start_state(robot, start_state)
    dyn = dynamics if dynamics is not None else Dynamics(robot)
    p0 = np.asarray(dyn.ee_position(q0)).ravel()
    anchored = task.anchored(p0)
    t = anchored.time_grid()
    if anchored.duration < 0.1 or len(t) < 3:
        raise InvalidRequestError(
            f"task: duration {anchored.duration:.3g} s with step {anchored.dt:.3g} s gives "
            f"{len(t) - 1} interval(s); a plan needs >= 0.1 s and >= 2 intervals",
            field="task.duration",
        )

    if method == "udmp-nlp":
        from planner.nlp_method import plan_nlp

        result = plan_nlp(robot, dyn, anchored, t, q0, w0, faults, options, time_budget, t_start)
        return result

    opts = ClosedFormOptions.from_dict(options, method)
    if method == "pseudoinverse":
        # Conventional planning: a Fourier-defined (periodic) task becomes straight
        # segments with parabolic blends through its waypoints; other tasks (already
        # straight segments with trapezoidal velocity, or user samples) as given.
        reference = anchored
        if anchored.fourier is not None and anchored.waypoints is not None:
            reference = anchored.with_parabolic_blends(opts.blend_time)
        nd = robot.n_dof
        bands = [reference]
        winv = [np.ones(nd)]
        winv_all = np.ones(nd)
        drag_grad = _DragGradient(dyn, opts.drag_scale) if opts.drag_gain > 0 else None
        modal_info: dict = {}
    else:
        reference = anchored
        w1, w2, winv_all, modal = udmp_weights(robot, dyn, opts, q0)
        cutoff = opts.cutoff_hz or modal.vehicle_frequency_hz / 3.0
        low, high = frequency_split(anchored, r1=opts.r1, cutoff_hz=cutoff)
        bands = [low, high]
        winv = [w1, w2]
        drag_grad = _DragGradient(dyn, opts.drag_scale) if opts.drag_gain > 0 else None
        modal_info = {
            "vehicle_frequency_hz": modal.vehicle_frequency_hz,
            "arm_frequency_hz": modal.arm_frequency_hz,
            "weights": modal.weights.tolist(),
            "cutoff_hz": cutoff,
        }
    traj = resolve_closed_form(
        robot, dyn, bands, winv, t, q0, w0, reference, opts, winv_all, drag_grad
    )
    if time_budget is not None and time.perf_counter() - t_start > time_budget:
        raise PlanningTimeout(
            f"allowed_planning_time: {time_budget:.3g} s exceeded "
            f"({time.perf_counter() - t_start:.3g} s) by method {method!r}",
            field="allowed_planning_time",
        )
    ff = feedforward_forces(
        robot, dyn, traj.t, traj.q, traj.w, traj.w_dot, faults, saturation=opts.saturation_weights
    )
    return _finish(
        robot,
        dyn,
        anchored,
        method,
        opts.__dict__,
        faults,
        traj.t,
        traj.q,
        traj.w,
        traj.w_dot,
        ff,
        reference,
        stats={
            "status": "ok",
            "solve_time": time.perf_counter() - t_start,
            "resolve_time": traj.solve_time,
            "integration_steps": traj.steps,
            "allocation_unmet_max": ff.unmet_max,
            **modal_info,
        },
    )


def _finish(
    robot, dyn, task, method, options, faults, t, q, w, w_dot, ff, reference, stats
) -> Plan:
    ee = np.asarray(dyn.ee_position(q))
    ee_ref = task.position(t)
    drag = dyn.drag_vector(q, w)
    metrics = plan_metrics(
        t,
        q,
        w,
        w_dot,
        ff.F,
        ee,
        ee_ref,
        robot.actuator_limits,
        robot.actuator_names,
        drag=drag,
        ee_raw=task.raw_position(t),
        joint_limits=robot.joint_limits if robot.n_joints else None,
    )
    if reference is not task:
        metrics["reference_error_max"] = float(
            np.linalg.norm(ee - reference.position(t), axis=1).max()
        )
    return Plan(
        t=t,
        q=q,
        w=w,
        w_dot=w_dot,
        F=ff.F,
        ee=ee,
        ee_ref=ee_ref,
        method=method,
        robot_name=robot.name,
        task_name=task.name,
        options=_jsonable(options),
        faults=tuple(faults),
        stats=_jsonable(stats),
        metrics=metrics,
        ee_raw=task.raw_position(t),
    )


def _jsonable(d: dict) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, np.ndarray):
            v = v.tolist()
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out

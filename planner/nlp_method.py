"""``method="udmp-nlp"`` of :func:`planner.plan`: the multiple-shooting NLP as a ``Plan``.

Options (all optional; unknown keys are errors):

``intervals``
    ``N`` (default ``min(100, ceil(duration / task.dt))``): the NLP grid; the plan's grid.
``initial_guess``
    ``"ik"`` (default: the NLP's own kinematic guess), ``"udmp-closed-form"`` or
    ``"pseudoinverse"`` (that closed-form plan on the same grid, primal warm start).
``rate_limits``
    Thrust-rate limits: one number [N/s] for every actuator or a list of ``p``.
``build``
    Build-time options of :class:`problems.trajectory_nlp.NLPOptions` (``integrator``,
    ``jit``, ``solver``, ...); a change rebuilds (cached on disk by content hash).
any other key
    A solve-time setting of :class:`problems.trajectory_nlp.NLPSettings`
    (``ee_tolerance`` [m], ``roll_pitch_limit`` [rad], ``terminal_rest``, ``weights``,
    ``max_iter``, ``tol``, ...): never rebuilds.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np

from models.dynamics import Dynamics
from models.errors import InfeasibleProblemError, InvalidRequestError, PlanningTimeout
from models.robot import Robot
from planner.plan_result import Plan
from planner.tasks import Task

__all__ = ["plan_nlp"]

_GUESSES = ("ik", "udmp-closed-form", "pseudoinverse")
#: Largest end-effector velocity mismatch at t = 0 [m/s] that is handed to the solver.
_START_VELOCITY_JUMP = 0.05


def plan_nlp(
    robot: Robot,
    dyn: Dynamics,
    task: Task,
    t_task: np.ndarray,
    q0: np.ndarray,
    w0: np.ndarray,
    faults: tuple,
    options: dict | None,
    time_budget: float | None,
    t_start: float,
) -> Plan:
    """Solve the trajectory NLP for an anchored ``task`` and wrap the result as a Plan."""
    from planner import api
    from problems.trajectory import TrajectoryNLP, interval_masks

    opts = dict(options or {})
    n_default = min(100, len(t_task) - 1)
    N = opts.pop("intervals", n_default)
    if isinstance(N, bool) or not isinstance(N, int) or not 4 <= N <= 2000:
        raise InvalidRequestError(
            f"options.intervals: must be an integer in [4, 2000], got {N!r}",
            field="options.intervals",
        )
    guess = opts.pop("initial_guess", "ik")
    if guess not in _GUESSES:
        raise InvalidRequestError(
            f"options.initial_guess: must be one of {list(_GUESSES)}, got {guess!r}",
            field="options.initial_guess",
        )
    rate = opts.pop("rate_limits", None)
    build = opts.pop("build", None)
    t = np.linspace(0.0, task.duration, N + 1)
    ee_ref = task.position(t)
    masks = interval_masks(robot, faults, t)
    rate_limits = None
    if rate is not None:
        arr = (
            np.broadcast_to(np.asarray(rate, dtype=float), (robot.n_actuators,)).copy()
            if np.ndim(rate) == 0
            else np.asarray(rate, dtype=float)
        )
        if arr.shape != (robot.n_actuators,) or not np.all(arr > 0):
            raise InvalidRequestError(
                f"options.rate_limits: must be > 0 N/s, a number or {robot.n_actuators} numbers",
                field="options.rate_limits",
            )
        rate_limits = arr

    v_task = float(np.linalg.norm(task.velocity(0.0)[0]))
    v_ee = float(np.linalg.norm(dyn.ee_velocity(q0, w0)))
    hint = (
        f"the task starts moving at {v_task:.3g} m/s while the end-effector starts at "
        f"{v_ee:.3g} m/s; plan a task with a smooth start "
        '(e.g. {"name": "square", "params": {"ramp": true}}) or give a matching '
        "start_state.w"
    )
    if abs(v_task - v_ee) > _START_VELOCITY_JUMP:
        # A velocity jump at t = 0 needs an impulse: refuse before spending an IPOPT run.
        raise InfeasibleProblemError(f"task: {hint}", field="task")
    warm = None
    if guess != "ik":
        grid_task = _on_grid(task, N)
        warm = api.plan(
            robot,
            grid_task,
            method=guess,
            faults=faults,
            start_state={"q": q0, "w": w0},
            dynamics=dyn,
        )
    nlp = TrajectoryNLP.build(robot, N, build)
    remaining = None
    if time_budget is not None:
        remaining = time_budget - (time.perf_counter() - t_start)
        if remaining <= 0:
            raise PlanningTimeout(
                f"allowed_planning_time: {time_budget:.3g} s used up before the solve "
                f"(build {nlp.build_time:.3g} s)",
                field="allowed_planning_time",
            )
    try:
        res = nlp.solve(
            t,
            ee_ref,
            q0,
            w0,
            masks,
            robot.actuator_limits,
            warm_start=warm,
            max_wall_time=remaining,
            settings=opts or None,
            rate_limits=rate_limits,
        )
    except InfeasibleProblemError as exc:
        if abs(v_task - v_ee) > 1e-3:
            new = InfeasibleProblemError(f"{exc.message}. Hint: {hint}", field=exc.field)
            if hasattr(exc, "result"):
                new.result = exc.result
            raise new from exc
        raise
    stats = {
        **res.stats(),
        "intervals": N,
        "initial_guess": guess,
        "cache": getattr(nlp, "cache_hit", ""),
        "plan_time": time.perf_counter() - t_start,
    }
    stats["solve_time"] = time.perf_counter() - t_start
    ff = SimpleNamespace(F=np.asarray(res.F))
    return api._finish(
        robot,
        dyn,
        task,
        "udmp-nlp",
        {
            "intervals": N,
            "initial_guess": guess,
            **({"rate_limits": rate_limits.tolist()} if rate_limits is not None else {}),
            **opts,
        },
        faults,
        t,
        np.asarray(res.q),
        np.asarray(res.w),
        np.asarray(res.w_dot),
        ff,
        task,
        stats,
    )


def _on_grid(task: Task, N: int) -> Task:
    """The same task with a suggested step giving exactly ``N`` intervals."""
    from dataclasses import replace

    return (
        replace(task, dt=task.duration / N * (1 + 1e-12)) if math.isfinite(task.duration) else task
    )

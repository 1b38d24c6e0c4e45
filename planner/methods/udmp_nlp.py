"""``udmp-nlp``: the multiple-shooting trajectory NLP (:class:`problems.TrajectoryNLP`).

Thrust inside its limits, failed actuators at zero, rate limits, joint and roll/pitch
limits hold by construction; the frequency split is recast as a frequency-weighted
acceleration + vehicle-jerk penalty, plus drag, effort and smoothness terms. Options:
:class:`planner.requests.options.NLPMethodOptions`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.errors import InfeasibleProblemError, InvalidRequestError, PlanningTimeout, SolverError
from planner.methods._nlp_replan import (
    REPLAN_SETTINGS,
    WARM_REPLAN_SETTINGS,
    horizon_intervals,
    reallocated_start,
)
from planner.methods._nlp_start import cold_start
from planner.methods.base import MethodResult, PlanningMethod
from planner.methods.catch_up import VELOCITY_TOL, catch_up_time, start_mismatch
from planner.methods.context import PlanningContext
from planner.requests.environment import Environment
from planner.requests.options import NLPMethodOptions
from planner.tasks import Task
from planner.tasks.spectrum import acceleration_bandwidth, grid_resolution, intervals_to_resolve
from problems.trajectory.bounds import start_heading_band
from problems.trajectory.options import NLPOptions

__all__ = ["DEFAULT_INTERVALS", "UDMPNLP", "default_intervals", "named_task_intervals"]

#: Largest end-effector velocity mismatch at t = 0 [m/s] that is handed to the solver.
_START_VELOCITY_JUMP = 0.05


#: The default ``intervals``: what resolves the task (:func:`grid_resolution`, 5 nodes per
#: period of its acceleration bandwidth), but at least the first and at most the second
#: (and never more than the task's own grid).
DEFAULT_INTERVALS = (100, 200)


def default_intervals(task: Task, t: np.ndarray, bandwidth: float | None = None) -> int:
    """The default NLP grid ``N`` for ``task`` over its grid ``t`` [s] (see
    :data:`DEFAULT_INTERVALS`; ``bandwidth`` [Hz] over ``t``'s span when already known):
    100 for the circle and the line, 185 for the ramped square (its 2.96 Hz content), 150
    for the paper's 10 s square, 115 for ODIN's 400 s task.

    >>> from planner.tasks import load_task
    >>> square = load_task("square", ramp=True)
    >>> default_intervals(square, square.time_grid())
    185
    """
    t = np.asarray(t, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    f = acceleration_bandwidth(task, t0, t1) if bandwidth is None else bandwidth
    lo, hi = DEFAULT_INTERVALS
    return min(len(t) - 1, max(lo, min(intervals_to_resolve(f, t1 - t0), hi)))


def named_task_intervals() -> list[int]:
    """The default grids (:func:`default_intervals`) of the named tasks, as named and,
    where they take ``ramp``, ramped: 100 (circle, line), 115 (ODIN), 150 (square), 185
    (ramped square; its mid-task re-plans take 100, :mod:`planner.methods._nlp_replan`).
    The builds a planning service loads before its first request."""
    from planner.tasks import list_tasks, load_task, task_parameters

    tasks = [load_task(name) for name in list_tasks()]
    tasks += [load_task(n, ramp=True) for n in list_tasks() if "ramp" in task_parameters(n)]
    return sorted({default_intervals(task, task.time_grid()) for task in tasks})


class UDMPNLP(PlanningMethod):
    """The multiple-shooting NLP (IPOPT), dynamically feasible by construction."""

    name = "udmp-nlp"
    description = "multiple-shooting NLP (IPOPT), dynamically feasible by construction"
    options_type = NLPMethodOptions
    holds_gil = False  # IPOPT releases the GIL while it solves

    def replan_options(
        self,
        options: NLPMethodOptions,
        *,
        span: float,
        step: float,
        heading: float,
        warm: bool,
    ) -> NLPMethodOptions:
        """A length class for ``intervals``, the first plan's heading band, the re-plan
        solver settings (:mod:`planner.methods._nlp_replan`), where ``options`` leave
        them unset."""
        given = options.model_dump(exclude_unset=True, by_alias=True)
        changes = {
            "intervals": horizon_intervals(span, step),
            "heading_center": heading,
            **REPLAN_SETTINGS,
            **(WARM_REPLAN_SETTINGS if warm else {}),
        }
        return options.parse({**changes, **given}, "options")  # what was given wins

    def plan(self, ctx: PlanningContext, options: NLPMethodOptions) -> MethodResult:
        from problems.allocation.holding import HoldingLoad
        from problems.trajectory import TrajectoryNLP, interval_masks
        from problems.trajectory.diagnosis import check_request_authority

        robot, task = ctx.robot, ctx.task
        bandwidth = acceleration_bandwidth(task, float(ctx.t[0]), float(ctx.t[-1]))
        N = options.intervals or default_intervals(task, ctx.t, bandwidth)
        rate_limits = self._rate_limits(options.rate_limits, robot.n_actuators)
        t = np.linspace(ctx.t[0], ctx.t[-1], N + 1)  # task time (a re-plan starts later)
        ee_ref = task.position(t)
        masks = interval_masks(robot, ctx.faults, t)
        hint = self._start_hint(ctx)
        grid = grid_resolution(task, t, bandwidth)
        catch_up = _catch_up(ctx, t, ee_ref, options)
        if catch_up is None and hint is not None and hint[0] > _START_VELOCITY_JUMP:
            # A velocity jump at t = 0 needs an impulse: refuse before spending an IPOPT run.
            raise InfeasibleProblemError(f"task: {hint[1]}", field="task")
        # What needs no NLP is refused before its build (a cache miss compiles for seconds)
        # and before the re-plan's start or the closed-form guess are computed.
        holding = check_request_authority(
            ctx.dynamics,
            ctx.q0,
            masks,
            t,
            robot.actuator_limits,
            ctx.environment.current_ned,  # None in still water (or zero)
            options.thrust_reserve,
            options.heading_band,
            options.heading_center,
        )
        checked: HoldingLoad | bool = True if holding is None else holding
        settings, start = options, None
        if ctx.warm_start is not None:  # a re-plan: the plan it replaces
            warm = reallocated_start(
                ctx.warm_start,
                robot,
                ctx.dynamics,
                ctx.faults,
                t[0],
                options.thrust_reserve,
                ctx.environment.current_ned,
            )
        else:  # a cold plan: the closed form's kinematics (planner.methods._nlp_start)
            nodes = grid.nodes_per_period
            start = cold_start(ctx, task, t, options, nodes)
            warm, settings = start.warm, start.settings
        nlp = TrajectoryNLP.build(robot, N, _build_options(options.build, ctx.environment))
        ctx.deadline.check(f"before the NLP solve (build {nlp.build_time:.3g} s)")
        # the request's own limit, or what is left of its budget when that is shorter
        by_budget = ctx.deadline.budget is not None and ctx.deadline.remaining() < (
            options.max_wall_time
        )
        limit = ctx.deadline.remaining() if by_budget else None
        try:
            res = nlp.solve(
                t,
                ee_ref,
                ctx.q0,
                ctx.w0,
                masks,
                robot.actuator_limits,
                warm_start=warm,
                max_wall_time=limit,
                settings=settings,
                rate_limits=rate_limits,
                environment=ctx.environment.as_dict(),
                ee_tolerance=None if catch_up is None else catch_up.tolerance,
                current=ctx.environment.current_ned,
                prechecked=checked,
            )
        except PlanningTimeout as exc:  # name the request's field that ran out
            field = "allowed_planning_time" if by_budget else "options.max_wall_time"
            message = exc.message
            if by_budget and message.startswith("max_wall_time: "):
                message = "allowed_planning_time: " + message[len("max_wall_time: ") :]
            raise PlanningTimeout(message, field=field, result=exc.result) from exc
        except SolverError as exc:
            if exc.field in NLPMethodOptions.model_fields:  # e.g. max_iter
                raise SolverError(
                    exc.message, field=f"options.{exc.field}", result=exc.result
                ) from exc
            raise
        except InfeasibleProblemError as exc:
            if hint is not None and hint[0] > 1e-3:
                raise InfeasibleProblemError(
                    f"{exc.message}. Hint: {hint[1]}", field=exc.field, result=exc.result
                ) from exc
            raise
        guess = options.initial_guess if start is None else start.guess
        ran = {
            **options.given(),
            "intervals": N,
            "initial_guess": guess,
            **({"rate_limits": rate_limits.tolist()} if rate_limits is not None else {}),
        }
        stats = {
            **res.stats(),
            "intervals": N,
            "initial_guess": guess,
            **({"start": start.stats()} if start is not None else {}),
            "cache": getattr(nlp, "cache_hit", ""),
            "compiled": bool(getattr(nlp, "compiled", True)),
            "grid": grid.as_dict(),
        }
        heading = start_heading_band(
            ctx.dynamics, ctx.q0, ctx.w0, options.heading_center, options.heading_band
        )
        if heading.excess > 0.0:  # a start outside the band: planned back into it
            stats["heading_escape"] = {
                "start_offset": heading.start_offset,
                "outward_rate": heading.outward_rate,
                "band": heading.band,
                "excess": heading.excess,
                "back_after": heading.back_after(),
            }
        if catch_up is not None:
            ee = np.asarray(ctx.dynamics.ee_position(np.asarray(res.q)))
            err = np.linalg.norm(ee - ee_ref, axis=1)
            after = t - t[0] >= catch_up.window - 1e-12
            stats["catch_up"] = {
                "window": catch_up.window,
                "asked": catch_up.asked,
                "vehicle_catch_up_time": catch_up.needed,
                "start_error": catch_up.start_error,
                "velocity_mismatch": catch_up.velocity_mismatch,
                "ee_error_max_in_window": float(err[~after].max()),
                "ee_error_max_after": float(err[after].max()) if after.any() else None,
            }
        return MethodResult(
            t=t,
            q=np.asarray(res.q),
            w=np.asarray(res.w),
            w_dot=np.asarray(res.w_dot),
            F=np.asarray(res.F),
            options=ran,
            stats=stats,
            task_tolerance=options.ee_tolerance,
            task_window=0.0 if catch_up is None else catch_up.window,
        )

    @staticmethod
    def _rate_limits(rate: float | list[float] | None, p: int) -> np.ndarray | None:
        if rate is None:
            return None
        arr = (
            np.broadcast_to(np.asarray(rate, dtype=float), (p,)).copy()
            if np.ndim(rate) == 0
            else np.asarray(rate, dtype=float)
        )
        if arr.shape != (p,):
            raise InvalidRequestError(
                f"options.rate_limits: must be > 0 N/s, a number or {p} numbers",
                field="options.rate_limits",
            )
        return arr

    @staticmethod
    def _start_hint(ctx: PlanningContext) -> tuple[float, str] | None:
        """``(|v_task - v_ee|, hint)`` at the start ``ctx.t[0]``, or None when both match
        to 1e-3 m/s."""
        v_task = float(np.linalg.norm(ctx.task.velocity(ctx.t[0])[0]))
        v_ee = float(np.linalg.norm(ctx.dynamics.ee_velocity(ctx.q0, ctx.w0)))
        jump = abs(v_task - v_ee)
        if jump <= 1e-3:
            return None
        return jump, (
            f"the task starts moving at {v_task:.3g} m/s while the end-effector starts at "
            f"{v_ee:.3g} m/s; plan a task with a smooth start "
            '(e.g. {"name": "square", "params": {"ramp": true}}) or give a matching '
            "start_state.w"
        )


@dataclass(frozen=True)
class CatchUp:
    """The relaxed end-effector band of a start off the task (see
    :class:`~planner.requests.options.NLPMethodOptions` ``catch_up_window``)."""

    window: float
    start_error: float
    velocity_mismatch: float
    tolerance: np.ndarray
    asked: float
    needed: float


def _catch_up(
    ctx: PlanningContext, t: np.ndarray, ee_ref: np.ndarray, options: NLPMethodOptions
) -> CatchUp | None:
    """The band ``ee_tolerance + (e_0 + v_0 T_c) (1 - (t - t_0) / T_c)^2`` on
    ``t - t_0 < T_c`` (``t_0 = t[0]``, later than 0 for a re-plan) when the start is off
    the task by more than the tolerance or 1e-3 m/s, else None."""
    asked = float(options.catch_up_window)
    if asked <= 0.0:
        return None
    start = start_mismatch(ctx, t, ee_ref)
    e0, v0 = start.position_error, start.velocity_mismatch
    if e0 <= options.ee_tolerance and v0 <= VELOCITY_TOL:
        return None
    needed = catch_up_time(ctx, start.direction, e0, v0, options.thrust_reserve)
    window = max(asked, needed)
    s = np.clip(1.0 - (t - t[0]) / window, 0.0, None)
    tolerance = options.ee_tolerance + (e0 + v0 * window) * s**2
    return CatchUp(window, e0, v0, tolerance, asked, needed)


def _slots(n: int) -> int:
    """Obstacle slots of a build for ``n`` obstacles of one kind: 0, 1, 2, 4 or 8 (a few
    builds serve every request; each is compiled once and cached)."""
    return 0 if n == 0 else 1 << (n - 1).bit_length()


def _build_options(build: NLPOptions | None, environment: Environment) -> NLPOptions:
    """The request's build options with the seabed rows, obstacle slots and current
    parameter its environment needs (unless the request set them itself)."""
    build = build or NLPOptions()
    given = build.model_fields_set
    changes = {
        "current": environment.current_ned is not None,
        "seabed_rows": environment.seabed is not None,
        **{f"{kind}_slots": _slots(n) for kind, n in environment.counts().items()},
    }
    return build.replaced(**{k: v for k, v in changes.items() if k not in given})

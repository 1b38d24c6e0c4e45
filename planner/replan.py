"""``planner.replan``: a new plan for the rest of a task, from a measured state, after a fault.

A mission learns of a fault when it happens. It then holds the vehicle's measured state
(off the plan by noise and the fault's transient) and knows which actuators are gone;
:func:`replan` plans the same task from that instant ``t_now`` to its end, with the new
fault set (actuators failed at or before ``t_now`` are zero from the start):

* the task keeps its place in the world (the anchor of the plan it replaces,
  ``plan.task_origin``), so the end-effector rejoins the same path; ``plan.t`` is in
  task time and starts at ``t_now``; ``plan.q[0]``, ``plan.w[0]`` are the given state;
* ``udmp-nlp`` relaxes its end-effector band over the catch-up window when the state is
  off the task (its ``catch_up_window`` option, measured from ``t_now``), warm-starts
  from the plan it replaces and re-uses its builds (:mod:`planner.methods._nlp_replan`:
  horizon length classes, the warm start, the solver settings of a re-plan, measured);
* the closed forms start their integration from the given state as they are.

``previous`` is a :class:`~planner.Plan` or, when no plan exists (a service that no
longer holds it), a :class:`TaskAnchor`: the robot, the task and where it is placed.
``plan.stats["replan"]`` says what happened: the instant, what it started from, the
warm start, the horizon, the start error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.dynamics_cache import shared_dynamics
from models.errors import InfeasibleProblemError, InvalidRequestError, PlanningTimeout, SolverError
from models.robot import Robot
from models.robot_file import load_robot
from planner.api import resolve_start_state
from planner.finish import finish
from planner.methods.context import Deadline, PlanningContext
from planner.methods.registry import get_method
from planner.plan_result import Plan
from planner.requests import Environment, PlanRequest
from planner.tasks import Task, load_task
from planner.violations import require_clear_start

__all__ = ["MIN_REPLAN_SPAN", "TaskAnchor", "replan", "replan_request", "task_fingerprint"]

#: Shortest horizon a re-plan covers [s] (the shortest plan, see ``planner.plan``).
MIN_REPLAN_SPAN = 0.1
#: A measured end-effector further than this from the task [m] is named in a re-plan's
#: solver or infeasibility error (a wrong ``origin`` is the likelier cause).
FAR_START = 1.0


@dataclass(frozen=True)
class TaskAnchor:
    """A task placed in the world, to re-plan without a plan of it.

    Attributes
    ----------
    robot
        A :class:`models.Robot` (with any actuator-limit overrides) or a preset name.
    task
        A :class:`~planner.Task`, a task name or a task spec dict.
    origin
        (3,) NED position [m] the task's offsets are placed at (``plan.task_origin`` of
        the lost plan; ``plan.ee_ref[0]`` of a plan that started at the task's start).
    method
        The method to re-plan with when :func:`replan` is not told one.
    options
        Its options.
    environment
        Seabed, obstacles and clearance (the dict of :class:`planner.requests.Environment`).
    heading
        The yaw [rad] the heading band is centred on (the first plan's start yaw); None:
        the given state's yaw.
    """

    robot: Robot | str
    task: Task | str | dict
    origin: Any
    method: str = "udmp-closed-form"
    options: Any = None
    environment: Any = None
    heading: float | None = None


@dataclass(frozen=True)
class _Source:
    """What a re-plan takes from ``previous``."""

    robot: Robot
    task: Task  # anchored
    method: str
    options: Any
    environment: Any
    heading: float | None
    step: float  # the grid step of the plan replaced [s]
    plan: Plan | None


def replan(
    previous: Plan | TaskAnchor,
    t_now: float,
    state: Any,
    *,
    faults: Any = (),
    method: str | None = None,
    options: Any = None,
    time_budget: float | None = None,
    robot: Robot | None = None,
    dynamics: Dynamics | None = None,
    task: Task | str | dict | None = None,
    environment: Any = None,
) -> Plan:
    """Plan the rest of ``previous``'s task from ``state`` at task time ``t_now``.

    Parameters
    ----------
    previous
        The plan being replaced (task time; it must record its task: ``task_spec`` and
        ``task_origin``, as every plan of this version does), or a :class:`TaskAnchor`.
    t_now
        Task time [s] of ``state``, at least ``previous.t[0]`` and at least 0.1 s before
        the task's end.
    state
        The measured state ``{"q": (6+n,), "w": (6+n,)}`` [m, rad; m/s, rad/s] (``w``
        default rest), inside the joint and pitch limits.
    faults
        ``[(actuator, time [s]), ...]`` in task time, the whole fault set now known
        (those at or before ``t_now`` are failed from the start of the new plan).
    method
        Default the previous plan's (or the anchor's) method.
    options
        The method's options; default the previous plan's when the method is the same
        (without the horizon and the settings a re-plan chose for itself).
    time_budget
        Wall-time budget [s] (:class:`~models.errors.PlanningTimeout` past it).
    robot
        The robot with the same actuator-limit overrides as the previous plan (default
        ``load_robot(previous.robot_name)``).
    dynamics
        Its prebuilt :class:`models.Dynamics`.
    task
        The task (default ``previous.task_spec``); it is placed at
        ``previous.task_origin``.
    environment
        Default the previous plan's.

    Returns
    -------
    Plan
        On ``t_now .. task.duration``; ``stats["replan"]``: ``t``, ``previous``
        (``"plan"`` or ``"anchor"``), ``warm_start`` (the NLP's start: ``"primal"``,
        ``"none"``; ``"n/a"`` for the closed forms), ``intervals``, ``start_error`` [m]
        (end-effector to task at ``t_now``), ``origin``, ``heading``,
        ``options_set`` (the options the re-plan chose itself).

    Raises
    ------
    InvalidRequestError
        ``t_now`` outside the task or before the previous plan; a malformed ``state``; a
        plan that does not record its task.
    """
    deadline = Deadline(time_budget)
    src = _source(previous, robot, task)
    t_now = _check_time(t_now, src)
    if state is None:
        raise InvalidRequestError("state: the measured state {'q', 'w'} is required", field="state")
    q0, w0 = resolve_start_state(src.robot, state)
    faults = src.robot.normalize_faults(faults)
    name = method or src.method
    chosen = get_method(name)
    if options is None and src.plan is not None and name == src.plan.method:
        options = _inherited_options(src.plan)
    elif options is None and src.plan is None and name == src.method:
        options = src.options
    opts = chosen.options(options)
    span = src.task.duration - t_now
    heading = float(q0[5]) if src.heading is None else src.heading
    warm = src.plan is not None
    tuned = chosen.replan_options(opts, span=span, step=src.step, heading=heading, warm=warm)
    env = Environment.parse(src.environment if environment is None else environment, "environment")
    dyn = dynamics if dynamics is not None else shared_dynamics(src.robot)
    require_clear_start(src.robot, t_now, q0, env)
    ctx = PlanningContext(
        src.robot,
        dyn,
        src.task,
        _grid(src.task, t_now),
        q0,
        w0,
        tuple(faults),
        deadline,
        env,
        warm_start=src.plan,
    )
    ee0 = np.asarray(dyn.ee_position(q0)).ravel()
    start_error = float(np.linalg.norm(ee0 - src.task.position(t_now)[0]))
    try:
        result = chosen.plan(ctx, tuned)
    except (SolverError, InfeasibleProblemError) as exc:
        if isinstance(exc, PlanningTimeout) or start_error <= FAR_START:
            raise
        raise type(exc)(  # a start far off the task is the likelier cause: say so
            f"{exc.message} (the measured end-effector is {start_error:.4g} m from the task "
            f"at t = {t_now:g} s, whose origin is "
            f"{np.round(np.asarray(src.task.origin, dtype=float), 3).tolist()} m: is the "
            "origin right?)",
            field=exc.field,
            result=exc.result,
        ) from exc
    deadline.check(f"by method {name!r}")
    info = {
        "t": t_now,
        "previous": "plan" if warm else "anchor",
        "warm_start": result.stats.get("warm_start", "n/a"),
        "intervals": len(result.t) - 1,
        "start_error": start_error,
        "origin": np.asarray(src.task.origin, dtype=float).tolist(),
        "heading": heading,
        "options_set": sorted(set(tuned.model_fields_set) - set(opts.model_fields_set)),
    }
    result = replace(result, stats={**result.stats, "replan": info})
    return finish(ctx, name, result)


def _source(previous: Plan | TaskAnchor, robot: Robot | None, task: Any) -> _Source:
    """The robot, anchored task, method, options, environment and heading of
    ``previous`` (``robot``, ``task``: the caller's overrides)."""
    if isinstance(previous, TaskAnchor):
        bot = robot or (
            previous.robot if isinstance(previous.robot, Robot) else load_robot(previous.robot)
        )
        spec = previous.task if task is None else task
        loaded = spec if isinstance(spec, Task) else load_task(spec)
        return _Source(
            bot,
            loaded.anchored(_origin(previous.origin, "previous.origin")),
            previous.method,
            previous.options,
            previous.environment,
            previous.heading,
            float(loaded.dt),
            None,
        )
    if not isinstance(previous, Plan):
        raise InvalidRequestError(
            f"previous: must be a Plan or a TaskAnchor, got {type(previous).__name__}",
            field="previous",
        )
    bot = robot or load_robot(previous.robot_name)
    if bot.name != previous.robot_name or bot.n_dof != previous.q.shape[1]:
        raise InvalidRequestError(
            f"robot: {bot.name!r} cannot re-plan a plan of robot {previous.robot_name!r}",
            field="robot",
        )
    spec = task if task is not None else (previous.task_spec or None)
    if spec is None or previous.task_origin is None:
        raise InvalidRequestError(
            "previous: the plan does not record its task (task_spec, task_origin: a plan "
            "file of an earlier version); pass task= and re-plan from a TaskAnchor",
            field="previous",
        )
    loaded = spec if isinstance(spec, Task) else load_task(spec)
    heading = (previous.stats.get("replan") or {}).get("heading")
    return _Source(
        bot,
        loaded.anchored(_origin(previous.task_origin, "previous.task_origin")),
        previous.method,
        previous.options,
        previous.environment,
        float(previous.q[0, 5]) if heading is None else float(heading),
        float(np.median(np.diff(previous.t))),
        previous,
    )


def _origin(value: Any, field: str) -> np.ndarray:
    origin = np.asarray(value, dtype=float)
    if origin.shape != (3,) or not np.all(np.isfinite(origin)):
        raise InvalidRequestError(f"{field}: must be a finite [x, y, z] position [m]", field=field)
    return origin


def _check_time(t_now: Any, src: _Source) -> float:
    """``t_now`` as a float inside the task (and not before the previous plan)."""
    number = isinstance(t_now, int | float | np.number) and not isinstance(t_now, bool)
    if not number or not math.isfinite(float(t_now)):
        raise InvalidRequestError(f"t_now: must be a finite time [s], got {t_now!r}", field="t_now")
    t_now = float(t_now)
    start = 0.0 if src.plan is None else float(src.plan.t[0])
    end = float(src.task.duration) - MIN_REPLAN_SPAN
    if not start - 1e-9 <= t_now <= end:
        raise InvalidRequestError(
            f"t_now = {t_now:.6g} s: a re-plan starts within [{start:.6g}, {end:.6g}] s "
            f"(the plan's start to {MIN_REPLAN_SPAN:g} s before the task's end at "
            f"{src.task.duration:.6g} s)",
            field="t_now",
        )
    return max(t_now, start)


def _grid(task: Task, t_now: float) -> np.ndarray:
    """The task's grid from ``t_now`` to its end: steps of at most ``task.dt`` [s], at
    least two intervals."""
    n = max(2, math.ceil((task.duration - t_now) / task.dt - 1e-9))
    return np.linspace(t_now, task.duration, n + 1)


def _inherited_options(plan: Plan) -> dict[str, Any]:
    """The options of ``plan`` without its horizon and what its own re-plan chose."""
    chosen = set((plan.stats.get("replan") or {}).get("options_set", ())) | {"intervals"}
    return {k: v for k, v in plan.options.items() if k not in chosen}


def replan_request(
    request: PlanRequest,
    previous: Plan | None,
    *,
    robot: Robot | None = None,
    dynamics: Dynamics | None = None,
    task: Task | None = None,
    time_budget: float | None = None,
) -> Plan:
    """Plan a decoded :class:`~planner.requests.PlanRequest` with a ``replan`` object
    (the service): from ``previous``, the plan the service still holds under
    ``replan.from``, or, when it holds none (``None``), cold from the task placed at
    ``replan.origin`` (without it: placed so that it passes through the measured
    end-effector position at ``replan.t``).

    ``stats["replan"]`` adds ``from`` (the id) and ``held`` (False: a cold solve, the
    service no longer held the plan). Errors name the request's fields (``replan.t``,
    ``start_state``).
    """
    rp = request.replan
    if rp is None:
        raise InvalidRequestError("replan: the request has no replan object", field="replan")
    bot = robot if robot is not None else load_robot(request.robot)
    if request.actuator_limits is not None:
        bot = bot.with_actuator_limits(request.actuator_limits)
    loaded = task if task is not None else load_task(request.task.to_spec())
    dyn = dynamics if dynamics is not None else shared_dynamics(bot)
    source: Plan | TaskAnchor = (
        previous if previous is not None else _anchor(request, bot, dyn, loaded)
    )
    try:
        plan = replan(
            source,
            rp.t,
            request.start_state,
            faults=request.fault_pairs(),
            method=request.method,
            options=request.options,
            time_budget=time_budget,
            robot=bot,
            dynamics=dyn,
            task=loaded,
            environment=request.environment,
        )
    except InvalidRequestError as exc:
        wire = {"t_now": "replan.t", "state": "start_state", "previous": "replan.from"}
        if exc.field not in wire:
            raise
        raise InvalidRequestError(exc.message, field=wire[exc.field]) from exc
    info = {**plan.stats["replan"], "from": rp.from_, "held": previous is not None}
    return replace(plan, stats={**plan.stats, "replan": info})


def _anchor(request: PlanRequest, robot: Robot, dyn: Dynamics, task: Task) -> TaskAnchor:
    """The task placed at ``replan.origin``, or through the measured end-effector
    position at ``replan.t``."""
    rp = request.replan
    if rp.origin is not None:
        origin = np.asarray(rp.origin, dtype=float)
    else:
        q0, _ = resolve_start_state(robot, request.start_state)
        ee0 = np.asarray(dyn.ee_position(q0)).ravel()
        origin = ee0 - (task.position(rp.t)[0] - task.origin)
    return TaskAnchor(robot, task, origin, request.method, request.options, request.environment)


def task_fingerprint(task: Task) -> str:
    """A cheap identity of a task (name, named-task parameters, duration, step), to tell
    a re-plan request naming another task's plan (its origin would be wrong)."""
    params = task.spec.get("params") if "name" in task.spec else None
    return repr((task.name, params, float(task.duration), float(task.dt)))

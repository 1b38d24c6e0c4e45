"""``prepare``: a decoded request becomes the problem its method plans, in one pass.

:func:`prepare` is the one place where a :class:`~planner.requests.PlanRequest` meets the
robot: it resolves the names through a :class:`~planner.catalogue.Catalogue`, applies
the actuator-limit overrides, checks what depends on the robot (start-state lengths,
pitch and joint limits, actuator names in ``faults``, a start clear of every body),
anchors the task in the world and lays the grid. A plan and a re-plan differ only in
where the task is anchored, where the grid starts and which options run
(:func:`_replan_start`); the service, batch, ``planner.plan`` and ``planner.replan`` all
come through here. :func:`prepare_check` does the same for a
:class:`~planner.requests.CheckRequest`.

Errors name the request's fields (``start_state.q``, ``replan.t``, ``faults[0].actuator``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.dynamics import Dynamics
from models.errors import InvalidRequestError
from models.robot import Robot
from planner.catalogue import Catalogue, LocalCatalogue
from planner.methods.context import Deadline, PlanningContext, ReplanStart
from planner.methods.registry import get_method
from planner.plan_result import Plan
from planner.requests import CheckRequest, Environment, PlanRequest, StartState
from planner.tasks import Task
from planner.violations import require_clear_start

__all__ = [
    "MIN_REPLAN_SPAN",
    "CheckContext",
    "prepare",
    "prepare_check",
    "resolve_start_state",
]

#: Shortest horizon a plan or re-plan covers [s].
MIN_REPLAN_SPAN = 0.1


def prepare(
    request: PlanRequest,
    *,
    catalogue: Catalogue | None = None,
    previous: Plan | None = None,
    deadline: Deadline | None = None,
) -> PlanningContext:
    """The :class:`~planner.methods.context.PlanningContext` of a decoded request.

    Parameters
    ----------
    request
        The request (its fields are validated: nothing is parsed again here).
    catalogue
        Where its robot and task come from (default :class:`LocalCatalogue`).
    previous
        For a request with ``replan``: the plan it replaces (warm start, task origin,
        heading, inherited options), or None for a cold re-plan.
    deadline
        The planning budget (default ``request.allowed_planning_time`` from now).

    Raises
    ------
    InvalidRequestError
        What depends on the robot or the task: vector lengths, joint limits, a start in
        collision, a task too short, ``replan.t`` outside the task.
    UnknownNameError
        A robot the catalogue does not hold, an actuator name the robot does not have.
    """
    catalogue = catalogue if catalogue is not None else LocalCatalogue()
    deadline = deadline if deadline is not None else Deadline(request.allowed_planning_time)
    method = get_method(request.method)
    robot = catalogue.robot(request.robot)
    task = catalogue.task(request.task)
    if request.actuator_limits is not None:
        robot = robot.with_actuator_limits(request.actuator_limits)  # the dynamics do not change
    q0, w0 = resolve_start_state(robot, request.start_state)
    faults = robot.normalize_faults(request.fault_pairs())
    dyn = catalogue.dynamics(robot)
    parts = dict(robot=robot, dynamics=dyn, q0=q0, w0=w0, faults=faults, deadline=deadline)
    if request.replan is not None:
        return _replan_start(request, task, method, previous, **parts)
    env = request.environment if request.environment is not None else Environment()
    anchored = task.anchored(np.asarray(dyn.ee_position(q0)).ravel())
    t = anchored.time_grid()
    if anchored.duration < MIN_REPLAN_SPAN or len(t) < 3:
        raise InvalidRequestError(
            f"task: duration {anchored.duration:.3g} s with step {anchored.dt:.3g} s gives "
            f"{len(t) - 1} interval(s); a plan needs >= {MIN_REPLAN_SPAN:g} s and >= 2 "
            "intervals",
            field="task.duration",
        )
    require_clear_start(robot, float(t[0]), q0, env)
    options = request.options if request.options is not None else method.options(None)
    return PlanningContext(
        robot, dyn, anchored, t, q0, w0, faults, deadline, env, method=method, options=options
    )


def _replan_start(
    request: PlanRequest,
    task: Task,
    method: object,
    previous: Plan | None,
    *,
    robot: Robot,
    dynamics: Dynamics,
    q0: np.ndarray,
    w0: np.ndarray,
    faults: tuple[tuple[int, float], ...],
    deadline: Deadline,
) -> PlanningContext:
    """The context of a re-plan: the task placed where the replaced plan placed it (or at
    ``replan.origin``, or through the measured end-effector), the grid from ``replan.t``
    to the task's end, the options the method chooses for a re-plan."""
    rp = request.replan
    if previous is not None:
        if robot.name != previous.robot_name or robot.n_dof != previous.q.shape[1]:
            raise InvalidRequestError(
                f"robot: {robot.name!r} cannot re-plan a plan of robot {previous.robot_name!r}",
                field="robot",
            )
        if previous.task_origin is None:
            raise InvalidRequestError(
                "replan.from: the plan does not record where its task is placed (a plan "
                "file of an earlier version); re-plan from a task origin instead",
                field="replan.from",
            )
        origin = np.asarray(previous.task_origin, dtype=float)
        recorded = (previous.stats.get("replan") or {}).get("heading")
        heading = float(previous.q[0, 5]) if recorded is None else float(recorded)
        step, start = float(np.median(np.diff(previous.t))), float(previous.t[0])
    else:
        ee0 = np.asarray(dynamics.ee_position(q0)).ravel()
        origin = (
            np.asarray(rp.origin, dtype=float)
            if rp.origin is not None
            else ee0 - (task.position(rp.t)[0] - task.origin)
        )
        heading = float(q0[5]) if rp.heading is None else float(rp.heading)
        step, start = float(task.dt), 0.0
    anchored = task.anchored(origin)
    t_now = _start_time(rp.t, start, anchored)
    given = request.options
    if given is None and previous is not None and request.method == previous.method:
        given = _inherited_options(previous)
    options = method.options(given)
    tuned = method.replan_options(
        options,
        span=anchored.duration - t_now,
        step=step,
        heading=heading,
        warm=previous is not None,
    )
    env = request.environment
    if env is None:
        env = Environment.parse(previous.environment if previous is not None else None)
    require_clear_start(robot, t_now, q0, env)
    ee0 = np.asarray(dynamics.ee_position(q0)).ravel()
    start = ReplanStart(
        t=t_now,
        previous="plan" if previous is not None else "anchor",
        start_error=float(np.linalg.norm(ee0 - anchored.position(t_now)[0])),
        origin=tuple(np.asarray(anchored.origin, dtype=float).tolist()),
        heading=heading,
        options_set=tuple(sorted(set(tuned.model_fields_set) - set(options.model_fields_set))),
        source=rp.from_,
        held=previous is not None,
    )
    grid = _grid(anchored, t_now)
    return PlanningContext(
        robot,
        dynamics,
        anchored,
        grid,
        q0,
        w0,
        faults,
        deadline,
        env,
        warm_start=previous,
        method=method,
        options=tuned,
        replan=start,
    )


def _start_time(t_now: float, start: float, task: Task) -> float:
    """``replan.t`` inside the task (and not before the replaced plan's start)."""
    end = float(task.duration) - MIN_REPLAN_SPAN
    if not start - 1e-9 <= t_now <= end:
        raise InvalidRequestError(
            f"replan.t = {t_now:.6g} s: a re-plan starts within [{start:.6g}, {end:.6g}] s "
            f"(the plan's start to {MIN_REPLAN_SPAN:g} s before the task's end at "
            f"{task.duration:.6g} s)",
            field="replan.t",
        )
    return max(float(t_now), start)


def _grid(task: Task, t_now: float) -> np.ndarray:
    """The task's grid from ``t_now`` to its end: steps of at most ``task.dt`` [s], at
    least two intervals."""
    n = max(2, math.ceil((task.duration - t_now) / task.dt - 1e-9))
    return np.linspace(t_now, task.duration, n + 1)


def _inherited_options(plan: Plan) -> dict[str, object]:
    """The options of ``plan`` without its horizon and what its own re-plan chose."""
    chosen = set((plan.stats.get("replan") or {}).get("options_set", ())) | {"intervals"}
    return {k: v for k, v in plan.options.items() if k not in chosen}


def resolve_start_state(robot: Robot, state: StartState | None) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, w0)`` of a decoded start state (None: ``robot.home_q`` at rest), checked
    against the robot.

    Raises
    ------
    InvalidRequestError
        ``start_state.q`` / ``.w`` of the wrong length, a pitch beyond +-80 deg, or a joint
        outside its limits.
    """
    nd = robot.n_dof
    q0 = np.array(robot.home_q, dtype=float)
    w0 = np.zeros(nd)
    if state is None:
        return q0, w0
    for key, target in (("q", q0), ("w", w0)):
        value = getattr(state, key)
        if value is None:
            continue
        if value.shape != (nd,):
            raise InvalidRequestError(
                f"start_state.{key} has {value.size} entries; robot {robot.name!r} has "
                f"n_dof = {nd}",
                field=f"start_state.{key}",
            )
        target[:] = value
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


@dataclass(frozen=True)
class CheckContext:
    """A check request resolved against its robot: the reference to check (K samples).

    Attributes
    ----------
    robot
        The robot with any actuator-limit overrides applied.
    dynamics
        Its :class:`models.Dynamics`.
    t, q, w, w_dot
        (K,) [s] and (K, 6+n) the reference [m, rad; m/s, rad/s; m/s^2, rad/s^2].
    faults
        ``((actuator index, time [s]), ...)``.
    environment
        Seabed, obstacles, clearance and current.
    """

    robot: Robot
    dynamics: Dynamics
    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    faults: tuple[tuple[int, float], ...]
    environment: Environment


def prepare_check(request: CheckRequest, *, catalogue: Catalogue | None = None) -> CheckContext:
    """The :class:`CheckContext` of a decoded check request.

    Raises
    ------
    InvalidRequestError
        The reference's columns are not the robot's ``n_dof``; limits or faults that do
        not fit the robot.
    """
    catalogue = catalogue if catalogue is not None else LocalCatalogue()
    robot = catalogue.robot(request.robot)
    ref = request.reference
    if ref.q.shape[1] != robot.n_dof:
        raise InvalidRequestError(
            f"reference.q has {ref.q.shape[1]} columns; robot {robot.name!r} has "
            f"n_dof = {robot.n_dof}",
            field="reference.q",
        )
    if request.actuator_limits is not None:
        robot = robot.with_actuator_limits(request.actuator_limits)
    env = request.environment if request.environment is not None else Environment()
    return CheckContext(
        robot,
        catalogue.dynamics(robot),
        ref.t,
        ref.q,
        ref.w,
        ref.w_dot,
        robot.normalize_faults(request.fault_pairs()),
        env,
    )

"""``planner.plan``: one entry point for every method, returning a :class:`Plan`."""

from __future__ import annotations

from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.dynamics_cache import shared_dynamics
from models.errors import InvalidRequestError
from models.robot import Robot
from models.robot_file import load_robot
from planner.finish import finish
from planner.methods.context import Deadline, PlanningContext
from planner.methods.registry import get_method
from planner.plan_result import Plan
from planner.requests import Environment, PlanRequest, StartState
from planner.tasks import Task, load_task
from planner.violations import require_clear_start

__all__ = ["plan", "plan_request", "resolve_start_state"]


def resolve_start_state(robot: Robot, start_state: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(q0, w0)`` from ``None`` (home, at rest), ``{"q": [...], "w": [...]}`` or a
    :class:`~planner.requests.StartState`, checked against the robot.

    Raises
    ------
    InvalidRequestError
        ``start_state.q`` / ``.w`` of the wrong length, a pitch beyond +-80 deg, or a joint
        outside its limits.
    """
    nd = robot.n_dof
    q0 = np.array(robot.home_q, dtype=float)
    w0 = np.zeros(nd)
    if start_state is None:
        return q0, w0
    state = StartState.parse(start_state, "start_state")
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


def plan(
    robot: Robot | str,
    task: Task | str | dict,
    method: str = "udmp-closed-form",
    *,
    faults: Any = (),
    options: Any = None,
    start_state: Any = None,
    actuator_limits: Any = None,
    time_budget: float | None = None,
    dynamics: Dynamics | None = None,
    environment: Any = None,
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
        A registered method (``planner.METHODS``): ``"pseudoinverse"``,
        ``"udmp-closed-form"`` or ``"udmp-nlp"``.
    faults
        ``[(actuator, time_s), ...]`` (index or name): failed from that time on.
    options
        The method's options (its declared model in :mod:`planner.requests.options`, or a
        dict of them); unknown keys are errors.
    start_state
        ``{"q": (6+n,), "w": (6+n,)}``; default ``robot.home_q`` at rest.
    actuator_limits
        Overrides: (p, 2) array or ``{name: [min, max]}``.
    time_budget
        Wall-time budget [s]; :class:`models.errors.PlanningTimeout` past it.
    dynamics
        A prebuilt :class:`models.Dynamics` for this robot (default:
        :func:`models.dynamics_cache.shared_dynamics`, built once per description).
    environment
        Seabed, obstacles, clearance and current (:class:`planner.requests.Environment` or
        its dict: ``{"seabed": {"depth": 8.0}, "obstacles": [{"sphere": {"center": [...],
        "radius": 0.3}}], "clearance": 0.1, "current": [0.0, 0.3, 0.0]}``, NED [m] and
        [m/s]). ``udmp-nlp`` keeps the hull and every link clear of them, of the hull and
        of each other; every method's ``stats`` report what a plan hits (``feasible``,
        ``violations``). Every method plans in the current (a constant, uniform ocean
        current: hydrodynamic forces at the velocity relative to the water); one the
        healthy actuators cannot hold station against is refused
        (:class:`~models.errors.InfeasibleProblemError`, ``field="environment.current"``),
        and ``stats["current"]`` reports the share of the thrust holding station takes.

    Returns
    -------
    Plan
        ``plan.stats["status"]`` is ``"ok"`` only for a plan inside every limit and clear
        of every body; otherwise ``"violations"`` (the closed forms do not clip) with
        ``stats["violations"]`` listing what and when.
    """
    deadline = Deadline(time_budget)
    if isinstance(robot, str):
        robot = load_robot(robot)
    if actuator_limits is not None:
        robot = robot.with_actuator_limits(actuator_limits)  # the dynamics do not change
    chosen = get_method(method)
    if not isinstance(task, Task):
        task = load_task(task)
    opts = chosen.options(options)
    env = Environment.parse(environment, "environment")
    faults = robot.normalize_faults(faults)
    q0, w0 = resolve_start_state(robot, start_state)
    dyn = dynamics if dynamics is not None else shared_dynamics(robot)
    anchored = task.anchored(np.asarray(dyn.ee_position(q0)).ravel())
    t = anchored.time_grid()
    if anchored.duration < 0.1 or len(t) < 3:
        raise InvalidRequestError(
            f"task: duration {anchored.duration:.3g} s with step {anchored.dt:.3g} s gives "
            f"{len(t) - 1} interval(s); a plan needs >= 0.1 s and >= 2 intervals",
            field="task.duration",
        )
    require_clear_start(robot, float(t[0]), q0, env)
    ctx = PlanningContext(robot, dyn, anchored, t, q0, w0, faults, deadline, env)
    result = chosen.plan(ctx, opts)
    deadline.check(f"by method {method!r}")
    return finish(ctx, method, result)


def plan_request(
    request: PlanRequest,
    *,
    robot: Robot | None = None,
    dynamics: Dynamics | None = None,
    task: Task | None = None,
    time_budget: float | None = None,
) -> Plan:
    """Plan a decoded :class:`~planner.requests.PlanRequest` (service and batch).

    Parameters
    ----------
    request
        The request.
    robot
        The robot it names, already loaded (default: ``load_robot(request.robot)``).
    dynamics
        Its prebuilt dynamics.
    task
        Its task, already loaded (e.g. from a cache; default from ``request.task``).
    time_budget
        Budget [s] (default the request's ``allowed_planning_time``).
    """
    return plan(
        robot if robot is not None else request.robot,
        task if task is not None else request.task.to_spec(),
        method=request.method,
        faults=request.fault_pairs(),
        options=request.options,
        start_state=request.start_state,
        actuator_limits=request.actuator_limits,
        time_budget=request.allowed_planning_time if time_budget is None else time_budget,
        dynamics=dynamics,
        environment=request.environment,
    )

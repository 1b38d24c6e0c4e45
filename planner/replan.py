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

from dataclasses import dataclass
from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.errors import InvalidRequestError
from models.robot import Robot
from planner.api import python_faults, python_options, python_request
from planner.catalogue import LocalCatalogue
from planner.methods.context import Deadline
from planner.plan_result import Plan
from planner.prepare import MIN_REPLAN_SPAN
from planner.requests import PlanRequest
from planner.solve import solve
from planner.tasks import Task

__all__ = ["MIN_REPLAN_SPAN", "TaskAnchor", "replan"]

#: The request paths of a re-plan's errors, as :func:`replan` names its arguments.
_ARGUMENTS = {
    "replan.t": "t_now",
    "replan.origin": "previous.origin",
    "replan.from": "previous",
    "start_state": "state",
}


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
    if state is None:
        raise InvalidRequestError("state: the measured state {'q', 'w'} is required", field="state")
    catalogue = LocalCatalogue(dynamics)
    deadline = Deadline(time_budget)
    try:
        request, held = _request(
            previous, t_now, state, faults, method, options, robot, task, environment, catalogue
        )
        return solve(request, catalogue=catalogue, previous=held, deadline=deadline)
    except InvalidRequestError as exc:
        if exc.field not in _ARGUMENTS:
            raise
        argument = _ARGUMENTS[exc.field]
        raise type(exc)(exc.message.replace(exc.field, argument, 1), field=argument) from exc


def _request(
    previous: Plan | TaskAnchor,
    t_now: Any,
    state: Any,
    faults: Any,
    method: str | None,
    options: Any,
    robot: Robot | None,
    task: Any,
    environment: Any,
    catalogue: LocalCatalogue,
) -> tuple[PlanRequest, Plan | None]:
    """The re-plan request of :func:`replan`'s arguments, and the plan it replaces (None
    from an anchor): what is not given is ``previous``'s."""
    if isinstance(previous, TaskAnchor):
        name = method or previous.method
        fields = {
            "robot": catalogue.robot(robot if robot is not None else previous.robot),
            "task": previous.task if task is None else task,
            "options": options
            if options is not None or name != previous.method
            else previous.options,
            "environment": previous.environment if environment is None else environment,
            "replan": {"t": t_now, "origin": _origin(previous.origin), "heading": previous.heading},
        }
        held = None
    elif isinstance(previous, Plan):
        name = method or previous.method
        spec = task if task is not None else (previous.task_spec or None)
        if spec is None or previous.task_origin is None:
            raise InvalidRequestError(
                "previous: the plan does not record its task (task_spec, task_origin: a plan "
                "file of an earlier version); pass task= and re-plan from a TaskAnchor",
                field="previous",
            )
        fields = {
            "robot": catalogue.robot(robot if robot is not None else previous.robot_name),
            "task": spec,
            "options": options,
            "environment": environment,
            "replan": {"t": t_now},
        }
        held = previous
    else:
        raise InvalidRequestError(
            f"previous: must be a Plan or a TaskAnchor, got {type(previous).__name__}",
            field="previous",
        )
    fields["options"] = python_options(name, fields["options"])
    fields["replan"] = {k: v for k, v in fields["replan"].items() if v is not None}
    request = python_request(**fields, method=name, start_state=state, faults=python_faults(faults))
    return request, held


def _origin(value: Any) -> Any:
    """A TaskAnchor's origin as a list for the request (numpy arrays included)."""
    try:
        return np.asarray(value, dtype=float).tolist()
    except (TypeError, ValueError):
        return value

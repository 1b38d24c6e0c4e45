"""``planner.plan``: the Python front end of the planner, one entry point for every method.

It builds the :class:`~planner.requests.PlanRequest` of its arguments (validated as the
service validates a request body) and calls :func:`planner.solve`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from models.dynamics import Dynamics
from models.robot import Robot
from planner.catalogue import LocalCatalogue
from planner.methods.context import Deadline
from planner.methods.registry import get_method
from planner.plan_result import Plan
from planner.requests import Environment, PlanRequest, StartState, TaskSpec
from planner.solve import solve
from planner.tasks import Task

__all__ = ["plan", "python_faults", "python_options", "python_request"]

#: What :func:`plan` takes for a fault schedule: ``[(actuator, time [s]), ...]`` or
#: ``[{"actuator": ..., "time": ...}, ...]``.
FaultSchedule = Sequence[tuple[int | str, float] | Mapping[str, Any]]


def plan(
    robot: Robot | str,
    task: Task | str | Mapping[str, Any] | TaskSpec,
    method: str = "udmp-closed-form",
    *,
    faults: FaultSchedule | None = (),
    options: Mapping[str, Any] | Any | None = None,
    start_state: Mapping[str, ArrayLike] | StartState | None = None,
    actuator_limits: ArrayLike | Mapping[str, Sequence[float]] | None = None,
    time_budget: float | None = None,
    dynamics: Dynamics | None = None,
    environment: Mapping[str, Any] | Environment | None = None,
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
    catalogue = LocalCatalogue(dynamics)
    request = python_request(
        robot=catalogue.robot(robot),
        task=task,
        method=method,
        faults=python_faults(faults),
        options=python_options(method, options),
        start_state=start_state,
        actuator_limits=actuator_limits,
        environment=environment,
    )
    return solve(request, catalogue=catalogue, deadline=deadline)


def python_request(**fields: Any) -> PlanRequest:
    """The :class:`PlanRequest` of a Python call's arguments (None: not given)."""
    return PlanRequest(**{k: v for k, v in fields.items() if v is not None})


def python_faults(faults: FaultSchedule | None) -> list[dict[str, Any]]:
    """A Python fault schedule as request faults: ``(actuator, time)`` pairs as
    ``{"actuator", "time"}``, numpy scalars as Python numbers (anything else is left
    for the request to refuse, naming ``faults[i]``)."""
    out = []
    for item in faults or ():
        if isinstance(item, Mapping):
            out.append(dict(item))
            continue
        try:
            actuator, time_s = item
        except (TypeError, ValueError):
            out.append(item)
            continue
        if isinstance(actuator, np.integer):
            actuator = int(actuator)
        if isinstance(time_s, np.integer | np.floating):
            time_s = float(time_s)
        out.append({"actuator": actuator, "time": time_s})
    return out


def python_options(method: Any, options: Any) -> Any:
    """A Python caller's options, validated with the method's model (nested settings
    such as the NLP's ``build`` and ``weights`` included, which the wire does not take);
    an unknown method is left for the request to refuse."""
    from planner.methods.registry import method_names

    if options is None or not isinstance(method, str) or method not in method_names():
        return options
    return get_method(method).options(options)

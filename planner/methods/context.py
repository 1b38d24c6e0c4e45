"""What every planning method is given: :class:`PlanningContext` (the problem), :class:`Deadline`.

The planner follows qpsolvers' ``Problem -> solve_problem -> Solution``: a request
(:class:`~planner.requests.PlanRequest`) is prepared once into a :class:`PlanningContext`
(:func:`planner.prepare`), :func:`planner.solve_context` hands it to its method
(``ctx.method.plan(ctx, ctx.options)``) and returns the :class:`~planner.Plan`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.errors import InvalidRequestError, PlanningTimeout
from models.robot import Robot
from planner.requests.environment import Environment
from planner.tasks import Task

__all__ = ["Deadline", "PlanningContext", "ReplanStart"]


class Deadline:
    """A wall-time budget counted from a start instant (``time.perf_counter``).

    Parameters
    ----------
    budget
        Seconds allowed [s], or None for no limit.
    start
        ``time.perf_counter()`` at which the budget started (default now).

    Examples
    --------
    >>> d = Deadline(None)
    >>> d.check("before the solve")  # never raises without a budget
    >>> d.remaining()
    inf
    """

    def __init__(self, budget: float | None, start: float | None = None) -> None:
        if budget is not None and not (
            isinstance(budget, int | float) and not isinstance(budget, bool) and budget > 0
        ):
            raise InvalidRequestError(
                f"allowed_planning_time: must be > 0 s, got {budget!r}",
                field="allowed_planning_time",
            )
        self.budget = None if budget is None else float(budget)
        self.start = time.perf_counter() if start is None else float(start)

    def elapsed(self) -> float:
        """Seconds since the start [s]."""
        return time.perf_counter() - self.start

    def remaining(self) -> float:
        """Seconds left [s] (``inf`` without a budget; may be negative)."""
        return math.inf if self.budget is None else self.budget - self.elapsed()

    def check(self, where: str) -> None:
        """Raise :class:`~models.errors.PlanningTimeout` when the budget has run out.

        ``where`` says what was being done (``"in the closed-form resolution at t = 4.2 s"``).
        """
        if self.budget is not None and self.elapsed() > self.budget:
            raise PlanningTimeout(
                f"allowed_planning_time: {self.budget:.4g} s ran out {where} "
                f"({self.elapsed():.4g} s elapsed)",
                field="allowed_planning_time",
            )


@dataclass(frozen=True)
class ReplanStart:
    """How a re-plan starts (what ``plan.stats["replan"]`` reports, with the method's
    ``warm_start`` and the new grid's ``intervals``).

    Attributes
    ----------
    t
        Task time [s] of the measured state, the new plan's ``t[0]``.
    previous
        ``"plan"`` (warm-started from the plan it replaces) or ``"anchor"`` (cold).
    start_error
        End-effector distance from the task at ``t`` [m].
    origin
        (3,) NED position [m] the task is placed at.
    heading
        The yaw [rad] the heading band is centred on.
    options_set
        The options the re-plan chose itself (:meth:`PlanningMethod.replan_options`).
    source
        The id of the plan replaced (``replan.from`` on the wire), or None.
    held
        Whether the plan ``source`` names was there to start from.
    """

    t: float
    previous: str
    start_error: float
    origin: tuple[float, ...]
    heading: float
    options_set: tuple[str, ...] = ()
    source: str | None = None
    held: bool = False

    def record(self, warm_start: str, intervals: int) -> dict[str, Any]:
        """``stats["replan"]``; ``from`` and ``held`` only when the request named a plan."""
        info: dict[str, Any] = {
            "t": self.t,
            "previous": self.previous,
            "warm_start": warm_start,
            "intervals": intervals,
            "start_error": self.start_error,
            "origin": list(self.origin),
            "heading": self.heading,
            "options_set": list(self.options_set),
        }
        if self.source is not None:
            info.update({"from": self.source, "held": self.held})
        return info


@dataclass(frozen=True)
class PlanningContext:
    """One planning problem, resolved and checked against the robot (the problem object:
    what qpsolvers' ``Problem`` is to ``solve_problem``).

    Made by :func:`planner.prepare` from a :class:`~planner.requests.PlanRequest` (every
    field decoded, every name resolved, every robot-dependent check done), planned by
    :func:`planner.solve_context`. A method reads it and never validates it again.

    Attributes
    ----------
    robot
        The robot, with any actuator-limit overrides applied.
    dynamics
        Its :class:`models.Dynamics`.
    task
        The task anchored in the world (absolute NED): at the end-effector's start
        position for a plan, where the replaced plan placed it for a re-plan.
    t
        The planning grid (N+1,) [s], task time (a re-plan's starts at ``replan.t``).
    q0, w0
        Start coordinates and quasi-velocities (6+n,) [m, rad; m/s, rad/s].
    faults
        ``((actuator index, time [s]), ...)``, sorted by time.
    deadline
        The planning budget.
    environment
        Seabed, obstacles, clearance and current (:class:`planner.requests.Environment`).
    warm_start
        A trajectory to start an iterative method from (``t, q, w, w_dot, F`` in task
        time, or a :class:`problems.trajectory.NLPResult` of the same build), e.g. the
        previous plan of a re-plan (:func:`planner.replan`); None: the method's own guess.
    method
        The :class:`~planner.methods.base.PlanningMethod` that plans it.
    options
        Its options (an instance of ``method.options_type``; a re-plan's as the method
        tuned them, :meth:`~planner.methods.base.PlanningMethod.replan_options`).
    replan
        How a re-plan starts (:class:`ReplanStart`), None for a plan.
    """

    robot: Robot
    dynamics: Dynamics
    task: Task
    t: np.ndarray
    q0: np.ndarray
    w0: np.ndarray
    faults: tuple[tuple[int, float], ...] = ()
    deadline: Deadline = field(default_factory=lambda: Deadline(None))
    environment: Environment = field(default_factory=Environment)
    warm_start: Any = None
    method: Any = None
    options: Any = None
    replan: ReplanStart | None = None

    def with_deadline(self, deadline: Deadline) -> PlanningContext:
        """The same problem with another budget (a service sets it once admitted)."""
        return replace(self, deadline=deadline)

    def on_grid(self, t: np.ndarray, task: Task | None = None) -> PlanningContext:
        """The same problem on another grid (and optionally another task object)."""
        return replace(self, t=np.asarray(t, dtype=float), task=task or self.task)

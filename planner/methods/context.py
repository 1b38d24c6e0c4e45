"""What every planning method is given: :class:`PlanningContext` and its :class:`Deadline`."""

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

__all__ = ["Deadline", "PlanningContext"]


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
class PlanningContext:
    """One planning problem, resolved and checked against the robot.

    Attributes
    ----------
    robot
        The robot, with any actuator-limit overrides applied.
    dynamics
        Its :class:`models.Dynamics`.
    task
        The task anchored at the end-effector's start position (absolute NED).
    t
        The task's planning grid (N+1,) [s].
    q0, w0
        Start coordinates and quasi-velocities (6+n,) [m, rad; m/s, rad/s].
    faults
        ``((actuator index, time [s]), ...)``.
    deadline
        The planning budget.
    environment
        Seabed, obstacles and clearance (:class:`planner.requests.Environment`).
    warm_start
        A trajectory to start an iterative method from (``t, q, w, w_dot, F`` in task
        time, or a :class:`problems.trajectory.NLPResult` of the same build), e.g. the
        previous plan of a re-plan (:func:`planner.replan`); None: the method's own guess.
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

    def on_grid(self, t: np.ndarray, task: Task | None = None) -> PlanningContext:
        """The same problem on another grid (and optionally another task object)."""
        return replace(self, t=np.asarray(t, dtype=float), task=task or self.task)

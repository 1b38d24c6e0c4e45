"""The base of every planning method, and what a method hands back.

A method is a small object with a ``name``, a one-line ``description``, its options
type (a declared model, :mod:`planner.requests.options`) and ``plan(ctx, options)``,
which turns a :class:`~planner.methods.context.PlanningContext` into a
:class:`MethodResult`: the joint trajectory, the feedforward actuator forces, and the
method's own diagnostics. :func:`planner.finish.finish` then makes the
:class:`~planner.Plan` (metrics, end-effector paths) the same way for every method.

A new method is one new module in :mod:`planner.methods` defining a subclass of
:class:`PlanningMethod`; the registry (:mod:`planner.methods.registry`) finds it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from models.declared import Declared
from models.robot import Robot
from planner.methods.context import PlanningContext
from planner.tasks import Task

__all__ = ["CostEstimate", "MethodResult", "PlanningMethod"]


@dataclass(frozen=True)
class CostEstimate:
    """What a plan costs at least, before it is planned (a service refuses what it cannot
    afford).

    Attributes
    ----------
    least : float
        Lower bound of the planning time [s]: on a machine about twice as fast as the
        reference machine the plan still takes this long (0: nothing known).
    reserve : float
        Of it, the time of work after the method's last deadline check [s], to keep back
        from the deadline the method is given.
    """

    least: float = 0.0
    reserve: float = 0.0


@dataclass(frozen=True)
class MethodResult:
    """A method's trajectory on its grid ``t`` (N+1 nodes), before metrics.

    Attributes
    ----------
    t : (N+1,) [s]
    q, w, w_dot : (N+1, 6+n)
        Generalised coordinates, quasi-velocities and their derivatives.
    F : (N, p)
        Feedforward actuator forces on ``[t_k, t_k+1)`` [N, N m].
    options : dict
        The options the method ran with (JSON-able).
    stats : dict
        Diagnostics (``status``, times, iterations, ...).
    reference : Task or None
        The reference the method tracked when it is not the task itself (the
        pseudoinverse's parabolic-blend path), for ``reference_error_max``.
    task_tolerance : float or None
        How closely [m] the plan claims to follow the task (the NLP's band, the closed
        forms' ``task_tolerance`` option): the plan check reports a ``"task"`` violation
        where the end-effector is further from the task (None: not checked).
    task_window : float
        Time [s] from ``t[0]`` before which the task error is not judged: what a start
        off the task needs to take it up (:func:`planner.methods.catch_up.task_window`).
    """

    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    F: np.ndarray
    options: dict[str, Any] = field(default_factory=dict)
    stats: dict[str, Any] = field(default_factory=dict)
    reference: Task | None = None
    task_tolerance: float | None = None
    task_window: float = 0.0


class PlanningMethod(ABC):
    """One planning method (stateless: one instance serves concurrent requests).

    Class attributes
    ----------------
    name
        The method's name in requests (``"udmp-nlp"``).
    description
        One line, shown by ``uvms-plan tasks`` and the service's ``tasks`` reply.
    options_type
        The declared model of its options (unknown keys are errors).
    holds_gil
        True when planning runs as Python/numpy code that holds the GIL (so a thread pool
        gains nothing from running two at once); False when the work is in a native solver
        that releases it.
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    options_type: ClassVar[type[Declared]]
    holds_gil: ClassVar[bool] = True

    def options(self, options: Any) -> Declared:
        """Validate ``options`` (a mapping, None, or an instance of :attr:`options_type`).

        Raises
        ------
        InvalidRequestError
            Naming ``options.<key>``.
        """
        return self.options_type.parse(options, "options")

    def cost(self, robot: Robot, duration: float, dt: float, options: Any) -> CostEstimate:
        """A lower bound of the time a plan of ``duration`` [s] on a grid of ``dt`` [s]
        takes (``options`` validated); the default knows nothing (``CostEstimate()``)."""
        return CostEstimate()

    def replan_options(
        self, options: Any, *, span: float, step: float, heading: float, warm: bool
    ) -> Any:
        """The options (validated) a re-plan (:func:`planner.replan`) runs with.

        Parameters
        ----------
        span
            The re-plan's horizon [s].
        step
            The grid step of the plan it replaces [s].
        heading
            The yaw the first plan started at [rad].
        warm
            True when ``ctx.warm_start`` will hold the plan it replaces.

        The default changes nothing (the closed forms start from any state as they are).
        """
        return options

    @abstractmethod
    def plan(self, ctx: PlanningContext, options: Any) -> MethodResult:
        """Plan ``ctx`` with validated ``options`` (an :attr:`options_type`)."""

    def __repr__(self) -> str:
        return f"<planning method {self.name!r}: {self.description}>"

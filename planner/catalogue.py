"""Where a request's names become objects: the :class:`Catalogue` a request is prepared with.

A :class:`~planner.requests.PlanRequest` names its robot and describes its task;
:func:`planner.prepare` asks a catalogue for the :class:`models.Robot`, its
:class:`models.Dynamics` and the :class:`~planner.tasks.Task`. Each front end brings
the catalogue that fits it:

* :class:`LocalCatalogue` (``planner.plan``, ``planner.replan``, batch workers): every
  preset and robot file, :func:`models.dynamics_cache.shared_dynamics`, tasks built
  when asked for;
* the service's (:class:`service.catalogue.ServedCatalogue`): only the robots it serves,
  its limits on the task size, its caches.

A catalogue is read-only for its callers and safe to share between threads.
"""

from __future__ import annotations

from typing import Protocol

from models.dynamics import Dynamics
from models.dynamics_cache import shared_dynamics
from models.robot import Robot
from models.robot_file import load_robot
from planner.requests.tasks import TaskSpec
from planner.tasks import Task, load_task

__all__ = ["Catalogue", "LocalCatalogue"]


class Catalogue(Protocol):
    """What :func:`planner.prepare` needs to turn a request's names into objects."""

    def robot(self, ref: str | Robot) -> Robot:
        """The robot a request names (a :class:`models.Robot` given is returned).

        Raises
        ------
        UnknownNameError
            Not a robot of this catalogue (``field="robot"``).
        """
        ...

    def dynamics(self, robot: Robot) -> Dynamics:
        """The :class:`models.Dynamics` of ``robot`` (with any actuator-limit overrides
        applied: the dynamics do not depend on them)."""
        ...

    def task(self, spec: TaskSpec | Task) -> Task:
        """The task of a decoded spec (a :class:`~planner.tasks.Task` given is returned).

        Raises
        ------
        InvalidRequestError
            A task this catalogue does not take (e.g. past a service's size limits).
        """
        ...


class LocalCatalogue:
    """Every preset and robot file, the shared dynamics, tasks built when asked for.

    Parameters
    ----------
    dynamics
        A prebuilt :class:`models.Dynamics` to use for every robot (the caller's; default
        :func:`models.dynamics_cache.shared_dynamics`, one build per description).
    """

    def __init__(self, dynamics: Dynamics | None = None) -> None:
        self._dynamics = dynamics

    def robot(self, ref: str | Robot) -> Robot:
        """``ref`` itself, or :func:`models.load_robot` of a preset name or a file path."""
        return ref if isinstance(ref, Robot) else load_robot(ref)

    def dynamics(self, robot: Robot) -> Dynamics:
        """The given dynamics, or the shared one of ``robot``."""
        return self._dynamics if self._dynamics is not None else shared_dynamics(robot)

    def task(self, spec: TaskSpec | Task) -> Task:
        """``spec`` itself, or :func:`planner.load_task` of it."""
        return spec if isinstance(spec, Task) else load_task(spec)

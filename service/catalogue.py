"""What a service serves: :class:`ServedCatalogue`, the service's :class:`planner.Catalogue`.

A request names its robot; the service answers only for the robots it was started with
(preset names or robot files, chosen by the operator: requests name robots, never
paths), and only for tasks within its size limits, checked when the task is built and
before any grid is laid or solver built. Robots, their dynamics and named tasks are
cached: robots by source, dynamics once per robot description
(:func:`models.dynamics_cache.shared_dynamics`), named tasks by their parameters (a
:class:`~models.build_cache.BuildCache` of :data:`TASK_CACHE_SIZE`). Thread-safe: one
catalogue serves every worker thread of a processor.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import models
from models.build_cache import BuildCache
from models.declared import fmt
from models.dynamics import Dynamics
from models.dynamics_cache import shared_dynamics
from models.errors import InvalidRequestError, UnknownNameError
from models.robot import Robot
from planner.requests import TaskSpec
from planner.tasks import Task, load_task

__all__ = ["TASK_CACHE_SIZE", "ServedCatalogue"]

#: Named tasks kept (by name and parameters).
TASK_CACHE_SIZE = 64


class ServedCatalogue:
    """The robots a service serves and the tasks it accepts.

    Parameters
    ----------
    robots
        Robot preset names or TOML paths served; default every preset.
    max_task_duration
        Longest task accepted [s].
    max_intervals
        Most planning grid intervals (``duration / dt``) accepted.
    """

    def __init__(
        self,
        robots: Sequence[str] | None = None,
        max_task_duration: float = 3600.0,
        max_intervals: int = 100_000,
    ) -> None:
        self.sources = list(robots) if robots is not None else None
        self.max_task_duration = float(max_task_duration)
        self.max_intervals = int(max_intervals)
        self._robots: BuildCache[Robot] = BuildCache(max(len(self.sources or ()), 64))
        self._tasks: BuildCache[Task] = BuildCache(TASK_CACHE_SIZE)
        self._lock = threading.Lock()
        self._names: dict[str, str] | None = None  # name -> source

    def _served(self) -> dict[str, str]:
        """``{robot name: source}`` of the robots served."""
        if self.sources is None:
            return {n: n for n in models.list_robots()}
        with self._lock:
            names = self._names
        if names is None:
            names = {self._load(src).name: src for src in self.sources}
            with self._lock:
                self._names = names
        return names

    def _load(self, source: str) -> Robot:
        return self._robots.get(source, lambda: models.load_robot(source))

    def robot_names(self) -> list[str]:
        """Names of the robots served (loads configured robot files: fails early)."""
        return sorted(self._served())

    def robot(self, ref: str | Robot) -> Robot:
        """The cached robot of a served name.

        Raises
        ------
        UnknownNameError
            Not one of :meth:`robot_names` (``field="robot"``).
        """
        name = ref.name if isinstance(ref, Robot) else ref
        served = self._served()
        if name not in served:
            raise UnknownNameError(
                f"robot {name!r} is not served here; robots: {sorted(served)}", field="robot"
            )
        return self._load(served[name])

    def dynamics(self, robot: Robot) -> Dynamics:
        """The dynamics of the served robot of that name (built once per description; the
        dynamics do not depend on a request's actuator-limit overrides)."""
        return shared_dynamics(self.robot(robot.name))

    def task(self, spec: TaskSpec | Task) -> Task:
        """The task of a decoded spec (named tasks from the cache), within the limits.

        Raises
        ------
        InvalidRequestError
            Longer than ``max_task_duration`` or more than ``max_intervals`` intervals
            (``field="task"``).
        """
        if isinstance(spec, Task):
            task = spec
        elif spec.name is not None:
            task = self._tasks.get(spec.fingerprint(), lambda: load_task(spec))
        else:
            task = load_task(spec)  # waypoints / samples: not cached
        duration, dt = float(task.duration), float(task.dt)
        if not duration <= self.max_task_duration:
            raise InvalidRequestError(
                f"task duration {fmt(duration)} s exceeds this service's limit of "
                f"{fmt(self.max_task_duration)} s",
                field="task",
            )
        if not duration / dt <= self.max_intervals:
            raise InvalidRequestError(
                f"task grid of {fmt(duration / dt)} intervals (duration {fmt(duration)} s, dt "
                f"{fmt(dt)} s) exceeds this service's limit of {self.max_intervals}",
                field="task",
            )
        return task

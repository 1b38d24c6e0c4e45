"""Answering request bodies, without Zenoh: :class:`RequestProcessor` and its :class:`Outcome`.

The server (:mod:`service.server`) hands each body to a processor, on a thread of its
pool or in a worker process (one processor per process, :mod:`service.workers`).
A processor caches robots, their dynamics and named tasks, decodes the request with the
declared models (:mod:`planner.requests`), plans or checks it within its time budget, and
encodes the reply; it never raises: errors become error outcomes.

Time budget
-----------
``allowed_planning_time`` (default ``default_planning_time``) counts from receipt at the
server: queueing time is part of it. The rest is passed to the planner as its budget; a
request whose budget is spent before planning starts, or whose plan comes back after it,
is answered ``timed_out``.

A request that cannot be planned in the time left is refused up front (``timed_out``,
"refused: ..."): each method states a lower bound of its cost
(:meth:`planner.methods.base.PlanningMethod.cost`; the closed forms' model is measured
on the 2-core reference machine and halved, see :mod:`planner.methods._closed_form`), so
a request is refused only when it could not be planned in time even on a machine twice
as fast; the rest is stopped by the deadline, which the closed-form resolution checks
every 64 steps and the collision check every 2,048 samples. The method's ``reserve``
(work after its last deadline check, e.g. the feedforward allocation) is kept back from
the deadline it is given.

Re-plans
--------
A request with ``replan`` is planned by :func:`planner.replan.replan_request` from the
plan its ``replan.from`` names, which the caller hands to :meth:`RequestProcessor.process`
(``previous``: the store lives in the server process, :mod:`service.plan_store`); the
outcome of every successful plan with an ``id`` carries the plan to keep (``keep``).

Numerical warnings
------------------
Floating-point events (overflow, invalid value, division by zero) of a request are
counted (``np.errstate(call=...)``, per request and thread), not printed; a worker
process (one request at a time) also counts any other ``RuntimeWarning``. The count is in
the request's log line (``numerical_warnings=37``).
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
import warnings
from collections import Counter, OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np

import models
import planner
from models import json_codec
from models.declared import fmt
from models.errors import InvalidRequestError, PlanningTimeout, UnknownNameError
from models.json_codec import canonical
from planner.methods.base import CostEstimate
from planner.replan import replan_request, task_fingerprint
from planner.requests import MAX_PLANNING_TIME
from service import wire
from service.outcome import Outcome
from service.plan_store import StoredPlan

__all__ = [
    "Outcome",
    "RequestProcessor",
]

log = logging.getLogger(__name__)

_TASK_CACHE_SIZE = 64


class RequestProcessor:
    """Answers request bodies without Zenoh; caches robots, dynamics and named tasks.

    One instance per server (thread pool) or per worker process (process pool); the
    caches are per instance, guarded by locks (workers share them).

    Parameters
    ----------
    robots
        Robot preset names (or TOML paths) served; default all presets. Requests name
        robots, never paths.
    default_planning_time
        Budget [s] for requests without ``allowed_planning_time``.
    max_task_duration
        Longest task accepted [s].
    max_intervals
        Most planning grid intervals (``duration / dt``) accepted. Both guard the problem
        size before any solver is built.
    limits
        Wire size limits.
    serialize_gil_bound
        Plan methods whose ``holds_gil`` is True one at a time (a lock; waiting counts
        against the request's budget): two of them on two threads would take twice as
        long each. No shipped method holds it any more (the closed forms run compiled
        CasADi code, the NLP runs IPOPT; both release the GIL), so the lock is for
        methods added later. For thread pools; off in worker processes.
    capture_warnings
        Also count Python-level ``RuntimeWarning``s (``warnings.catch_warnings``, which is
        process-wide: only where one request runs at a time, i.e. in worker processes).
    """

    def __init__(
        self,
        robots: Sequence[str] | None = None,
        default_planning_time: float = 60.0,
        max_task_duration: float = 3600.0,
        max_intervals: int = 100_000,
        limits: wire.WireLimits = wire.DEFAULT_LIMITS,
        serialize_gil_bound: bool = False,
        capture_warnings: bool = False,
    ) -> None:
        if not (math.isfinite(default_planning_time) and default_planning_time > 0.0):
            raise InvalidRequestError(
                f"default_planning_time = {default_planning_time}: must be > 0 s",
                field="default_planning_time",
            )
        self.default_planning_time = float(min(default_planning_time, MAX_PLANNING_TIME))
        self.max_task_duration = float(max_task_duration)
        self.max_intervals = int(max_intervals)
        self.limits = limits
        self.robot_sources = list(robots) if robots is not None else None
        self._lock = threading.Lock()
        self._robots: dict[str, Any] = {}  # source -> Robot
        self._names: dict[str, str] | None = None  # name -> source
        self._dynamics: dict[str, Any] = {}  # name -> Dynamics
        self._build_locks: dict[str, threading.Lock] = {}
        self._tasks: OrderedDict[str, Any] = OrderedDict()  # canonical spec -> Task
        self.serialize_gil_bound = bool(serialize_gil_bound)
        self._gil_bound = threading.Lock()  # one closed-form plan at a time (see above)
        self.capture_warnings = bool(capture_warnings)

    def settings(self) -> dict[str, Any]:
        """Constructor arguments (to build the same processor in a worker process)."""
        return {
            "robots": self.robot_sources,
            "default_planning_time": self.default_planning_time,
            "max_task_duration": self.max_task_duration,
            "max_intervals": self.max_intervals,
            "limits": self.limits,
            "serialize_gil_bound": self.serialize_gil_bound,
            "capture_warnings": self.capture_warnings,
        }

    def warm(self) -> None:
        """Load now what the first requests would otherwise wait for.

        Every served robot, its dynamics and the ``udmp-nlp`` builds of the named tasks'
        default grids (``planner.methods.udmp_nlp.named_task_intervals``; from the on-disk
        solver cache, compiled there on the first start). Called at ``serve`` time for each
        worker.
        """
        from planner.methods.udmp_nlp import named_task_intervals
        from problems.trajectory import TrajectoryNLP

        sizes = named_task_intervals()
        for name in self.robot_names():
            self.dynamics(name)
            for N in sizes:
                TrajectoryNLP.build(self.robot(name), N)

    # ----------------------------------------------------------------- caches
    def _load(self, source: str) -> Any:
        with self._lock:
            hit = self._robots.get(source)
        if hit is None:
            robot = models.load_robot(source)
            with self._lock:
                hit = self._robots.setdefault(source, robot)
        return hit

    def _allowed(self) -> dict[str, str]:
        if self.robot_sources is None:
            return {n: n for n in models.list_robots()}
        if self._names is None:
            names = {self._load(src).name: src for src in self.robot_sources}
            with self._lock:
                self._names = names
        return self._names

    def robot_names(self) -> list[str]:
        """Names of the robots served."""
        return sorted(self._allowed())

    def robot(self, name: str) -> Any:
        """The cached ``models.Robot`` of a served name.

        Raises
        ------
        UnknownNameError
            Not one of :meth:`robot_names`.
        """
        allowed = self._allowed()
        if name not in allowed:
            raise UnknownNameError(
                f"robot {name!r} is not served here; robots: {sorted(allowed)}", field="robot"
            )
        return self._load(allowed[name])

    def dynamics(self, name: str) -> Any:
        """The cached ``models.Dynamics`` of a served robot (built once per robot)."""
        robot = self.robot(name)
        with self._lock:
            hit = self._dynamics.get(name)
            lock = self._build_locks.setdefault(name, threading.Lock())
        if hit is not None:
            return hit
        with lock:  # one build per robot even when several workers ask at once
            with self._lock:
                hit = self._dynamics.get(name)
            if hit is None:
                hit = models.Dynamics(robot)
                with self._lock:
                    self._dynamics[name] = hit
        return hit

    def task(self, spec: str | dict[str, Any]) -> Any:
        """``planner.load_task(spec)``; named tasks are cached (LRU of 64 by name+params)."""
        if isinstance(spec, dict) and "name" not in spec:
            return planner.load_task(spec)  # waypoints / samples: not cached
        key = canonical(spec)
        with self._lock:
            hit = self._tasks.get(key)
            if hit is not None:
                self._tasks.move_to_end(key)
                return hit
        task = planner.load_task(spec)
        with self._lock:
            self._tasks[key] = task
            while len(self._tasks) > _TASK_CACHE_SIZE:
                self._tasks.popitem(last=False)
        return task

    # ----------------------------------------------------------------- requests
    def process(
        self,
        kind: str,
        payload: bytes,
        received: float | None = None,
        previous: StoredPlan | None = None,
    ) -> Outcome:
        """Answer one request body.

        Parameters
        ----------
        kind
            ``"plan"``, ``"check"``, ``"robots"`` or ``"tasks"``.
        payload
            The request body.
        received
            ``time.monotonic()`` at receipt (default now); the time budget counts from it.
        previous
            The plan a re-plan request's ``replan.from`` names, if the caller holds it.

        Returns
        -------
        Outcome
            Never raises: errors become error outcomes (internal ones are logged).
        """
        received = time.monotonic() if received is None else received
        fields: dict[str, Any] = {"id": None, "robot": None, "task": None, "method": None}
        kept: list[StoredPlan] = []
        events: Counter[str] = Counter()
        caught: list[warnings.WarningMessage] = []
        try:
            catch = warnings.catch_warnings(record=True) if self.capture_warnings else None
            with (
                np.errstate(divide="call", over="call", invalid="call", call=_counter(events)),
                catch if catch is not None else contextlib.nullcontext([]) as caught,
            ):
                if catch is not None:
                    warnings.simplefilter("always", RuntimeWarning)
                body = self._answer(kind, payload, received, fields, previous, kept)
        except Exception as exc:
            if wire.wire_code(exc) == "internal":
                log.exception("internal error on %s request id=%s", kind, fields["id"])
            decoding = fields["robot"] is None  # set right after a request is decoded
            return Outcome.error(exc, _count_warnings(fields, events, caught), decoding=decoding)
        fields = _count_warnings(fields, events, caught)
        return Outcome(True, body, "ok", fields, kept[0] if kept else None)

    def _answer(
        self,
        kind: str,
        payload: bytes,
        received: float,
        fields: dict[str, Any],
        previous: StoredPlan | None = None,
        kept: list[StoredPlan] | None = None,
    ) -> bytes:
        if kind == "plan":
            return self._plan(payload, received, fields, previous, kept)
        if kind == "check":
            return self._check(payload, received, fields)
        if kind == "robots":
            return wire.dumps(self.robots_body())
        if kind == "tasks":
            return wire.dumps(self.tasks_body())
        raise UnknownNameError(f"unknown query {kind!r}")

    def _plan(
        self,
        payload: bytes,
        received: float,
        fields: dict[str, Any],
        previous: StoredPlan | None = None,
        kept: list[StoredPlan] | None = None,
    ) -> bytes:
        req = wire.decode_plan_request(payload, limits=self.limits)
        fields.update(id=req.id, robot=req.robot, task=req.task_label, method=req.method)
        robot = self.robot(req.robot)
        budget = req.allowed_planning_time or self.default_planning_time
        task = self.task(req.task.to_spec())
        key = task_fingerprint(task)
        if req.replan is not None and previous is not None:
            previous.check(req.robot, key, req.replan.from_)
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
        method = planner.get_method(req.method)
        opts = method.options(req.options)
        span = duration if req.replan is None else max(duration - req.replan.t, 0.0)
        cost = method.cost(robot, span, dt, opts)
        self._refuse_unaffordable(cost, span, dt, budget, received)
        reserve = cost.reserve  # kept back from the method's deadline (module notes)
        dynamics = self.dynamics(req.robot)
        serialize = self.serialize_gil_bound and method.holds_gil
        wait = budget - (time.monotonic() - received)
        if serialize and not (wait > 0.0 and self._gil_bound.acquire(timeout=wait)):
            raise PlanningTimeout(
                f"allowed_planning_time = {fmt(budget)} s ran out waiting for a closed-form "
                f"planner ({time.monotonic() - received:.3f} s after receipt)",
                field="allowed_planning_time",
            )
        try:
            started = time.monotonic()
            remaining = budget - (started - received)
            if remaining - reserve <= 0.0:
                raise PlanningTimeout(
                    f"allowed_planning_time = {fmt(budget)} s ran out before planning started "
                    f"({started - received:.3f} s after receipt)",
                    field="allowed_planning_time",
                )
            if req.replan is None:
                plan = planner.plan_request(
                    req, robot=robot, dynamics=dynamics, task=task, time_budget=remaining - reserve
                )
            else:
                plan = replan_request(
                    req,
                    None if previous is None else previous.plan,
                    robot=robot,
                    dynamics=dynamics,
                    task=task,
                    time_budget=remaining - reserve,
                )
        finally:
            if serialize:
                self._gil_bound.release()
        done = time.monotonic()
        if done - received > budget:
            raise PlanningTimeout(
                f"planning took {done - received:.3f} s from receipt, over "
                f"allowed_planning_time = {fmt(budget)} s",
                field="allowed_planning_time",
            )
        if req.id is not None and kept is not None:
            kept.append(StoredPlan.of(plan, key))
        timing = {"queue": started - received, "plan": done - started}
        timing["total"] = time.monotonic() - received
        return wire.encode_plan_reply(plan, request_id=req.id, timing=timing)

    @staticmethod
    def _refuse_unaffordable(
        cost: CostEstimate, span: float, dt: float, budget: float, received: float
    ) -> None:
        """Refuse a request that cannot be planned in the time left (``span`` [s]: the
        time the plan covers, the rest of the task for a re-plan).

        Raises
        ------
        PlanningTimeout
            The method's lower bound of its cost exceeds the time left.
        """
        left = budget - (time.monotonic() - received)
        if cost.least > left:
            raise PlanningTimeout(
                f"refused: this plan takes at least {fmt(cost.least)} s ({fmt(span)} s of "
                f"task on a grid of dt {fmt(dt)} s: {fmt(span / dt)} "
                f"intervals), more than the {fmt(max(left, 0.0))} s left of "
                f"allowed_planning_time = {fmt(budget)} s; raise allowed_planning_time or "
                "the task's dt",
                field="allowed_planning_time",
            )

    def _check(self, payload: bytes, received: float, fields: dict[str, Any]) -> bytes:
        from service.check import check_reference

        req = wire.decode_check_request(payload, limits=self.limits)
        ref = req.reference
        fields.update(id=req.id, robot=req.robot, task=f"reference[{ref.t.size}]", method="check")
        robot = self.robot(req.robot)
        if ref.q.shape[1] != robot.n_dof:
            raise InvalidRequestError(
                f"reference.q has {ref.q.shape[1]} columns; robot {robot.name!r} has "
                f"n_dof = {robot.n_dof}",
                field="reference.q",
            )
        dynamics = self.dynamics(req.robot)
        started = time.monotonic()
        result = check_reference(
            robot,
            ref.t,
            ref.q,
            ref.w,
            ref.w_dot,
            faults=req.fault_pairs(),
            actuator_limits=req.actuator_limits,
            dynamics=dynamics,
            environment=req.environment,
        )
        done = time.monotonic()
        body: dict[str, Any] = {"schema": wire.CHECK_REPLY, "id": req.id, "robot": robot.name}
        for key, value in result.items():
            body[key] = wire.encode_array(value) if key in ("tau", "F", "unmet") else value
        body["timing"] = {
            "queue": started - received,
            "check": done - started,
            "total": time.monotonic() - received,
        }
        return wire.dumps(body)

    def robots_body(self) -> dict[str, Any]:
        """The ``robots-reply/1`` body: name, sizes, actuators and limits per robot."""
        robots = []
        for name in self.robot_names():
            r = self.robot(name)
            robots.append(
                {
                    "name": r.name,
                    "n_dof": int(r.n_dof),
                    "n_actuators": int(r.n_actuators),
                    "dof_names": list(r.dof_names),
                    "actuator_names": list(r.actuator_names),
                    "actuator_limits": json_codec.to_json(r.actuator_limits),
                    "home_q": json_codec.to_json(r.home_q),
                }
            )
        return {"schema": wire.ROBOTS_REPLY, "robots": robots}

    def tasks_body(self) -> dict[str, Any]:
        """The ``tasks-reply/1`` body: the named tasks and the planning methods."""
        return {
            "schema": wire.TASKS_REPLY,
            "tasks": list(planner.list_tasks()),
            "methods": list(planner.method_names()),
        }


def _counter(events: Counter[str]) -> Any:
    """A numpy error callback counting each floating-point event by kind."""

    def count(kind: str, _flag: int) -> None:
        events[kind] += 1

    return count


def _count_warnings(
    fields: dict[str, Any], events: Counter[str], caught: list[warnings.WarningMessage] | None
) -> dict[str, Any]:
    """``fields`` with ``numerical_warnings`` (floating-point events + RuntimeWarnings);
    other warnings caught are logged once each, as text."""
    n = sum(events.values())
    for w in caught or ():
        if issubclass(w.category, RuntimeWarning):
            n += 1
        else:
            log.warning("%s: %s", w.category.__name__, w.message)
    if n:
        fields["numerical_warnings"] = n
    return fields

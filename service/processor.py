"""Answering request bodies, without Zenoh: :class:`RequestProcessor` and its :class:`Outcome`.

The server (:mod:`service.server`) hands each body to a processor, on a thread of its
pool or in a worker process (one processor per process, :mod:`service.workers`).
A processor decodes the request once into its declared model (:mod:`planner.requests`),
prepares it against the robots and tasks it serves (its
:class:`~service.catalogue.ServedCatalogue`, :func:`planner.prepare`), plans or checks it
within its time budget (:func:`planner.solve_context`) and encodes the reply from its
model (:mod:`service.replies`); it never raises: errors become error outcomes.

Time budget
-----------
``allowed_planning_time`` (default ``default_planning_time``) counts from receipt at the
server: queueing time is part of it. The rest is passed to the planner as its budget; a
request whose budget is spent before planning starts, or whose plan comes back after it,
is answered ``timed_out``.

A request is prepared first (:func:`planner.prepare`: the served robot and its dynamics,
the task within this service's size limits, the start state checked against the robot;
milliseconds once a worker is warm), then admitted. One that cannot be planned in the
time left is refused then, before any planning (``timed_out``,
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
A request with ``replan`` is prepared with the plan its ``replan.from`` names, which the
caller hands to :meth:`RequestProcessor.process` (``previous``: the store lives in the
server process, :mod:`service.plan_store`); the outcome of every successful plan with an
``id`` carries the plan to keep (``keep``).

Numerical warnings
------------------
Counted per request (:class:`service.numerics.NumericalWarnings`) into its log line.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Sequence
from typing import Any

import planner
from models.declared import fmt
from models.errors import InvalidRequestError, PlanningTimeout, UnknownNameError
from planner.methods.base import CostEstimate
from planner.methods.context import Deadline, PlanningContext
from planner.prepare import prepare_check
from planner.requests import MAX_PLANNING_TIME
from service import wire
from service.catalogue import ServedCatalogue
from service.check import check_context
from service.numerics import NumericalWarnings
from service.outcome import Outcome
from service.plan_store import StoredPlan
from service.replies import CheckReply, PlanReplyBody, RobotsReply, TasksReply

__all__ = ["Outcome", "RequestProcessor"]

log = logging.getLogger(__name__)


class RequestProcessor:
    """Answers request bodies without Zenoh, against the robots and tasks it serves.

    One instance per server (thread pool) or per worker process (process pool); its
    catalogue's caches are shared by its threads.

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
        size before any grid is laid or solver built.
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
        self.catalogue = ServedCatalogue(robots, max_task_duration, max_intervals)
        self.limits = limits
        self.serialize_gil_bound = bool(serialize_gil_bound)
        self._gil_bound = threading.Lock()  # one GIL-bound plan at a time (see above)
        self.capture_warnings = bool(capture_warnings)

    def settings(self) -> dict[str, Any]:
        """Constructor arguments (to build the same processor in a worker process)."""
        return {
            "robots": self.catalogue.sources,
            "default_planning_time": self.default_planning_time,
            "max_task_duration": self.catalogue.max_task_duration,
            "max_intervals": self.catalogue.max_intervals,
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
            robot = self.catalogue.robot(name)
            self.catalogue.dynamics(robot)
            for N in sizes:
                TrajectoryNLP.build(robot, N)

    def robot_names(self) -> list[str]:
        """Names of the robots served."""
        return self.catalogue.robot_names()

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
        counted = NumericalWarnings(self.capture_warnings)
        try:
            with counted:
                if kind == "plan":
                    body = self._plan(payload, received, fields, previous, kept)
                elif kind == "check":
                    body = self._check(payload, received, fields)
                elif kind == "robots":
                    body = RobotsReply.of(map(self.catalogue.robot, self.robot_names())).encode()
                elif kind == "tasks":
                    body = TasksReply.of(planner.list_tasks(), planner.method_names()).encode()
                else:
                    raise UnknownNameError(f"unknown query {kind!r}")
        except Exception as exc:
            if wire.wire_code(exc) == "internal":
                log.exception("internal error on %s request id=%s", kind, fields["id"])
            decoding = fields["robot"] is None  # set right after a request is decoded
            return Outcome.error(exc, counted.into(fields), decoding=decoding)
        return Outcome(True, body, "ok", counted.into(fields), kept[0] if kept else None)

    def _plan(
        self,
        payload: bytes,
        received: float,
        fields: dict[str, Any],
        previous: StoredPlan | None,
        kept: list[StoredPlan],
    ) -> bytes:
        """Decode, prepare, admit, plan and encode one plan request (one pass down)."""
        req = wire.decode_plan_request(payload, limits=self.limits)
        fields.update(id=req.id, robot=req.robot, task=req.task_label, method=req.method)
        task_key = req.task.fingerprint()
        held = None
        if req.replan is not None and previous is not None:
            previous.check(req.robot, task_key, req.replan.from_)
            held = previous.plan
        budget = req.allowed_planning_time or self.default_planning_time
        ctx = planner.prepare(req, catalogue=self.catalogue, previous=held)
        serialize = self.serialize_gil_bound and ctx.method.holds_gil
        reserve = self._admit(ctx, budget, received)
        if serialize and not self._gil_bound.acquire(timeout=max(_left(budget, received), 0.0)):
            raise PlanningTimeout(
                f"allowed_planning_time = {fmt(budget)} s ran out waiting for a closed-form "
                f"planner ({time.monotonic() - received:.3f} s after receipt)",
                field="allowed_planning_time",
            )
        try:
            started = time.monotonic()
            remaining = _left(budget, received) - reserve  # kept back (module notes)
            if remaining <= 0.0:
                raise PlanningTimeout(
                    f"allowed_planning_time = {fmt(budget)} s ran out before planning started "
                    f"({started - received:.3f} s after receipt)",
                    field="allowed_planning_time",
                )
            plan = planner.solve_context(ctx.with_deadline(Deadline(remaining)))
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
        if req.id is not None:
            kept.append(StoredPlan.of(plan, task_key))
        timing = {"queue": started - received, "plan": done - started}
        timing["total"] = time.monotonic() - received
        return PlanReplyBody.of(plan, req.id, timing).encode()

    @staticmethod
    def _admit(ctx: PlanningContext, budget: float, received: float) -> float:
        """The time to keep back from the method's deadline (its cost's ``reserve``), or
        a refusal of a request that cannot be planned in the time left.

        Raises
        ------
        PlanningTimeout
            The method's lower bound of its cost exceeds the time left.
        """
        span, dt = float(ctx.t[-1] - ctx.t[0]), float(ctx.task.dt)
        cost: CostEstimate = ctx.method.cost(ctx.robot, span, dt, ctx.options)
        left = _left(budget, received)
        if cost.least > left:
            raise PlanningTimeout(
                f"refused: this plan takes at least {fmt(cost.least)} s ({fmt(span)} s of "
                f"task on a grid of dt {fmt(dt)} s: {fmt(span / dt)} "
                f"intervals), more than the {fmt(max(left, 0.0))} s left of "
                f"allowed_planning_time = {fmt(budget)} s; raise allowed_planning_time or "
                "the task's dt",
                field="allowed_planning_time",
            )
        return cost.reserve

    def _check(self, payload: bytes, received: float, fields: dict[str, Any]) -> bytes:
        """Decode, prepare, check and encode one check request."""
        req = wire.decode_check_request(payload, limits=self.limits)
        fields.update(
            id=req.id, robot=req.robot, task=f"reference[{req.reference.t.size}]", method="check"
        )
        ctx = prepare_check(req, catalogue=self.catalogue)
        started = time.monotonic()
        result = check_context(ctx)
        done = time.monotonic()
        timing = {"queue": started - received, "check": done - started}
        timing["total"] = time.monotonic() - received
        return CheckReply.of(
            result, robot=ctx.robot.name, request_id=req.id, timing=timing
        ).encode()


def _left(budget: float, received: float) -> float:
    """Seconds left [s] of a budget counted from ``received`` (``time.monotonic()``)."""
    return budget - (time.monotonic() - received)

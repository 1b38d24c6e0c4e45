"""The life of one Zenoh query of the service: :class:`QueryDesk`.

Zenoh runs each queryable's callback on its own thread, one query at a time, so the
callback (:meth:`QueryDesk.callback`) only checks the payload size, answers the cheap
information queries at once, takes a slot of the bounded queue and hands the work to
the pool; the ``Query`` is answered from the pool's callback and then finalised
(``with query:``), otherwise Zenoh would keep the client waiting until its timeout. With
all ``workers + queue_size`` slots taken the reply is an immediate ``busy`` error. Every
answer is counted by its code (the status reply's ``counts``) and logged.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import Future

import zenoh

from models.declared import fmt
from models.errors import InvalidRequestError
from service.body import WireLimits
from service.errors import ServiceBusyError, ServiceError
from service.outcome import Outcome

__all__ = ["INFO_KINDS", "QUEUED_KINDS", "QueryDesk"]

log = logging.getLogger("service.server")

_JSON = zenoh.Encoding.APPLICATION_JSON
#: Queries planned or checked by the pool, and those answered on the callback thread.
QUEUED_KINDS = ("plan", "check")
INFO_KINDS = ("robots", "tasks", "status")

#: ``answer(kind, payload, received) -> Outcome`` (information queries) and
#: ``submit(kind, payload, received) -> Future[Outcome]`` (the pool; RuntimeError once
#: it is closed).
Answer = Callable[[str, bytes, float], Outcome]
Submit = Callable[[str, bytes, float], Future]


class QueryDesk:
    """Takes the service's queries, queues them within bounds, replies and counts.

    Parameters
    ----------
    limits
        The body-size limit (checked before the body is copied out of Zenoh).
    workers, queue_size
        Requests planned at once, and requests that may wait; beyond both, ``busy``.
    answer, submit
        How an information query is answered, and how a plan or check is queued.
    """

    def __init__(
        self, limits: WireLimits, workers: int, queue_size: int, answer: Answer, submit: Submit
    ) -> None:
        self.limits = limits
        self.workers, self.queue_size = int(workers), int(queue_size)
        self._answer, self._submit = answer, submit
        self._slots = threading.BoundedSemaphore(self.workers + self.queue_size)
        self._lock = threading.Lock()
        self._in_flight = 0  # accepted, not yet answered
        self._counts: Counter[str] = Counter()
        self.closing = threading.Event()

    def tally(self) -> tuple[int, dict[str, int]]:
        """``(in flight, replies so far by code)``."""
        with self._lock:
            return self._in_flight, dict(self._counts)

    def callback(self, kind: str) -> Callable[[zenoh.Query], None]:
        """The queryable callback of ``<prefix>/<kind>``."""

        def on_query(query: zenoh.Query) -> None:
            received = time.monotonic()
            try:
                self._dispatch(kind, query, received)
            except Exception:  # never let an exception escape into Zenoh's thread
                log.exception("dispatch failed for %s", kind)
                exc = ServiceError("internal error while dispatching; see the server log")
                self._finish(kind, query, Outcome.error(exc), received)

        return on_query

    def _dispatch(self, kind: str, query: zenoh.Query, received: float) -> None:
        zbytes = query.payload
        size = 0 if zbytes is None else len(zbytes)
        if size > self.limits.max_payload_bytes:
            exc = InvalidRequestError(
                f"payload of {fmt(size / 2**20)} MiB exceeds the limit of "
                f"{fmt(self.limits.max_payload_bytes / 2**20)} MiB"
            )
            self._finish(kind, query, Outcome.error(exc), received)
            return
        payload = b"" if zbytes is None else zbytes.to_bytes()
        if kind in INFO_KINDS:  # cheap: answered on the callback thread
            self._finish(kind, query, self._answer(kind, payload, received), received)
            return
        if self.closing.is_set() or not self._slots.acquire(blocking=False):
            reason = (
                "shutting down"
                if self.closing.is_set()
                else f"all {self.workers} workers busy and {self.queue_size} requests queued"
            )
            self._finish(
                kind,
                query,
                Outcome.error(ServiceBusyError(f"service busy: {reason}; retry later")),
                received,
            )
            return
        with self._lock:
            self._in_flight += 1
        try:
            future = self._submit(kind, payload, received)
        except RuntimeError:  # the pool shut down between the check and the submit
            self._done(kind, query, received, None)
            return
        future.add_done_callback(lambda f: self._done(kind, query, received, f))

    def _done(self, kind: str, query: zenoh.Query, received: float, future: Future | None) -> None:
        try:
            if future is None or future.cancelled():
                outcome = Outcome.error(
                    ServiceBusyError("service busy: shutting down; retry later")
                )
            elif future.exception() is not None:
                exc = future.exception()
                log.error("worker failed on %s: %r", kind, exc)
                outcome = Outcome.error(
                    ServiceError(f"the worker failed ({type(exc).__name__}); see the server log")
                )
            else:
                outcome = future.result()
            self._finish(kind, query, outcome, received)
        finally:
            with self._lock:
                self._in_flight -= 1
            self._slots.release()

    def _finish(self, kind: str, query: zenoh.Query, outcome: Outcome, received: float) -> None:
        with self._lock:  # before the reply, so a following status query sees it
            self._counts[outcome.code] += 1
        self._reply(query, outcome)
        elapsed = time.monotonic() - received
        f = outcome.fields
        level = logging.DEBUG if kind in INFO_KINDS and outcome.ok else logging.INFO
        warned = f.get("numerical_warnings")
        log.log(
            level,
            "%s id=%s robot=%s task=%s method=%s status=%s time=%.3fs%s",
            kind,
            f.get("id"),
            f.get("robot"),
            f.get("task"),
            f.get("method"),
            outcome.code,
            elapsed,
            f" numerical_warnings={warned}" if warned else "",
        )

    @staticmethod
    def _reply(query: zenoh.Query, outcome: Outcome) -> None:
        try:
            with query:  # finalise: the client's get completes only then
                if outcome.ok:
                    # the congestion control of a reply follows the query's (clients: BLOCK)
                    query.reply(query.key_expr, outcome.body, encoding=_JSON)
                else:
                    query.reply_err(outcome.body, encoding=_JSON)
        except zenoh.ZError as exc:  # e.g. the session closed under us
            log.warning("could not reply: %s", exc)

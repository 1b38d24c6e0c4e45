"""The Zenoh planning service (``uvms-plan serve``).

Key space under a prefix (default ``uvms/planner``)::

    <prefix>/plan     plan-request/1  -> plan-reply/1    (worker pool)
    <prefix>/check    check-request/1 -> check-reply/1   (worker pool)
    <prefix>/robots   (no payload)    -> robots-reply/1
    <prefix>/tasks    (no payload)    -> tasks-reply/1
    <prefix>/status   (no payload)    -> status-reply/1
    <prefix>/alive/<zenoh id>         liveliness token while the service runs

Errors are Zenoh error replies (``reply.err``) with an ``error/1`` JSON body.

Threading
---------
Each query's life, from Zenoh's callback thread to its reply, is
:class:`~service.queries.QueryDesk`'s: a bounded queue in front of a pool; with all
``workers + queue_size`` slots taken the reply is an immediate ``busy`` error.

Two pools (``executor=``, :class:`~service.workers.WorkerPool`):

``"process"`` (default)
    Warm worker processes (spawned, each with its own caches; robots, dynamics and the
    default NLP builds are loaded when the service starts, so the first request does not
    pay for them): every method runs in parallel, at the cost of a copy of the
    request/reply bytes between processes. A worker that dies fails only the request it
    was planning, and is restarted. The ``Query`` stays in the server process.
``"thread"``
    Threads of the server process, cheaper in memory. IPOPT (``udmp-nlp``) serialises its
    MUMPS calls process-wide (about 90 % of a solve; two solves on two threads took 4.5 s
    against 1.85 s for one), so NLP solves gain nothing from threads. The closed-form
    methods run compiled CasADi code that releases the GIL (``benchmarks/closed_form.py``)
    and are not serialised; methods whose ``holds_gil`` is True are planned one at a time
    (a lock; the wait counts against the budget) while other work proceeds.

Shutdown (SIGTERM, :meth:`PlannerServer.close`): queued requests are answered ``busy``;
running ones get ``shutdown_grace`` seconds, then are stopped and answered ``busy``.

Time budget
-----------
``allowed_planning_time`` counts from receipt at the server, queueing included (see
:mod:`service.processor`, which answers the bodies).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from concurrent.futures import Future
from typing import Any

import zenoh

from models.errors import InvalidRequestError, UnknownNameError
from planner.methods import method_names
from service import wire
from service.errors import ServiceError
from service.plan_store import DEFAULT_MAX_BYTES, DEFAULT_MAX_PLANS, PlanStore
from service.processor import Outcome, RequestProcessor
from service.queries import INFO_KINDS, QUEUED_KINDS, QueryDesk
from service.replies import StatusReply
from service.workers import EXECUTORS, WorkerPool
from service.zconfig import DEFAULT_PREFIX, ConfigLike, server_config

__all__ = ["DEFAULT_PREFIX", "Outcome", "PlannerServer", "RequestProcessor"]

log = logging.getLogger(__name__)

#: Bytes a message may exceed the body limit by and still reach the size check [bytes].
_MESSAGE_MARGIN = 1 << 20


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("uvms-planner")
    except Exception:  # not installed as a distribution
        return "unknown"


# --------------------------------------------------------------------------- server


class PlannerServer:
    """The planning service on a Zenoh session.

    Parameters
    ----------
    config
        Zenoh configuration: a JSON5 file path, JSON5 text, a dict or a ``zenoh.Config``.
        TLS, ``transport/auth/usrpwd`` and ``access_control`` are set there. Without it
        the server is an embedded router on ``tcp/127.0.0.1:7447``, scouting off.
    connect
        Endpoint(s) of an existing router to join instead.
    listen
        Endpoint(s) to listen on (overrides the configuration).
    prefix
        Key-space prefix (no wildcards; must not start with a digit or ``@``).
    workers
        Requests planned at the same time.
    queue_size
        Requests that may wait for a worker; beyond that replies are ``busy``.
    executor
        ``"process"`` (default) or ``"thread"`` (see the module notes).
    warm
        Load robots, dynamics and default NLP builds into every worker at :meth:`start`.
    shutdown_grace
        Seconds [s] :meth:`close` lets running requests finish before it stops them.
    robots, default_planning_time, max_task_duration, max_intervals, limits
        See :class:`RequestProcessor`.
    plan_store_size, plan_store_mb
        Most plans kept for re-plans, and their most memory [MiB]
        (:mod:`service.plan_store`; 0 keeps none).
    """

    def __init__(
        self,
        config: ConfigLike = None,
        *,
        connect: str | Sequence[str] | None = None,
        listen: str | Sequence[str] | None = None,
        prefix: str = DEFAULT_PREFIX,
        workers: int = 2,
        queue_size: int = 8,
        executor: str = "process",
        warm: bool = True,
        shutdown_grace: float = 2.0,
        robots: Sequence[str] | None = None,
        default_planning_time: float = 60.0,
        max_task_duration: float = 3600.0,
        max_intervals: int = 100_000,
        limits: wire.WireLimits = wire.DEFAULT_LIMITS,
        plan_store_size: int = DEFAULT_MAX_PLANS,
        plan_store_mb: float = DEFAULT_MAX_BYTES / 2**20,
    ) -> None:
        prefix = prefix.strip("/")
        if (
            not prefix
            or prefix[0].isdigit()
            or prefix[0] == "@"
            or any(c in prefix for c in "*$?#")
        ):
            raise InvalidRequestError(
                f"prefix {prefix!r}: must be a non-empty key without wildcards, not starting "
                "with a digit or '@'",
                field="prefix",
            )
        if workers < 1:
            raise InvalidRequestError(f"workers = {workers}: must be >= 1", field="workers")
        if queue_size < 0:
            raise InvalidRequestError(
                f"queue_size = {queue_size}: must be >= 0", field="queue_size"
            )
        if not (math.isfinite(shutdown_grace) and shutdown_grace >= 0.0):
            raise InvalidRequestError(
                f"shutdown_grace = {shutdown_grace}: must be >= 0 s", field="shutdown_grace"
            )
        if executor not in EXECUTORS:
            raise UnknownNameError(
                f"executor {executor!r}: valid: {list(EXECUTORS)}", field="executor"
            )
        self.prefix = prefix
        self.workers = int(workers)
        self.queue_size = int(queue_size)
        self.executor = executor
        self.warm = bool(warm)
        self.shutdown_grace = float(shutdown_grace)
        self.processor = RequestProcessor(
            robots,
            default_planning_time=default_planning_time,
            max_task_duration=max_task_duration,
            max_intervals=max_intervals,
            limits=limits,
            serialize_gil_bound=(executor == "thread"),
        )
        self.limits = limits
        self.store = PlanStore(plan_store_size, int(plan_store_mb * 2**20))
        self._zconfig = server_config(
            config,
            connect=connect,
            listen=listen,
            max_message_size=limits.max_payload_bytes + _MESSAGE_MARGIN,
        )
        self.desk = QueryDesk(limits, self.workers, self.queue_size, self.process, self._submit)
        self._started_at: float | None = None
        self._pool: WorkerPool | None = None
        self._session: zenoh.Session | None = None
        self._declared: list[Any] = []

    # ----------------------------------------------------------------- lifecycle
    def start(self) -> PlannerServer:
        """Open the session, declare the queryables and the liveliness token.

        Raises
        ------
        ServiceError
            The session could not be opened (e.g. the listen port is taken).
        UVMSPlannerError
            A configured robot file cannot be loaded.
        """
        if self._session is not None:
            return self
        self.processor.robot_names()  # load the configured robots now: fail early
        pool = WorkerPool(
            self.executor, self.workers, self.processor, warm=self.warm, store=self.store
        )
        pool.start()
        self._pool = pool
        try:
            session = zenoh.open(self._zconfig)
        except zenoh.ZError as exc:
            pool.close(0.0)
            self._pool = None
            raise ServiceError(f"cannot open the Zenoh session: {exc}") from None
        self._session = session
        self.desk.closing.clear()
        self._started_at = time.monotonic()
        try:
            for kind in (*QUEUED_KINDS, *INFO_KINDS):
                self._declared.append(
                    session.declare_queryable(f"{self.prefix}/{kind}", self.desk.callback(kind))
                )
            self._declared.append(
                session.liveliness().declare_token(f"{self.prefix}/alive/{session.zid()}")
            )
        except BaseException:
            self.close()
            raise
        log.info(
            "serving on %s (zenoh id %s, %d %s workers, queue %d)",
            self.prefix,
            session.zid(),
            self.workers,
            self.executor,
            self.queue_size,
        )
        return self

    def close(self) -> None:
        """Stop taking requests, close the pool and the session.

        Requests still waiting in the queue are answered ``busy`` ("shutting down"), so
        are running ones still unfinished after ``shutdown_grace`` seconds.
        """
        if self._session is None:
            return
        self.desk.closing.set()
        for entity in reversed(self._declared):
            try:
                entity.undeclare()
            except zenoh.ZError:
                pass
        self._declared.clear()
        if self._pool is not None:
            self._pool.close(self.shutdown_grace)
            self._pool = None
        session, self._session = self._session, None
        session.close()
        log.info("closed %s", self.prefix)

    def __enter__(self) -> PlannerServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def session(self) -> zenoh.Session | None:
        """The open Zenoh session, or None."""
        return self._session

    # ----------------------------------------------------------------- info
    def status(self) -> dict[str, Any]:
        """The ``status-reply/1`` body: version, uptime [s], queue and request counts."""
        return self.status_reply().as_json()

    def status_reply(self) -> StatusReply:
        """The :class:`~service.replies.StatusReply` of this service now."""
        in_flight, counts = self.desk.tally()
        pool = self._pool
        running = pool.running if pool is not None else 0
        uptime = 0.0 if self._started_at is None else time.monotonic() - self._started_at
        return StatusReply.of(
            version=_version(),
            prefix=self.prefix,
            zenoh_id=str(self._session.zid()) if self._session is not None else None,
            uptime=uptime,
            executor=self.executor,
            workers=self.workers,
            queue_size=self.queue_size,
            running=running,
            queued=max(0, in_flight - running),
            counts=counts,
            robots=self.processor.robot_names(),
            methods=list(method_names()),
        )

    def process(self, kind: str, payload: bytes, received: float | None = None) -> Outcome:
        """Answer one request body in this thread, without Zenoh (tests, embedding)."""
        if kind == "status":
            return Outcome(True, self.status_reply().encode(), "ok", {})
        return self.store.serve(
            kind,
            payload,
            lambda previous: self.processor.process(kind, payload, received, previous),
        )

    def _submit(self, kind: str, payload: bytes, received: float) -> Future:
        pool = self._pool
        if pool is None:
            raise RuntimeError("pool closed")
        return pool.submit(kind, payload, received)

    def worker_pids(self) -> list[int]:
        """Process ids of the live worker processes (empty with ``executor="thread"``)."""
        return self._pool.pids() if self._pool is not None else []

"""The service's worker pool: :class:`WorkerPool`, on threads or on warm worker processes.

One slot per worker. A slot is a daemon thread of the server that takes requests from
one shared queue, one at a time; it plans them in the server process (``"thread"``) or
hands each to its own spawned worker process over a pipe (``"process"``).

Worker processes
----------------
Each worker process builds one :class:`~service.processor.RequestProcessor` and, before
it reports ready, warms it (:meth:`~service.processor.RequestProcessor.warm`: robots,
dynamics, the default NLP builds), so the first request does not pay for them.
:meth:`WorkerPool.start` waits until every worker is ready.

A worker acknowledges each request before it plans it. When a worker process dies
(a native crash, the OOM killer, ``kill -9``):

* the request it had acknowledged fails alone, as ``internal`` with the exit code;
* a request sent to it that it had not yet acknowledged is re-run on a fresh worker;
* the other workers and the requests queued for them are not touched;
* the slot starts (and warms) a new worker before it takes its next request.

A worker exits when the server process goes away (end of file on its pipe) and ignores
SIGINT (a Ctrl-C reaches the whole process group: the server decides).

Re-plans
--------
The pool holds the service's :class:`~service.plan_store.PlanStore` (in the server
process): the slot that takes a re-plan request looks up the plan it names and sends it
to the worker with the request; the plan a worker sends back with its reply is kept
there (see :mod:`service.plan_store` for why the store is not in the workers).

Shutdown
--------
:meth:`WorkerPool.close` cancels the requests still queued, lets the running ones finish
for ``grace`` seconds, then stops them: worker processes are terminated, and requests
running on threads (which cannot be interrupted) are answered at once and left to finish
on their daemon thread. Either way a stopped request is answered ``busy`` ("shutting
down"), and the pool closes within about ``grace`` + 1 s.
"""

from __future__ import annotations

import functools
import logging
import multiprocessing
import os
import queue
import signal
import threading
import time
from concurrent.futures import Future, InvalidStateError
from multiprocessing.connection import Connection, wait
from typing import Any

from service.errors import ServiceBusyError, ServiceError
from service.plan_store import PlanStore, StoredPlan
from service.processor import Outcome, RequestProcessor

__all__ = ["EXECUTORS", "WorkerPool"]

log = logging.getLogger(__name__)

#: The pool kinds: planning threads in the server process, or warm worker processes.
EXECUTORS = ("process", "thread")

_Job = tuple[Future, str, bytes, float]


def _shutting_down() -> Outcome:
    return Outcome.error(ServiceBusyError("service busy: shutting down; retry later"))


def _settle(future: Future, outcome: Outcome) -> None:
    try:
        future.set_result(outcome)
    except InvalidStateError:  # already answered by close() (thread pools)
        pass


def _worker_main(conn: Connection, settings: dict[str, Any], warm: bool) -> None:
    """Body of a worker process: warm up, report ready, then answer requests until EOF."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    processor = RequestProcessor(**settings)
    if warm:
        processor.warm()
    conn.send(("ready", os.getpid()))
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):  # the server process is gone
            return
        if job is None:
            return
        try:
            conn.send(("started",))
            conn.send(("done", processor.process(*job)))
        except OSError:
            return


class _Worker:
    """One worker process and the server's end of its pipe."""

    def __init__(self, settings: dict[str, Any], warm: bool) -> None:
        ctx = multiprocessing.get_context("spawn")  # never fork a process holding Zenoh
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(
            target=_worker_main, args=(child, settings, warm), name="uvms-planner-worker"
        )
        self.process.daemon = True
        self.process.start()
        child.close()  # so that the worker's death is an end of file here

    def wait_ready(self, timeout: float) -> None:
        if self.conn.poll(timeout):
            try:
                if self.conn.recv()[0] == "ready":
                    return
            except EOFError:
                pass
        self.stop(0.0)
        raise ServiceError(
            f"a worker process did not start within {timeout:.4g} s "
            f"(exit code {self.process.exitcode}); see the server log"
        )

    def stop(self, timeout: float) -> None:
        """Ask the worker to exit; terminate it after ``timeout`` seconds."""
        try:
            self.conn.send(None)
        except OSError:
            pass
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(5.0)
        self.conn.close()


class WorkerPool:
    """``workers`` slots that plan queued requests on threads or on warm processes.

    Parameters
    ----------
    executor
        ``"process"`` (spawned, warmed worker processes) or ``"thread"``.
    workers
        Number of slots (requests planned at once).
    processor
        The server's processor: thread slots use it; process slots build their own from
        its :meth:`~service.processor.RequestProcessor.settings`.
    warm
        Warm each worker (robots, dynamics, default NLP builds) before it is ready.
    start_timeout
        Seconds a worker process may take to start and warm up [s].
    store
        The plans kept for re-plans (default: a :class:`~service.plan_store.PlanStore`
        with its default bounds).
    """

    def __init__(
        self,
        executor: str,
        workers: int,
        processor: RequestProcessor,
        *,
        warm: bool = True,
        start_timeout: float = 600.0,
        store: PlanStore | None = None,
    ) -> None:
        self.executor = executor
        self.store = store if store is not None else PlanStore()
        self.workers = int(workers)
        self.processor = processor
        self.warm = bool(warm)
        self.start_timeout = float(start_timeout)
        self._settings = {**processor.settings(), "serialize_gil_bound": False}
        self._settings["capture_warnings"] = True  # one request at a time per process
        self._jobs: queue.SimpleQueue[_Job | None] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._running: set[Future] = set()
        self._procs: list[_Worker | None] = [None] * self.workers
        self._threads: list[threading.Thread] = []
        self._closing = threading.Event()

    # ----------------------------------------------------------------- lifecycle
    def start(self) -> None:
        """Start the slots; with processes, start every worker and wait until it is warm.

        Raises
        ------
        ServiceError
            A worker process did not start (its traceback is in the server log).
        """
        if self.executor == "process":
            started = [_Worker(self._settings, self.warm) for _ in range(self.workers)]
            try:
                for w in started:
                    w.wait_ready(self.start_timeout)
            except ServiceError:
                for w in started:
                    w.stop(0.0)
                raise
            self._procs = list(started)
        elif self.warm:
            self.processor.warm()
        for slot in range(self.workers):
            th = threading.Thread(
                target=self._serve, args=(slot,), name=f"uvms-planner-{slot}", daemon=True
            )
            th.start()
            self._threads.append(th)

    def close(self, grace: float = 2.0) -> None:
        """Cancel queued requests, give running ones ``grace`` seconds [s], stop the rest."""
        self._closing.set()
        while True:  # queued, not started: cancelled (the server answers them "busy")
            try:
                job = self._jobs.get_nowait()
            except queue.Empty:
                break
            if job is not None:
                job[0].cancel()
        for _ in self._threads:
            self._jobs.put(None)
        end = time.monotonic() + max(0.0, grace)
        for th in self._threads:
            th.join(max(0.0, end - time.monotonic()))
        for w in self._procs:  # running ones are past their grace: stop them
            if w is not None:
                w.stop(0.0 if any(th.is_alive() for th in self._threads) else 2.0)
        if self.executor == "process":  # the slots answer for their stopped workers
            for th in self._threads:
                th.join(1.0)
        with self._lock:  # threads cannot be interrupted: answer for them
            left, self._running = list(self._running), set()
        for future in left:
            _settle(future, _shutting_down())
        self._threads.clear()

    # ----------------------------------------------------------------- requests
    def submit(self, kind: str, payload: bytes, received: float) -> Future:
        """Queue one request; the future's result is its :class:`Outcome` (never raises).

        Raises
        ------
        RuntimeError
            The pool is closing.
        """
        if self._closing.is_set():
            raise RuntimeError("pool closed")
        future: Future = Future()
        self._jobs.put((future, kind, payload, received))
        return future

    @property
    def running(self) -> int:
        """Requests being planned now."""
        with self._lock:
            return len(self._running)

    def pids(self) -> list[int]:
        """Process ids of the live worker processes (empty for threads)."""
        return [w.process.pid for w in self._procs if w is not None and w.process.is_alive()]

    def _serve(self, slot: int) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            future, kind, payload, received = job
            if not future.set_running_or_notify_cancel():
                continue
            with self._lock:
                self._running.add(future)
            try:
                if self._closing.is_set():
                    outcome = _shutting_down()
                else:
                    request = (kind, payload, received)
                    outcome = self.store.serve(
                        kind, payload, functools.partial(self._run, slot, request)
                    )
            except ServiceError as exc:  # a worker could not be restarted
                outcome = _shutting_down() if self._closing.is_set() else Outcome.error(exc)
            except Exception as exc:  # a bug of the pool itself: answer, keep the slot
                log.exception("worker slot %d failed on %s", slot, kind)
                err = ServiceError(f"the worker slot failed ({type(exc).__name__})")
                outcome = Outcome.error(err)
            finally:
                with self._lock:
                    self._running.discard(future)
            _settle(future, outcome)

    def _run(
        self, slot: int, job: tuple[str, bytes, float], previous: StoredPlan | None
    ) -> Outcome:
        """One request on this slot's thread or worker, with the plan it re-plans."""
        if self.executor == "thread":
            return self.processor.process(*job, previous)
        return self._in_process(slot, (*job, previous))

    def _in_process(self, slot: int, job: tuple[str, bytes, float, Any]) -> Outcome:
        for _attempt in range(3):  # a request the worker never started is re-run
            worker = self._live_worker(slot)
            started = False
            try:
                worker.conn.send(job)
                while True:
                    ready = wait([worker.conn, worker.process.sentinel])
                    if worker.conn not in ready:
                        break  # died
                    msg = worker.conn.recv()
                    if msg[0] == "done":
                        return msg[1]
                    started = True
            except (EOFError, OSError):
                pass
            worker.process.join(1.0)
            code = worker.process.exitcode
            if self._closing.is_set():
                return _shutting_down()
            log.error(
                "worker process %s died (exit code %s) %s a %s request; restarting it",
                worker.process.pid,
                code,
                "while planning" if started else "before starting",
                job[0],
            )
            if started:
                return Outcome.error(
                    ServiceError(
                        f"the worker process planning this request died (exit code {code}); "
                        "it was restarted: retry the request"
                    )
                )
        return Outcome.error(ServiceError("worker processes keep dying; see the server log"))

    def _live_worker(self, slot: int) -> _Worker:
        worker = self._procs[slot]
        if worker is not None and worker.process.is_alive():
            return worker
        if worker is not None:
            worker.conn.close()
        worker = _Worker(self._settings, self.warm)
        self._procs[slot] = worker
        worker.wait_ready(self.start_timeout)
        return worker

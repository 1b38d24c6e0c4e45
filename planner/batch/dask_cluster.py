"""The Dask batch backend: a loopback ``LocalCluster`` (``local:N``) or a scheduler.

Both submit the job function with ``retries=2`` (re-runs of a task that raised; the job
function itself catches planning errors). A dead worker is restarted by its nanny and its
tasks re-run; a task that has killed ``1 + distributed.scheduler.allowed-failures``
(default 3) workers ends as ``KilledWorker``, and is then re-run alone: only a job that
kills its worker by itself is recorded as failed (``worker_died``).

A batch never waits for a cluster without workers. A local cluster keeps its nannies
through slow restarts (Dask closes a nanny for good when its restarted worker has not
registered within ``distributed.deploy.lost-worker-timeout``, 15 s by default: on a
loaded machine a worker that imports the planner takes longer, and a batch whose every
nanny was closed used to wait for ever); and when the scheduler has had no worker for
:data:`NO_WORKER_TIMEOUT` seconds, every job still waiting ends as ``worker_died``
("the Dask cluster has had no worker for ...").
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

from models.errors import InvalidRequestError
from planner.batch.local_pool import JobFunction, died
from planner.batch.manifest import BatchJob

__all__ = ["NO_WORKER_TIMEOUT", "dask_local_workers", "run_dask"]

#: Seconds without any worker after which the jobs still waiting fail (``worker_died``).
NO_WORKER_TIMEOUT = 120.0
#: How long a local nanny may take to bring a restarted worker back [s] before Dask gives
#: it up (``distributed.deploy.lost-worker-timeout``; Dask's default is 15 s).
LOCAL_RESTART_TIMEOUT = "600s"
#: Seconds between two looks at the cluster while a job is waiting.
_POLL = 1.0


def run_dask(
    jobs: Sequence[BatchJob],
    address: str,
    job_function: JobFunction,
    on_done: Callable[[BatchJob, dict, float], None],
    retries: int = 2,
    no_worker_timeout: float = NO_WORKER_TIMEOUT,
) -> None:
    """Run ``jobs`` on a Dask cluster (``local:N`` or a scheduler address), calling
    ``on_done(job, outcome, wall seconds)`` as each ends; ``no_worker_timeout`` [s]: how
    long the cluster may have no worker before the waiting jobs fail."""
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise InvalidRequestError(
            "dask: dask.distributed is not installed; pip install 'dask[distributed]'",
            field="dask",
        ) from exc
    import contextlib
    import uuid

    with contextlib.ExitStack() as stack:
        if address.startswith("local:"):
            n = dask_local_workers(address)
            stack.enter_context(
                dask.config.set({"distributed.deploy.lost-worker-timeout": LOCAL_RESTART_TIMEOUT})
            )
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                )
            )
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(address, timeout=30))
            except (OSError, TimeoutError) as exc:
                raise InvalidRequestError(
                    f"dask: cannot reach the scheduler at {address!r} ({exc})", field="dask"
                ) from exc
        tag = uuid.uuid4().hex[:8]
        submitted = {}
        for job in jobs:
            fut = client.submit(
                job_function,
                job.id,
                job.request,
                key=f"uvms-batch-{tag}-{job.id}",
                retries=retries,
                pure=False,
            )
            submitted[fut.key] = (fut, job, time.perf_counter())
        suspects: list[tuple[BatchJob, float]] = []
        watch = _WorkerWatch(client, no_worker_timeout)
        for fut in _completed(watch, [f for f, _, _ in submitted.values()]):
            _, job, t_sub = submitted.pop(fut.key)
            outcome = _dask_outcome(fut, job, watch)
            fut.release()
            if outcome is None:  # KilledWorker: the job, or a neighbour on its worker, crashed
                suspects.append((job, t_sub))
                continue
            on_done(job, outcome, time.perf_counter() - t_sub)
        # A worker that dies takes the tasks queued on it down too, and the scheduler counts
        # them as suspicious: re-run every KilledWorker job alone, so only a job that kills
        # its worker by itself is recorded as dead.
        for job, t_sub in suspects:
            fut = client.submit(
                job_function,
                job.id,
                job.request,
                key=f"uvms-batch-{tag}-{job.id}-alone",
                retries=0,
                pure=False,
            )
            outcome = _dask_outcome(fut, job, watch)
            fut.release()
            if outcome is None:
                outcome = died(
                    job,
                    "KilledWorker: the worker died while running this job "
                    "alone (crash, os._exit or out of memory)",
                    "worker_died",
                )
            on_done(job, outcome, time.perf_counter() - t_sub)


class _WorkerWatch:
    """Tells when the cluster has had no worker for longer than ``timeout`` [s]."""

    def __init__(self, client, timeout: float) -> None:
        self.client = client
        self.timeout = float(timeout)
        self._none_since: float | None = None

    def lost(self) -> bool:
        """True once the scheduler has had no worker for ``timeout`` seconds."""
        try:
            workers = len(self.client.scheduler_info(n_workers=-1)["workers"])
        except Exception:  # the scheduler itself is gone: no worker either
            workers = 0
        now = time.monotonic()
        if workers:
            self._none_since = None
            return False
        if self._none_since is None:
            self._none_since = now
        return now - self._none_since > self.timeout

    def message(self) -> str:
        return (
            f"the Dask cluster has had no worker for {self.timeout:g} s (every worker died "
            "and none came back): the job was not run"
        )


def _completed(watch: _WorkerWatch, futures: list):
    """Futures as they finish (``as_completed``); once the cluster has lost every worker
    for good, the unfinished ones are yielded too (their outcome says so)."""
    from dask.distributed import as_completed

    pending = as_completed(futures)
    waiting = set(futures)
    while waiting:
        for fut in pending.next_batch(block=False):
            waiting.discard(fut)
            yield fut
        if waiting and watch.lost():
            for fut in list(waiting):
                waiting.discard(fut)
                yield fut
            return
        if waiting:
            time.sleep(_POLL)


def _dask_outcome(fut, job: BatchJob, watch: _WorkerWatch) -> dict | None:
    """The job's outcome, or None if it ended as KilledWorker."""
    from dask.distributed import wait

    while not fut.done():
        try:
            wait(fut, timeout=_POLL)
        except TimeoutError:
            pass
        if not fut.done() and watch.lost():
            fut.cancel()
            return died(job, watch.message(), "worker_died")
    if fut.status == "error":
        exc = fut.exception()
        if type(exc).__name__ == "KilledWorker":
            return None
        return died(job, f"{type(exc).__name__}: {exc}", "internal")
    try:  # the result lives on a worker that may die before it is fetched
        return fut.result()
    except Exception as exc:
        return died(job, f"result lost: {type(exc).__name__}: {exc}", "internal")


def dask_local_workers(address: str) -> int:
    text = address.split(":", 1)[1]
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1 or n > 256:
        raise InvalidRequestError(
            f"dask: 'local:N' needs N in [1, 256], got {address!r}", field="dask"
        )
    return n

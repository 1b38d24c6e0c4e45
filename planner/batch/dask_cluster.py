"""The Dask batch backend: a loopback ``LocalCluster`` (``local:N``) or a scheduler.

Both submit the job function with ``retries=2`` (re-runs of a task that raised; the job
function itself catches planning errors). A dead worker is restarted by its nanny and its
tasks re-run; a task that has killed ``1 + distributed.scheduler.allowed-failures``
(default 3) workers ends as ``KilledWorker``, and is then re-run alone: only a job that
kills its worker by itself is recorded as failed (``worker_died``).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence

from models.errors import InvalidRequestError
from planner.batch.local_pool import JobFunction, died
from planner.batch.manifest import BatchJob

__all__ = ["dask_local_workers", "run_dask"]


def run_dask(
    jobs: Sequence[BatchJob],
    address: str,
    job_function: JobFunction,
    on_done: Callable[[BatchJob, dict, float], None],
    retries: int = 2,
) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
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
        for fut in as_completed([f for f, _, _ in submitted.values()]):
            _, job, t_sub = submitted.pop(fut.key)
            outcome = _dask_outcome(fut, job)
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
            outcome = _dask_outcome(fut, job)
            fut.release()
            if outcome is None:
                outcome = died(
                    job,
                    "KilledWorker: the worker died while running this job "
                    "alone (crash, os._exit or out of memory)",
                    "worker_died",
                )
            on_done(job, outcome, time.perf_counter() - t_sub)


def _dask_outcome(fut, job: BatchJob) -> dict | None:
    """The job's outcome, or None if it ended as KilledWorker."""
    from dask.distributed import wait

    wait(fut)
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

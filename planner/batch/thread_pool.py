"""A batch backend for short plans: a thread pool in this process.

Closed-form plans take tens of milliseconds and release the GIL inside their compiled
CasADi calls, so starting worker processes (each importing the planner and building its
dynamics, about a second) would cost more than the plans. The job function runs on
``workers`` threads; the results are handed to ``on_done`` on the calling thread, in
completion order. There is no crash isolation: use processes for anything that may take
the interpreter down, and for IPOPT (its MUMPS calls are serialised by a lock).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed

from planner.batch.local_pool import JobFunction
from planner.batch.manifest import BatchJob

__all__ = ["run_threads"]


def _timed(job_function: JobFunction, job: BatchJob) -> tuple[dict, float]:
    t0 = time.perf_counter()
    return job_function(job.id, job.request), time.perf_counter() - t0


def run_threads(
    jobs: Sequence[BatchJob],
    workers: int,
    job_function: JobFunction,
    on_done: Callable[[BatchJob, dict, float], None],
) -> None:
    """Run ``job_function(job.id, job.request)`` for every job on ``workers`` threads."""
    with ThreadPoolExecutor(max_workers=workers, thread_name_prefix="uvms-batch") as pool:
        futures = {pool.submit(_timed, job_function, job): job for job in jobs}
        for future in as_completed(futures):
            outcome, wall = future.result()
            on_done(futures[future], outcome, wall)

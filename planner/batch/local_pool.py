"""The default batch backend: a local ``spawn`` process pool that survives crashing jobs.

At most ``workers`` jobs are in flight, so when a worker dies (``BrokenProcessPool``) the
suspects are known: the pool is restarted, the suspects are re-run one at a time, and a
job that kills its worker when running alone is recorded as failed (code
``worker_died``); the other jobs complete.

When the parent dies (``kill -9`` of ``uvms-plan batch``) its workers exit (each watches
its parent's pid every :data:`PARENT_POLL` seconds, :func:`exit_with_parent`), and with
them the ``multiprocessing`` resource tracker, which ends when the last process holding
its pipe is gone: measured 1.9 s for two busy workers and the tracker.
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from models.errors import UVMSPlannerError
from planner.batch.manifest import BatchJob

__all__ = ["PARENT_POLL", "JobFunction", "died", "exit_with_parent", "run_local"]

JobFunction = Callable[[str, dict], dict]

#: How often a worker checks that its parent is alive [s].
PARENT_POLL = 0.5


def exit_with_parent(parent: int, poll: float = PARENT_POLL) -> None:
    """Pool initializer: end this worker process once ``parent`` (a pid) is gone.

    A daemon thread compares ``os.getppid()`` with ``parent`` every ``poll`` seconds (an
    orphan is re-parented, so its parent pid changes) and calls ``os._exit(1)``: nothing
    of the dead parent's batch is left to finish.
    """

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(poll)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def died(job: BatchJob, message: str, code: str = "worker_died") -> dict:
    """Outcome of a job whose worker died (or whose result could not be fetched)."""
    return {
        "id": job.id,
        "status": "failed",
        "plan": None,
        "error": {"code": code, "message": message, "field": None},
        "plan_time": math.nan,
        "worker": "",
    }


def run_local(
    jobs: Sequence[BatchJob],
    workers: int,
    job_function: JobFunction,
    on_done: Callable[[BatchJob, dict, float], None],
) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("spawn")

    def new_pool() -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=workers,
            mp_context=ctx,
            initializer=exit_with_parent,
            initargs=(os.getpid(),),
        )

    queue = deque(jobs)
    suspects: deque[BatchJob] = deque()
    running: dict[Any, tuple[BatchJob, float, bool]] = {}
    pool = new_pool()
    try:  # a pool that cannot start at all is an error, not N failed jobs
        pool.submit(os.getpid).result()
    except BrokenProcessPool as exc:
        pool.shutdown(wait=True, cancel_futures=True)
        raise UVMSPlannerError(
            "workers: the worker processes cannot start (the 'spawn' start method re-imports "
            'the main module: run from a script file with an `if __name__ == "__main__":` '
            "guard, not from stdin)",
            field="workers",
        ) from exc

    def submit(job: BatchJob, alone: bool) -> bool:
        """Submit, or put the job back if the pool broke meanwhile (returns success)."""
        try:
            running[pool.submit(job_function, job.id, job.request)] = (
                job,
                time.perf_counter(),
                alone,
            )
            return True
        except BrokenProcessPool:  # a running job killed its worker since the last wait
            (suspects if alone else queue).appendleft(job)
            return False

    try:
        while queue or suspects or running:
            submitted = True
            if suspects:  # after a crash: each suspect runs alone in a fresh pool
                if not running:
                    submitted = submit(suspects.popleft(), True)
            elif not any(alone for _, _, alone in running.values()):
                while submitted and len(running) < workers and queue:
                    submitted = submit(queue.popleft(), workers == 1)
            if submitted:
                done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            else:  # the pool is broken: every running future ends now
                done, _ = wait(list(running))
            broken: list[tuple[BatchJob, float, bool]] = []
            for fut in done:
                job, t_sub, alone = running.pop(fut)
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    broken.append((job, t_sub, alone))
                elif exc is not None:  # e.g. a result that does not pickle
                    msg = f"{type(exc).__name__}: {exc}"
                    on_done(job, died(job, msg, "internal"), time.perf_counter() - t_sub)
                else:
                    on_done(job, fut.result(), time.perf_counter() - t_sub)
            if not broken and submitted:
                continue
            for fut, (job, t_sub, alone) in list(running.items()):
                if fut.done() and fut.exception() is None:
                    on_done(job, fut.result(), time.perf_counter() - t_sub)
                else:
                    broken.append((job, t_sub, alone))
            running.clear()
            pool.shutdown(wait=True, cancel_futures=True)
            pool = new_pool()
            for job, t_sub, alone in broken:
                if alone:
                    msg = (
                        "the worker process died while running this job alone "
                        "(crash, os._exit or out of memory)"
                    )
                    on_done(job, died(job, msg), time.perf_counter() - t_sub)
                else:
                    suspects.append(job)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)

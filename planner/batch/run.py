"""``run_jobs``: run a batch on local processes or threads or Dask, write the results folder."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from models.errors import InvalidRequestError
from planner.batch.dask_cluster import run_dask
from planner.batch.local_pool import JobFunction, run_local
from planner.batch.manifest import BatchJob
from planner.batch.progress import Progress
from planner.batch.results import BatchResult, JobRecord, ResultsFolder, valid_results
from planner.batch.thread_pool import run_threads
from planner.batch.worker import plan_job

__all__ = ["run_jobs"]


def run_jobs(
    jobs: Sequence[BatchJob],
    out_dir: str | os.PathLike,
    *,
    workers: int | None = None,
    executor: str = "process",
    dask: str | None = None,
    resume: bool = False,
    max_jobs: int | None = None,
    job_function: JobFunction = plan_job,
    progress: bool = True,
    stream: Any = None,
) -> BatchResult:
    """Run a batch of plan jobs and write the results folder (see module docstring).

    Parameters
    ----------
    jobs
        From :func:`load_manifest` or :func:`jobs_from_requests`.
    out_dir
        Results folder (created).
    workers
        Local workers (default ``min(2, os.cpu_count())``); ignored with ``dask``.
    executor
        ``"process"`` (a ``spawn`` process pool, crash-isolated) or ``"thread"`` (threads
        in this process: no start-up, for closed-form plans; see
        :mod:`planner.batch.thread_pool`); ignored with ``dask``.
    dask
        ``"local:N"`` (a loopback LocalCluster of N workers) or a scheduler address
        ``"tcp://host:8786"``; None for the local pool.
    resume
        Skip jobs with valid results in ``out_dir``.
    max_jobs
        Run at most this many of the remaining jobs (the rest are left for ``resume``).
    job_function
        ``f(job_id, request) -> outcome dict`` (default :func:`plan_job`); must be
        importable by the workers. Tests use it to inject a crashing job.
    progress
        Show the progress bar / log lines on ``stream`` (default stderr).

    Returns
    -------
    BatchResult
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    if workers is None:
        workers = max(1, min(2, os.cpu_count() or 1))
    if not isinstance(workers, int) or workers < 1:
        raise InvalidRequestError(
            f"workers: must be an integer >= 1, got {workers!r}", field="workers"
        )
    if executor not in ("process", "thread"):
        raise InvalidRequestError(
            f"executor: must be 'process' or 'thread', got {executor!r}", field="executor"
        )
    if max_jobs is not None and (not isinstance(max_jobs, int) or max_jobs < 0):
        raise InvalidRequestError(
            f"max_jobs: must be an integer >= 0, got {max_jobs!r}", field="max_jobs"
        )
    keep = valid_results(out, jobs) if resume and out.exists() else []
    done_ids = {r.id for r in keep}
    todo = [j for j in jobs if j.id not in done_ids]
    if max_jobs is not None:
        todo = todo[:max_jobs]
    results = ResultsFolder(out, keep)
    bar = Progress(len(todo), stream=stream, enabled=progress)
    records: list[JobRecord] = []

    def on_done(job: BatchJob, outcome: dict, wall: float) -> None:
        rec = results.add(job, outcome, wall)
        records.append(rec)
        bar.update(rec)

    try:
        if todo:
            if dask is None and executor == "thread":
                run_threads(todo, workers, job_function, on_done)
            elif dask is None:
                run_local(todo, workers, job_function, on_done)
            else:
                run_dask(todo, dask, job_function, on_done)
    finally:
        results.close()
    if dask is None:
        backend = f"local:{workers}" if executor == "process" else f"threads:{workers}"
    elif dask.startswith("local:"):
        backend = f"dask-{dask}"
    else:
        backend = dask
    return BatchResult(
        out_dir=out,
        records=tuple(records),
        skipped=tuple(sorted(done_ids)),
        wall_time=time.perf_counter() - t0,
        backend=backend,
    )

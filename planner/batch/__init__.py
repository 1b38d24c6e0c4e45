"""Offline batch planning: many plan requests, local processes or threads, or Dask.

>>> from planner import batch
>>> jobs = batch.load_manifest("examples/batch_manifest.toml")      # doctest: +SKIP
>>> result = batch.run_jobs(jobs, "results/", workers=2)            # doctest: +SKIP
>>> result.n_ok, result.n_failed                                    # doctest: +SKIP

Execution
---------
* default: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn`` context and
  ``workers`` processes. At most ``workers`` jobs are in flight, so when a worker dies
  (``BrokenProcessPool``) the suspects are known: the pool is restarted, the suspects
  are re-run one at a time, and a job that kills its worker when running alone is
  recorded as failed (code ``worker_died``); the other jobs complete.
* ``executor="thread"``: ``workers`` threads of this process (no start-up, no crash
  isolation), for closed-form plans: tens of milliseconds each, spent in compiled CasADi
  code that releases the GIL (:mod:`~planner.batch.thread_pool`). ``uvms-plan batch``
  picks it when every job is a closed-form plan (``--executor auto``).
* ``dask="local:N"``: a ``dask.distributed.LocalCluster`` of N single-threaded worker
  processes listening on 127.0.0.1 only; ``dask="tcp://host:8786"``: an existing
  scheduler. Both submit the same job function with ``retries=2`` (re-runs of a task
  that raised; the job function itself catches planning errors). A dead worker is
  restarted by its nanny and its tasks re-run; a task that has killed
  ``1 + distributed.scheduler.allowed-failures`` (default 3) workers ends as
  ``KilledWorker`` and is recorded as failed (``worker_died``).

Each worker process caches robots and their CasADi dynamics (one build per worker).
Every job is a plan request (:class:`planner.requests.PlanRequest`, validated in the
worker, so a bad request is one failed job, not a failed batch).

Modules: :mod:`~planner.batch.manifest` (manifests, sweeps, job ids),
:mod:`~planner.batch.worker` (the job function), :mod:`~planner.batch.run` (``run_jobs``),
:mod:`~planner.batch.local_pool`, :mod:`~planner.batch.thread_pool` and
:mod:`~planner.batch.dask_cluster` (backends),
:mod:`~planner.batch.results` (records, the results folder),
:mod:`~planner.batch.fault_pairs` (the built-in ``fault-pairs`` sweep).

Output (``out_dir``)
--------------------
* ``<id>.npz``: the plan of each successful job (:meth:`planner.Plan.save`), written to a
  temporary name then renamed, so a crash never leaves a half-written plan. An id with
  characters outside ``[A-Za-z0-9_.-]`` gets them replaced by ``_`` and ``~`` plus 8 hex
  digits of its hash appended (:attr:`BatchJob.file_stem`), so ``"x/y"`` and ``"x_y"``
  never share a file; ids differing only in letter case are refused;
* ``summary.jsonl`` and ``summary.csv``: one line per finished job (``SUMMARY_COLUMNS``;
  the JSON line also holds the request and every scalar metric), appended and flushed as
  each job finishes, so a crash loses nothing that finished.

``resume=True`` keeps the jobs whose summary line says ``ok`` and whose plan file loads
(:meth:`planner.Plan.load`, which checks every array), rewrites the summaries with just
those lines, and runs the rest (failed jobs and corrupt plan files are run again). Without
``resume`` the summaries are started afresh. A request holding values JSON cannot carry
(``inf``, ``nan`` from TOML) fails alone with the decoder's error; its summary line spells
them ``"Infinity"``, ``"NaN"``.

Local workers exit when the batch process dies (``kill -9``): each watches its parent.
"""

from planner.batch.manifest import BatchJob, expand_sweep, job_id, jobs_from_requests, load_manifest
from planner.batch.results import (
    METRIC_COLUMNS,
    SUMMARY_COLUMNS,
    BatchResult,
    JobRecord,
    read_summary,
)
from planner.batch.run import run_jobs
from planner.batch.worker import plan_job

__all__ = [
    "METRIC_COLUMNS",
    "SUMMARY_COLUMNS",
    "BatchJob",
    "BatchResult",
    "JobRecord",
    "expand_sweep",
    "job_id",
    "jobs_from_requests",
    "load_manifest",
    "plan_job",
    "read_summary",
    "run_jobs",
]

"""Batch planning benchmark: jobs per second, 1 and 2 workers, processes, threads, Dask.

Prints JSON. The same job list runs six ways side by side: the local process pool
(``spawn``) with 1 and 2 workers, 1 and 2 threads of this process (``executor="thread"``)
and a loopback ``dask.distributed.LocalCluster`` with 1 and 2 single-threaded worker
processes. ``--fault-pairs`` also times ``uvms-plan batch fault-pairs -o DIR`` end to end
(a fresh interpreter: import, 37 plans, table and heat map) with threads and processes.
Jobs: ``udmp-closed-form`` plans of the default ``square`` of ``paper-uvms`` (10 s, 0.05 s
grid), each with one thruster failing at a different time, so no two jobs are identical.

Figures per configuration: ``wall_time`` [s] of :func:`planner.batch.run_jobs`
(including starting the pool or the cluster and the first CasADi build in every worker),
``jobs_per_second = n_jobs / wall_time``, the median ``plan_time`` inside the workers
[s], and ``speedup = jobs_per_second(2 workers) / jobs_per_second(1 worker)`` per
backend. On a 2-core machine the ideal speed-up is 2, less the start-up share and
whatever else runs on the machine (the JSON records the 1-minute load average
before and after the runs; with other work on the cores the speed-ups mean little).

Usage: ``python benchmarks/batch.py [--jobs 24] [--method udmp-closed-form] [--fault-pairs]``
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# This folder holds other benchmark scripts (service.py, ...) that would shadow the
# packages of the same name in the spawned workers, which inherit sys.path.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

from planner import batch  # noqa: E402


def make_jobs(n: int, method: str) -> list[batch.BatchJob]:
    """``n`` distinct jobs: thruster ``i % 8`` failing at ``1 + 0.25 * i`` s."""
    requests = [
        {
            "robot": "paper-uvms",
            "task": "square",
            "method": method,
            "faults": [{"actuator": i % 8, "time": 1.0 + 0.25 * i}],
        }
        for i in range(n)
    ]
    return batch.jobs_from_requests(requests)


def measure(jobs: list[batch.BatchJob], **kwargs) -> dict:
    with tempfile.TemporaryDirectory() as out:
        result = batch.run_jobs(jobs, out, progress=False, **kwargs)
    plan_times = [r.plan_time for r in result.records if r.ok]
    return {
        "backend": result.backend,
        "n_jobs": len(jobs),
        "n_ok": result.n_ok,
        "n_failed": result.n_failed,
        "wall_time": result.wall_time,
        "jobs_per_second": len(jobs) / result.wall_time,
        "median_plan_time": statistics.median(plan_times) if plan_times else None,
    }


def fault_pairs_cli(executor: str) -> dict:
    """Wall time of ``uvms-plan batch fault-pairs -o DIR`` (37 closed-form plans, the
    table and the heat map) in a fresh interpreter, and the batch part it reports."""
    with tempfile.TemporaryDirectory() as out:
        cmd = [sys.executable, "-m", "planner.cli", "batch", "fault-pairs", "-o", out]
        t0 = time.perf_counter()
        proc = subprocess.run(
            [*cmd, "--no-progress", "--executor", executor],
            capture_output=True,
            text=True,
            check=True,
            cwd=_HERE.parent,
        )
        wall = time.perf_counter() - t0
    line = next(x for x in proc.stdout.splitlines() if x.startswith("batch:"))
    batch_s = float(re.search(r" in ([0-9.]+) s on ", line).group(1))
    return {"command_wall_s": wall, "batch_wall_s": batch_s, "report": line}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=24)
    ap.add_argument("--method", default="udmp-closed-form")
    ap.add_argument("--fault-pairs", action="store_true", help="also time the fault-pairs CLI")
    args = ap.parse_args()
    jobs = make_jobs(args.jobs, args.method)
    load_before = os.getloadavg()[0]
    runs = {
        "local_1": measure(jobs, workers=1),
        "local_2": measure(jobs, workers=2),
        "threads_1": measure(jobs, workers=1, executor="thread"),
        "threads_2": measure(jobs, workers=2, executor="thread"),
        "dask_1": measure(jobs, dask="local:1"),
        "dask_2": measure(jobs, dask="local:2"),
    }
    out = {
        "benchmark": "batch",
        "method": args.method,
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        # 1-min load average before / after: other processes on the machine skew speed-ups
        "load_average_1min": [load_before, os.getloadavg()[0]],
        "runs": runs,
        "speedup_local": runs["local_2"]["jobs_per_second"] / runs["local_1"]["jobs_per_second"],
        "speedup_threads": runs["threads_2"]["jobs_per_second"]
        / runs["threads_1"]["jobs_per_second"],
        "speedup_dask": runs["dask_2"]["jobs_per_second"] / runs["dask_1"]["jobs_per_second"],
        "threads_over_local_2_workers": runs["threads_2"]["jobs_per_second"]
        / runs["local_2"]["jobs_per_second"],
        "dask_over_local_2_workers": runs["dask_2"]["jobs_per_second"]
        / runs["local_2"]["jobs_per_second"],
    }
    if args.fault_pairs:
        out["fault_pairs_cli"] = {e: fault_pairs_cli(e) for e in ("auto", "process")}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

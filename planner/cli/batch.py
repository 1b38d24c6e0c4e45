"""``uvms-plan batch``: plan many requests offline (local pool or Dask)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from models.errors import UVMSPlannerError
from planner.batch import fault_pairs
from planner.batch.manifest import load_manifest
from planner.batch.run import run_jobs
from planner.methods.registry import get_method, method_names
from planner.requests import PlanRequest
from planner.requests.options import ClosedFormOptions

__all__ = ["HELP", "add_arguments", "run"]

HELP = "plan many requests offline (local pool or Dask)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``uvms-plan batch``."""
    parser.add_argument(
        "manifest",
        help="manifest file (.toml with [[jobs]] / [sweep], or .jsonl), or the built-in "
        "sweep name 'fault-pairs'",
    )
    parser.add_argument("-o", "--out", required=True, help="results folder")
    parser.add_argument(
        "--workers", type=int, default=None, help="local workers (default: min(2, CPUs))"
    )
    parser.add_argument(
        "--executor",
        choices=("auto", "process", "thread"),
        default="auto",
        help="local workers as processes or as threads of this process; auto (default): "
        "threads when every job is a closed-form plan (tens of ms, no process start-up)",
    )
    parser.add_argument(
        "--dask",
        default=None,
        metavar="local:N|tcp://HOST:PORT",
        help="run on Dask: a loopback LocalCluster of N workers, or a scheduler",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="skip jobs whose plan file loads and whose summary line is ok",
    )
    parser.add_argument(
        "--max-jobs", type=int, default=None, help="run at most this many of the remaining jobs"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress output")
    fp = parser.add_argument_group("fault-pairs sweep")
    fp.add_argument("--robot", default="paper-uvms", help="robot (fault-pairs)")
    fp.add_argument("--task", default="square", help="task name or JSON spec (fault-pairs)")
    fp.add_argument("--method", default="udmp-closed-form", help="method (fault-pairs)")
    fp.add_argument(
        "--fault-time",
        type=float,
        default=0.0,
        help="time the two thrusters fail [s] (fault-pairs; default 0)",
    )
    fp.add_argument(
        "--starts",
        default=None,
        help="comma-separated NLP starts (initial guesses, or 'nearest': the nearest solved "
        "plan), each fault set solved from each, the better kept (fault-pairs; default for "
        "udmp-nlp: udmp-closed-form,nearest)",
    )


def _executor(choice: str, jobs: list) -> str:
    """``choice``, or for ``auto``: threads when every job's method is a closed form (its
    options are :class:`~planner.requests.ClosedFormOptions`), else processes."""
    if choice != "auto":
        return choice
    default = PlanRequest.model_fields["method"].default
    names = method_names()

    def closed_form(method: object) -> bool:  # a bad request is a failed job, decided later
        known = isinstance(method, str) and method in names
        return known and issubclass(get_method(method).options_type, ClosedFormOptions)

    closed = all(closed_form(job.request.get("method", default)) for job in jobs)
    return "thread" if closed else "process"


def run(args: argparse.Namespace) -> int:
    """Handler of ``uvms-plan batch``; returns the exit code.

    0 when every job succeeded, 1 when some failed, 2 for a bad manifest or arguments.
    """
    try:
        run = {
            "workers": args.workers,
            "dask": args.dask,
            "resume": args.resume,
            "max_jobs": args.max_jobs,
            "progress": not args.no_progress,
        }
        if args.manifest == "fault-pairs":
            task: Any = args.task
            if task.lstrip().startswith("{"):
                task = json.loads(task)
            starts = tuple(x.strip() for x in args.starts.split(",")) if args.starts else None
            sweep = {
                "robot": args.robot,
                "task": task,
                "method": args.method,
                "fault_time": args.fault_time,
                "starts": starts,
            }
            jobs = fault_pairs.fault_pairs_jobs(**sweep)
            executor = _executor(args.executor, jobs)
            # in stages: each fault set also starts from the nearest solved plan
            result = fault_pairs.run_fault_pairs(args.out, **sweep, executor=executor, **run)
        else:
            jobs = load_manifest(args.manifest)
            result = run_jobs(jobs, args.out, executor=_executor(args.executor, jobs), **run)
        if args.manifest == "fault-pairs":
            table = fault_pairs.fault_pairs_table(args.out, robot=args.robot)
            csv_path, png_path = fault_pairs.write_fault_pairs_report(table, args.out)
            print(fault_pairs.format_fault_pairs(table))
            print(f"fault-pairs table: {csv_path}")
            print(f"fault-pairs heat map: {png_path}")
    except (UVMSPlannerError, json.JSONDecodeError) as exc:
        print(f"uvms-plan batch: error: {exc}", file=sys.stderr)
        return 2
    print(
        f"batch: {result.n_ok} ok, {result.n_failed} failed, {len(result.skipped)} skipped "
        f"(resume) in {result.wall_time:.1f} s on {result.backend}; results in {result.out_dir}"
    )
    if args.manifest == "fault-pairs":
        # A fault set the planner proves infeasible is the sweep's finding, not a failure
        # of the run: exit 1 only for other errors.
        unexpected = [
            r for r in result.records if not r.ok and (r.error or {}).get("code") != "infeasible"
        ]
        return 0 if not unexpected else 1
    return 0 if result.n_failed == 0 else 1

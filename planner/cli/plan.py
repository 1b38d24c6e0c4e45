"""``uvms-plan plan``: plan one task, print a summary, save the plan."""

from __future__ import annotations

import argparse

import planner
from models import json_codec
from planner.cli._args import (
    add_current_argument,
    add_environment_argument,
    add_fault_argument,
    add_option_arguments,
    add_task_arguments,
    environment_spec,
    method_options,
    parse_faults,
    task_spec,
)

__all__ = ["HELP", "add_arguments", "run"]

HELP = "plan one task and print a summary"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Robot, task, method, faults, method options, time budget and output files."""
    parser.add_argument("--robot", default="paper-uvms", help="preset name or robot .toml file")
    add_task_arguments(parser)
    parser.add_argument("--method", default="udmp-closed-form", choices=list(planner.METHODS))
    add_fault_argument(parser)
    add_option_arguments(parser)
    add_environment_argument(parser)
    parser.add_argument("--time-budget", type=float, default=None, help="planning time budget [s]")
    add_current_argument(parser, "plan in this ocean current, NED [m/s] (e.g. 0,0.3,0)")
    parser.add_argument("--out", default=None, help="write the plan to this .npz file")
    parser.add_argument("--json", default=None, help="write metrics and stats to this JSON file")


def run(args: argparse.Namespace) -> int:
    """Plan, print :meth:`planner.Plan.summary_rows`, write ``--out`` / ``--json``."""
    options = method_options(args.options, args.option)
    plan = planner.plan(
        args.robot,
        task_spec(args.task, args.task_params),
        method=args.method,
        faults=parse_faults(args.fault),
        options=options,
        time_budget=args.time_budget,
        environment=environment_spec(args.environment, args.current),
    )
    print(_table(plan.summary_rows()))
    if args.out:
        plan.save(args.out)
        print(f"  written: {args.out}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(json_codec.dumps({"metrics": plan.metrics, "stats": plan.stats}, indent=2))
    return 0


def _table(rows: list[tuple[str, str]]) -> str:
    """Two aligned columns, indented by two spaces."""
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)

"""``uvms-plan``: the command line.

Subcommands: robots, tasks, plan, simulate, compare, serve, request, batch.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable, Sequence

from models.errors import InvalidRequestError, UVMSPlannerError

__all__ = ["main"]


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def _cmd_robots(args: argparse.Namespace) -> int:
    import models

    for name in models.list_robots():
        r = models.load_robot(name)
        print(
            f"{name:<12} {r.n_dof} dof, {r.n_thrusters} thrusters + {r.n_joints} joints  "
            f"{r.description}"
        )
    return 0


def _cmd_tasks(args: argparse.Namespace) -> int:
    import planner

    for name, desc in planner.list_tasks().items():
        print(f"{name:<24} {desc}")
    return 0


def _parse_faults(items: Sequence[str]) -> list[tuple[str | int, float]]:
    faults = []
    for item in items or ():
        act, _, time = item.partition("@" if "@" in item else ":")
        if not time:
            raise InvalidRequestError(
                f"--fault {item!r}: expected ACTUATOR@TIME (or ACTUATOR:TIME), e.g. T1@6.0",
                field="faults",
            )
        try:
            t = float(time)
        except ValueError:
            raise InvalidRequestError(
                f"--fault {item!r}: time {time!r} is not a number", field="faults"
            ) from None
        faults.append((int(act) if act.isdigit() else act, t))
    return faults


def _task_spec(args: argparse.Namespace):
    params = json.loads(args.task_params) if args.task_params else {}
    if args.task.endswith(".json"):
        with open(args.task, encoding="utf-8") as fh:
            return json.load(fh)
    return {"name": args.task, "params": params} if params else args.task


def _cmd_plan(args: argparse.Namespace) -> int:
    import planner

    options = json.loads(args.options) if args.options else {}
    for item in args.option:
        key, sep, value = item.partition("=")
        if not sep:
            raise InvalidRequestError(f"--option {item!r}: expected KEY=VALUE", field="options")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    options = options or None
    plan = planner.plan(
        args.robot,
        _task_spec(args),
        method=args.method,
        faults=_parse_faults(args.fault),
        options=options,
        time_budget=args.time_budget,
    )
    print(_table(plan.summary_rows()))
    if args.out:
        plan.save(args.out)
        print(f"  written: {args.out}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"metrics": plan.metrics, "stats": plan.stats}, fh, indent=2)
    return 0


def _add_plan_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="paper-uvms", help="preset name or robot .toml file")
    p.add_argument(
        "--task", default="square", help="task name (see `uvms-plan tasks`) or .json spec"
    )
    p.add_argument(
        "--task-params", default=None, help="task parameters as JSON, e.g. '{\"ramp\": true}'"
    )
    p.add_argument(
        "--method",
        default="udmp-closed-form",
        choices=["pseudoinverse", "udmp-closed-form", "udmp-nlp"],
    )
    p.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="ACTUATOR@TIME",
        help="failed actuator from TIME s on, e.g. T1@6 (repeatable)",
    )
    p.add_argument("--options", default=None, help="method options as one JSON object")
    p.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="one method option (value parsed as JSON if it can be); repeatable",
    )
    p.add_argument("--time-budget", type=float, default=None, help="planning time budget [s]")
    p.add_argument("--out", default=None, help="write the plan to this .npz file")
    p.add_argument("--json", default=None, help="write metrics and stats to this JSON file")


def _optional(sub, name: str, help: str, module: str, add: str, run: str) -> None:
    """Register a subcommand whose implementation lives in another module."""
    p = sub.add_parser(name, help=help)
    try:
        mod = importlib.import_module(module)
        getattr(mod, add)(p)
        p.set_defaults(func=getattr(mod, run))
    except (ImportError, AttributeError) as exc:
        err = str(exc)

        def unavailable(args: argparse.Namespace, _err: str = err) -> int:
            print(f"uvms-plan {name}: not available in this installation ({_err})", file=sys.stderr)
            return 2

        p.set_defaults(func=unavailable)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="uvms-plan",
        description="Dynamics-based motion planning for underwater vehicle-manipulator systems.",
    )
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("robots", help="list the preset robots").set_defaults(func=_cmd_robots)
    sub.add_parser("tasks", help="list the named tasks").set_defaults(func=_cmd_tasks)
    p = sub.add_parser("plan", help="plan one task and print a summary")
    _add_plan_arguments(p)
    p.set_defaults(func=_cmd_plan)
    _optional(
        sub,
        "simulate",
        "simulate a plan in closed loop",
        "planner.compare",
        "add_simulate_arguments",
        "run_simulate",
    )
    _optional(
        sub,
        "compare",
        "compare methods on a scenario and write a report",
        "planner.compare",
        "add_compare_arguments",
        "run_compare",
    )
    _optional(
        sub,
        "serve",
        "run the Zenoh planning service",
        "service.cli",
        "add_serve_arguments",
        "run_serve",
    )
    _optional(
        sub,
        "request",
        "ask a running service for a plan",
        "service.cli",
        "add_request_arguments",
        "run_request",
    )
    _optional(
        sub,
        "batch",
        "plan many requests offline (local pool or Dask)",
        "planner.batch",
        "add_batch_arguments",
        "run_batch",
    )
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return int(func(args) or 0)
    except UVMSPlannerError as exc:
        print(f"uvms-plan {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

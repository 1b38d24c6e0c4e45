"""``uvms-plan``: the command line, one module per subcommand.

Subcommands: robots, tasks, plan, simulate, compare (modules here, each with ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``), and serve, request (from
``service.cli``) and batch (from ``planner.batch``), which are registered when they
import (a missing optional dependency makes them print why instead).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable, Sequence

from models.errors import UVMSPlannerError
from planner.cli import compare, plan, robots, simulate, tasks

__all__ = ["build_parser", "main"]

#: (name, module) of the subcommands defined in this package, in the order of the help.
_SUBCOMMANDS = (
    ("robots", robots),
    ("tasks", tasks),
    ("plan", plan),
    ("simulate", simulate),
    ("compare", compare),
)

#: (name, help, module, add-arguments function, run function) of the subcommands that
#: live in other packages.
_ELSEWHERE = (
    ("serve", "run the Zenoh planning service", "service.cli", "add_serve_arguments", "run_serve"),
    (
        "request",
        "ask a running service for a plan",
        "service.cli",
        "add_request_arguments",
        "run_request",
    ),
    (
        "batch",
        "plan many requests offline (local pool or Dask)",
        "planner.batch",
        "add_batch_arguments",
        "run_batch",
    ),
)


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
    """The ``uvms-plan`` parser with every subcommand (``args.func`` runs the one given)."""
    ap = argparse.ArgumentParser(
        prog="uvms-plan",
        description="Dynamics-based motion planning for underwater vehicle-manipulator systems.",
    )
    sub = ap.add_subparsers(dest="command", required=True)
    for name, mod in _SUBCOMMANDS:
        p = sub.add_parser(name, help=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(func=mod.run)
    for spec in _ELSEWHERE:
        _optional(sub, *spec)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``uvms-plan`` with ``argv`` (default ``sys.argv[1:]``); the exit code.

    A :class:`models.errors.UVMSPlannerError` from a subcommand is printed as
    ``uvms-plan <command>: error: ...`` and gives 2.
    """
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return int(func(args) or 0)
    except UVMSPlannerError as exc:
        print(f"uvms-plan {args.command}: error: {exc}", file=sys.stderr)
        return 2

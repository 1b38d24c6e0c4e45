"""``uvms-plan``: the command line, one module per subcommand.

Subcommands: robots, tasks, plan, simulate, compare, show, batch (modules here, each with
``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``), and those that other
installed packages add through the ``uvms_planner.commands`` entry points (a
:class:`Subcommand` each): ``serve`` and ``request`` come from :mod:`service.cli` that
way, so the planner never imports the service or Zenoh. A subcommand that cannot be
loaded (a missing optional dependency) prints why instead.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from importlib.metadata import entry_points
from typing import Any, NamedTuple

from models.errors import UVMSPlannerError

__all__ = ["ENTRY_POINTS", "Subcommand", "build_parser", "main"]

#: Entry-point group of the subcommands other packages add.
ENTRY_POINTS = "uvms_planner.commands"


class Subcommand(NamedTuple):
    """A subcommand another package adds (the value of its entry point)."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], Any]
    run: Callable[[argparse.Namespace], int]


def _own() -> list[tuple[str, Subcommand]]:
    """The subcommands of this package, in the order of the help."""
    from planner.cli import batch, compare, plan, robots, show, simulate, tasks

    mods = {
        "robots": robots,
        "tasks": tasks,
        "plan": plan,
        "simulate": simulate,
        "compare": compare,
        "show": show,
        "batch": batch,
    }
    return [(n, Subcommand(m.HELP, m.add_arguments, m.run)) for n, m in mods.items()]


def _unavailable(name: str, err: str) -> Subcommand:
    def run(args: argparse.Namespace) -> int:
        print(f"uvms-plan {name}: not available in this installation ({err})", file=sys.stderr)
        return 2

    return Subcommand(f"(not available: {err})", lambda parser: None, run)


def _plugins() -> list[tuple[str, Subcommand]]:
    """The subcommands of the ``uvms_planner.commands`` entry points, by name."""
    out = []
    for ep in sorted(entry_points(group=ENTRY_POINTS), key=lambda e: e.name):
        try:
            out.append((ep.name, ep.load()))
        except ImportError as exc:  # e.g. an optional dependency is missing
            out.append((ep.name, _unavailable(ep.name, str(exc))))
    return out


def build_parser() -> argparse.ArgumentParser:
    """The ``uvms-plan`` parser with every subcommand (``args.func`` runs the one given)."""
    ap = argparse.ArgumentParser(
        prog="uvms-plan",
        description="Dynamics-based motion planning for underwater vehicle-manipulator systems.",
    )
    sub = ap.add_subparsers(dest="command", required=True)
    for name, command in [*_own(), *_plugins()]:
        p = sub.add_parser(name, help=command.help)
        command.add_arguments(p)
        p.set_defaults(func=command.run)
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

"""``uvms-plan compare``: several methods on one scenario, side by side, into a report."""

from __future__ import annotations

import argparse
import sys

from models.errors import UVMSPlannerError
from planner.comparison import list_scenarios, load_scenario, run_comparison
from planner.comparison.scenarios import scenario_text

__all__ = ["HELP", "add_arguments", "run"]

HELP = "compare methods on a scenario and write a report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The scenario (name or file), method selection, report folder and switches."""
    parser.add_argument(
        "scenario", nargs="?", help="scenario name (see --list) or path to a scenario .toml"
    )
    parser.add_argument("--list", action="store_true", help="list the named scenarios")
    parser.add_argument("--methods", help="comma-separated method labels/names to run")
    parser.add_argument("--out", default=None, help="report folder (default: compare-<name>)")
    parser.add_argument("--no-sim", action="store_true", help="plans only, no closed loop")
    parser.add_argument("--no-plots", action="store_true", help="do not write PNGs")
    parser.add_argument(
        "--show-scenario",
        action="store_true",
        help="print the scenario file (to copy and edit) and exit",
    )


def run(args: argparse.Namespace) -> int:
    """Run the comparison and print its report; 0 on success, 1 if any method failed,
    2 on bad input."""
    if args.list:
        for k, v in list_scenarios().items():
            print(f"{k:28s} {v}")
        return 0
    if not args.scenario:
        print("compare: give a scenario name or file (--list shows the names)", file=sys.stderr)
        return 2
    try:
        scn = load_scenario(args.scenario)
        if args.show_scenario:
            print(scenario_text(scn))
            return 0
        methods = [m.strip() for m in args.methods.split(",")] if args.methods else None
        out = args.out or f"compare-{scn.name}"
        res = run_comparison(
            scn, methods=methods, out_dir=out, simulate=not args.no_sim, plots=not args.no_plots
        )
    except UVMSPlannerError as e:
        print(f"compare: error: {e}", file=sys.stderr)
        return 2
    print(res.text)
    print(f"\nreport written to {out}/ ({len(res.files)} files)")
    return 1 if any(r["status"] != "ok" for r in res.rows.values()) else 0

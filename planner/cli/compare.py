"""``uvms-plan compare``: several methods on one scenario, side by side, into a report."""

from __future__ import annotations

import argparse
import sys

from models.errors import UVMSPlannerError
from planner.comparison import list_scenarios, load_scenario, run_comparison
from planner.comparison.scenarios import scenario_text

#: Row statuses that mean a method gave no result (exit status 1); "violations" is a result.
FAILED_STATUSES = ("failed", "sim-failed", "diverged")

__all__ = ["HELP", "add_arguments", "run"]

HELP = "compare methods on a scenario and write a report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The scenario (name or file), method selection, report folder and switches."""
    parser.add_argument(
        "scenario", nargs="?", help="scenario name (see --list) or path to a scenario .toml"
    )
    parser.add_argument("--list", action="store_true", help="list the named scenarios")
    parser.add_argument(
        "--all",
        action="store_true",
        help="run every named scenario into --out DIR (one folder each) and write "
        "DIR/paper-reproduction.md",
    )
    parser.add_argument("--jobs", type=int, default=2, help="--all: worker processes (default 2)")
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
    if args.all:
        return _run_all(args)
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
    # a plan with violations is a result (the report says what); a method that failed is not
    return 1 if any(r["status"] in FAILED_STATUSES for r in res.rows.values()) else 0


def _run_all(args: argparse.Namespace) -> int:
    """``--all``: every named scenario, the reproduction page, its claims table printed."""
    from planner.comparison.reproduction import claims_table, run_all

    out = args.out or "compare-all"
    try:
        results, page = run_all(out, jobs=args.jobs, plots=not args.no_plots)
    except UVMSPlannerError as e:
        print(f"compare: error: {e}", file=sys.stderr)
        return 2
    print(claims_table(results))
    for r in results:
        print(f"{r['name']}: {r['wall_time']:.1f} s")
    print(f"\npage written to {page}; reports in {out}/<scenario>/")
    not_ok = [f"{r['name']}/{k}: {s}" for r in results for k, s in r["status"].items() if s != "ok"]
    if not_ok:
        print(f"not ok: {', '.join(not_ok)}", file=sys.stderr)
    failed = [s for r in results for s in r["status"].values() if s in FAILED_STATUSES]
    return 1 if failed else 0

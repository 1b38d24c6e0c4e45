"""What the safety constraints cost the NLP: solves with and without them, side by side.

Problem: paper-uvms, the ramped square (12.5 s), T1 and T5 failed at 6 s (and without
faults), N = 100 and 200 intervals, cold solves (kinematic guess) through
:class:`problems.TrajectoryNLP` directly.

Variants, run in turn in the same process (so machine load hits both alike), each
``--repeat`` times, medians reported:

* ``plain``: no collision rows (``collisions=False``), no thrust reserve, no heading band:
  the NLP before the safe-plans issue;
* ``safe``: the defaults: link/hull/self clearance rows at 5 samples per link, 10 %
  thrust reserve, +-45 deg heading band;
* ``safe_rows_only``: the clearance rows without reserve and band (what the rows alone
  cost).

Every solve's plan is checked afterwards (:func:`planner.violations.plan_violations`,
21 points per link): ``min_clearance`` says whether the plain NLP would have collided.

Prints one JSON object: per (N, faults) the median wall time, iterations, IPOPT's
evaluation share, min clearance, and the ratios ``safe / plain``.

Run: ``python benchmarks/safety.py [--N 100 200] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from typing import Any

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import models
import planner
from planner.requests.environment import Environment
from planner.violations import plan_violations
from problems.trajectory import NLPOptions, NLPSettings, TrajectoryNLP, interval_masks

FAULTS = {"none": [], "T1+T5@6s": [(0, 6.0), (4, 6.0)]}
VARIANTS = {
    "plain": (False, {"thrust_reserve": 0.0, "heading_band": math.inf}),
    "safe": (True, {}),
    "safe_rows_only": (True, {"thrust_reserve": 0.0, "heading_band": math.inf}),
}


def _problem(robot: models.Robot, nlp: TrajectoryNLP, N: int, faults: list) -> dict[str, Any]:
    task = planner.load_task("square", ramp=True)
    t = np.linspace(0.0, task.duration, N + 1)
    q0 = np.array(robot.home_q)
    ee_ref = nlp.dynamics.ee_position(q0) + task.position(t)
    return {"t": t, "ee_ref": ee_ref, "q0": q0, "masks": interval_masks(robot, faults, t)}


def _solve(robot: models.Robot, nlp: TrajectoryNLP, d: dict, settings: dict) -> dict[str, Any]:
    t0 = time.perf_counter()
    res = nlp.solve(
        d["t"], d["ee_ref"], d["q0"], masks=d["masks"], settings=NLPSettings(**settings)
    )
    wall = time.perf_counter() - t0
    _, safety = plan_violations(
        robot, d["t"], np.asarray(res.q), np.asarray(res.F), Environment.parse(None, "env")
    )
    return {
        "wall_s": wall,
        "iterations": res.iterations,
        "eval_s": res.eval_time,
        "success": bool(res.success),
        "min_clearance_m": safety["min_clearance"],
        "closest_pair": safety["closest_pair"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=[100, 200])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = models.load_robot("paper-uvms")
    out: dict[str, Any] = {
        "problem": "paper-uvms ramped square, cold solves",
        "repeat": args.repeat,
        "load_average": os.getloadavg()[0],
        "cases": {},
    }
    for N in args.N:
        nlps = {
            name: TrajectoryNLP.build(robot, N, NLPOptions(collisions=rows))
            for name, (rows, _) in VARIANTS.items()
        }
        for fname, faults in FAULTS.items():
            data = _problem(robot, nlps["plain"], N, faults)
            runs: dict[str, list[dict[str, Any]]] = {name: [] for name in VARIANTS}
            for _ in range(args.repeat):
                for name, (_, settings) in VARIANTS.items():  # interleaved
                    runs[name].append(_solve(robot, nlps[name], data, settings))
            case: dict[str, Any] = {}
            for name, rs in runs.items():
                case[name] = {
                    "wall_s": statistics.median(r["wall_s"] for r in rs),
                    "iterations": statistics.median(r["iterations"] for r in rs),
                    "eval_s": statistics.median(r["eval_s"] for r in rs),
                    "success": all(r["success"] for r in rs),
                    "min_clearance_m": rs[0]["min_clearance_m"],
                    "closest_pair": rs[0]["closest_pair"],
                }
            for name in ("safe", "safe_rows_only"):
                case[f"ratio_{name}_over_plain"] = case[name]["wall_s"] / case["plain"]["wall_s"]
            out["cases"][f"N={N} faults={fname}"] = case
    out["load_average_end"] = os.getloadavg()[0]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

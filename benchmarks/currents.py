"""What a current costs the NLP: solves in still water and in currents, side by side.

Problem: paper-uvms, the ramped square (12.5 s), T1 and T5 failed at 6 s, N intervals,
cold solves (kinematic guess) through :class:`problems.TrajectoryNLP` directly.

Variants, interleaved in one process (machine load hits all alike), ``--repeat`` times
each, medians reported:

* ``still``: the still-water build (``options.current`` off), no current;
* ``current_zero``: the build with the current parameter, ``v_c = 0`` (what the
  parameter alone costs);
* ``cross_0.3``: the same build, 0.3 m/s across the vehicle (towards east);
* ``oblique_0.28``: the same build, ``[0.2, -0.2, 0]`` m/s.

The current is a parameter: after its one build, every current is solved by the same
NLP (``builds`` lists each build's cache hit and time; the later solves never rebuild).
Prints one JSON object with the load average, per variant the median wall time,
iterations, IPOPT's evaluation share, the peak thrust share and the ratios to ``still``.

Run: ``python benchmarks/currents.py [--N 100] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from typing import Any

import numpy as np

# Run from anywhere: this folder's scripts must not shadow the packages.
_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != _HERE]

import models  # noqa: E402
import planner  # noqa: E402
from planner.violations import usage_ratio  # noqa: E402
from problems.trajectory import NLPOptions, TrajectoryNLP, interval_masks  # noqa: E402

FAULTS = [(0, 6.0), (4, 6.0)]
VARIANTS = {
    "still": (False, None),
    "current_zero": (True, [0.0, 0.0, 0.0]),
    "cross_0.3": (True, [0.0, 0.3, 0.0]),
    "oblique_0.28": (True, [0.2, -0.2, 0.0]),
}


def _problem(robot: models.Robot, nlp: TrajectoryNLP, N: int) -> dict[str, Any]:
    task = planner.load_task("square", ramp=True)
    t = np.linspace(0.0, task.duration, N + 1)
    q0 = np.array(robot.home_q)
    ee_ref = nlp.dynamics.ee_position(q0) + task.position(t)
    return {"t": t, "ee_ref": ee_ref, "q0": q0, "masks": interval_masks(robot, FAULTS, t)}


def _solve(robot: models.Robot, nlp: TrajectoryNLP, d: dict, current: Any) -> dict[str, Any]:
    t0 = time.perf_counter()
    res = nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"], current=current)
    wall = time.perf_counter() - t0
    share = float(np.max(usage_ratio(np.asarray(res.F), np.asarray(robot.actuator_limits))))
    failed = float(np.abs(np.asarray(res.F)[np.asarray(d["masks"]) < 0.5]).max())
    return {
        "wall_s": wall,
        "ipopt_s": res.ipopt_time,
        "iterations": res.iterations,
        "eval_s": res.eval_time,
        "success": bool(res.success),
        "peak_share": float(share),
        "failed_max_N": failed,
        "hold_share": (res.holding or {}).get("hold_share"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = models.load_robot("paper-uvms")
    builds, nlps = {}, {}
    for with_current in (False, True):
        nlp = TrajectoryNLP.build(robot, args.N, NLPOptions(current=with_current))
        nlps[with_current] = nlp
        builds["current" if with_current else "still"] = {
            "cache_hit": nlp.cache_hit,
            "build_s": nlp.build_time,
        }
    problem = _problem(robot, nlps[False], args.N)
    runs: dict[str, list[dict]] = {k: [] for k in VARIANTS}
    for _ in range(args.repeat):
        for name, (with_current, current) in VARIANTS.items():
            runs[name].append(_solve(robot, nlps[with_current], problem, current))
    again = TrajectoryNLP.build(robot, args.N, NLPOptions(current=True))
    builds["current, asked again"] = {"cache_hit": again.cache_hit, "build_s": again.build_time}
    out: dict[str, Any] = {
        "problem": f"paper-uvms ramped square, T1+T5 at 6 s, N = {args.N}, cold",
        "loadavg": os.getloadavg(),
        "repeat": args.repeat,
        "builds": builds,
        "variants": {},
    }
    base = statistics.median(r["wall_s"] for r in runs["still"])
    for name, rs in runs.items():
        wall = statistics.median(r["wall_s"] for r in rs)
        out["variants"][name] = {
            "wall_s": wall,
            "ipopt_s": statistics.median(r["ipopt_s"] for r in rs),
            "iterations": statistics.median(r["iterations"] for r in rs),
            "eval_share": statistics.median(r["eval_s"] / r["ipopt_s"] for r in rs),
            "success": all(r["success"] for r in rs),
            "peak_share": max(r["peak_share"] for r in rs),
            "failed_max_N": max(r["failed_max_N"] for r in rs),
            "hold_share": rs[0]["hold_share"],
            "ratio_to_still": wall / base,
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

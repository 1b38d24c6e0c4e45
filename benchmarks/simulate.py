"""Closed-loop rollout benchmark: wall time of a rollout as a ratio to simulated time.

Prints JSON. Scenario ``square-unified`` (paper sec. 7.3: paper-uvms, the square with its
start/stop ramp, thrusters 1 and 5 failing at 6 s, sensor noise, 10 % model error, Healey
thrusters, plant RK4 at 2 ms, control and allocation QP (OSQP) at 100 Hz). Measured side by
side for the plans of ``pseudoinverse`` and ``udmp-closed-form``: the plan time, the
closed-loop build time (CasADi plant + controller + QP, once per scenario), and the rollout
wall time (median of ``--repeat`` runs) with its ratio to the simulated time and to the plan
time. Also the ``--duration 10`` variant: the first 10 s of the rollout.

Usage: ``python benchmarks/simulate.py [--repeat 3] [--thrusters healey]``
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import planner
from planner.comparison import load_scenario
from planner.simulation import ClosedLoop


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--thrusters", default=None, help="override the scenario's model")
    ap.add_argument("--methods", default="pseudoinverse,udmp-closed-form")
    args = ap.parse_args()

    scn = load_scenario("square-unified")
    robot = scn.load_robot()
    faults = robot.normalize_faults(scn.faults)
    thrusters = args.thrusters or scn.thrusters
    t0 = time.perf_counter()
    loop = ClosedLoop(robot, model_error=scn.model_error, seed=scn.seed, thrusters=thrusters)
    build = time.perf_counter() - t0
    out = {
        "benchmark": "simulate",
        "scenario": scn.name,
        "machine": {
            "python": platform.python_version(),
            "processor": platform.processor(),
            "machine": platform.machine(),
        },
        "settings": {
            "dt": loop.dt,
            "control_dt": loop.control_dt,
            "thrusters": thrusters,
            "noise": scn.noise,
            "model_error": scn.model_error,
            "allocation_backend": loop.allocation_backend,
            "repeat": args.repeat,
        },
        "build_time_s": build,
        "methods": {},
    }
    for method in args.methods.split(","):
        t0 = time.perf_counter()
        try:
            plan = planner.plan(robot, scn.task, method=method, faults=faults)
        except Exception as e:
            out["methods"][method] = {"status": "plan failed", "error": f"{type(e).__name__}: {e}"}
            continue
        plan_time = time.perf_counter() - t0
        res = {"plan_time_s": plan_time}
        for label, duration in (("full", None), ("first_10s", 10.0)):
            walls = []
            for _ in range(args.repeat):
                ro = loop.run(plan, faults=faults, noise=scn.noise, duration=duration)
                walls.append(ro.metrics["wall_time"])
            wall = statistics.median(walls)
            res[label] = {
                "simulated_s": ro.duration,
                "control_steps": len(ro.t) - 1,
                "wall_s_median": wall,
                "wall_s_all": walls,
                "ratio_wall_to_simulated": wall / ro.duration,
                "ratio_wall_to_plan_time": wall / plan_time,
                "us_per_control_step": 1e6 * wall / (len(ro.t) - 1),
            }
        out["methods"][method] = res
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

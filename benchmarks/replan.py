"""Re-plan benchmark (issue 14): warm re-plans after an unforeseen fault, side by side with
a cold full plan in the same run, in this process and through the service.

Problem: paper-uvms, the ramped square (12.5 s), a ``udmp-nlp`` plan with ``N = 200``
intervals made without faults. Re-plans at t = 4, 6 and 8 s with T1 and T5 failed at
that instant, from the plan's state perturbed by 2 cm (position), 5 cm/s (body-frame
linear velocity) and 1 deg (attitude), each in a seeded random direction, ``--repeats``
states per instant.

* ``cold_full_plan``: ``planner.plan`` of the ``N = 200`` plan, ``--cold-runs`` times
  (the figures are the runs after the first, which also loads the build);
* ``warm``: ``planner.replan(plan, t, state, faults)``: wall time and IPOPT iterations
  of every re-plan, their median and 95th percentile, and ``ratio_to_cold_full_plan``
  (median over the cold full plan's median); ``first_s`` is the first re-plan of the
  process (it assembles the horizon's build and its IPOPT instance), not in the
  statistics;
* ``cold_replan``: the same re-plans without the plan (a ``TaskAnchor``: the cold start
  of ``udmp-nlp``, the task at the same place): what the warm start buys;
* ``checks``: over the warm re-plans, the worst of: status, failed thrusters' largest
  ``|F|`` [N], peak ``|F| / limit`` (the reserve keeps it at 0.9), smallest clearance
  [m], end-effector error after the catch-up window [m], start state error;
* ``service``: a ``PlannerServer`` in this process (warm process pool, 2 workers) and a
  ``PlannerClient`` on loopback: the ``N = 200`` plan with an id, then the same re-plans
  over the wire (``replan.from``): ``round_trip`` at the client, ``plan`` the server's
  planning time (``timing.plan``), ``overhead`` their difference (decode, queue, the
  plan store, the worker pipe, encode, transfer); ``not_held``: one re-plan from an id
  the service never held (a cold solve, ``stats.replan.held`` false).

The machine is shared: the load average is recorded at the start and the end, and every
ratio is taken inside this run. Prints one JSON object::

    python benchmarks/replan.py [--repeats 5] [--cold-runs 3] [--no-service]
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import time
from pathlib import Path

import numpy as np

# Run as a script, this folder is sys.path[0]: drop it (it holds a module named like the
# service package, benchmarks/service.py).
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import models  # noqa: E402
import planner  # noqa: E402
from planner.requests import PlanRequest  # noqa: E402

TASK = {"name": "square", "params": {"ramp": True}}
TIMES = (4.0, 6.0, 8.0)
FAILED = ("T1", "T5")


def _summary(values: list[float]) -> dict[str, float]:
    v = np.asarray(values, dtype=float)
    return {
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "min": float(v.min()),
        "max": float(v.max()),
        "n": int(v.size),
    }


def _states(plan: planner.Plan, repeats: int, seed: int) -> list[tuple[float, dict]]:
    """``(t, {"q", "w"})``: the plan's state at each instant, perturbed (module notes)."""
    rng = np.random.default_rng(seed)
    out = []
    for t in TIMES:
        for _ in range(repeats):
            q = np.array([np.interp(t, plan.t, plan.q[:, j]) for j in range(plan.q.shape[1])])
            w = np.array([np.interp(t, plan.t, plan.w[:, j]) for j in range(plan.w.shape[1])])
            units = rng.normal(size=(3, 3))
            units /= np.linalg.norm(units, axis=1, keepdims=True)
            q[:3] += 0.02 * units[0]
            w[:3] += 0.05 * units[1]
            q[3:6] += np.radians(1.0) * units[2]
            out.append((t, {"q": q, "w": w}))
    return out


def _faults(t: float) -> list[tuple[str, float]]:
    return [(name, t) for name in FAILED]


def _checks(robot: models.Robot, plans: list[planner.Plan], states: list) -> dict:
    failed = [robot.actuator_names.index(n) for n in FAILED]
    worst = {
        "statuses": sorted({p.stats["status"] for p in plans}),
        "failed_thrust_max_N": 0.0,
        "thrust_peak_ratio_max": 0.0,
        "min_clearance_m": np.inf,
        "ee_error_after_catch_up_max_m": 0.0,
        "start_state_error_max": 0.0,
    }
    for plan, (_, state) in zip(plans, states):
        worst["failed_thrust_max_N"] = max(
            worst["failed_thrust_max_N"], float(np.abs(plan.F[:, failed]).max())
        )
        worst["thrust_peak_ratio_max"] = max(
            worst["thrust_peak_ratio_max"], float(plan.metrics["thrust_peak_ratio_max"])
        )
        if plan.metrics.get("min_clearance") is not None:
            worst["min_clearance_m"] = min(worst["min_clearance_m"], plan.metrics["min_clearance"])
        after = (plan.stats.get("catch_up") or {}).get("ee_error_max_after")
        if after is not None:
            worst["ee_error_after_catch_up_max_m"] = max(
                worst["ee_error_after_catch_up_max_m"], after
            )
        err = max(np.abs(plan.q[0] - state["q"]).max(), np.abs(plan.w[0] - state["w"]).max())
        worst["start_state_error_max"] = max(worst["start_state_error_max"], float(err))
    return worst


def _in_process(robot, dyn, plan, states, cold_full: float) -> dict:
    first = time.perf_counter()
    planner.replan(plan, *states[0], faults=_faults(states[0][0]), robot=robot, dynamics=dyn)
    first = time.perf_counter() - first
    warm_s, warm_it, plans = [], [], []
    for t, state in states:
        t0 = time.perf_counter()
        new = planner.replan(plan, t, state, faults=_faults(t), robot=robot, dynamics=dyn)
        warm_s.append(time.perf_counter() - t0)
        warm_it.append(new.stats["iterations"])
        plans.append(new)
    anchor = planner.TaskAnchor(robot, plan.task_spec, plan.task_origin, method="udmp-nlp")
    cold_s, cold_it = [], []
    for t, state in states:
        t0 = time.perf_counter()
        new = planner.replan(anchor, t, state, faults=_faults(t), dynamics=dyn)
        cold_s.append(time.perf_counter() - t0)
        cold_it.append(new.stats["iterations"])
    warm = {
        "seconds": _summary(warm_s),
        "iterations": _summary(warm_it),
        "first_s": first,
        "intervals": sorted({p.stats["replan"]["intervals"] for p in plans}),
        "warm_start": sorted({p.stats["replan"]["warm_start"] for p in plans}),
        "ratio_to_cold_full_plan": float(np.median(warm_s)) / cold_full,
        "per_instant_median_s": {
            str(t): float(np.median([s for (ti, _), s in zip(states, warm_s) if ti == t]))
            for t in TIMES
        },
    }
    cold = {"seconds": _summary(cold_s), "iterations": _summary(cold_it)}
    cold["warm_speedup_median"] = float(np.median(cold_s) / np.median(warm_s))
    return {"warm": warm, "cold_replan": cold, "checks": _checks(robot, plans, states)}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _service(states: list) -> dict:
    from service import PlannerClient, PlannerServer

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    server = PlannerServer(listen=endpoint, workers=2, executor="process").start()
    startup = time.perf_counter() - t0
    try:
        with PlannerClient(endpoint, timeout=120.0) as client:
            t0 = time.perf_counter()
            first = client.plan_reply(
                PlanRequest(
                    robot="paper-uvms",
                    task=TASK,
                    method="udmp-nlp",
                    options={"intervals": 200},
                    id="bench-plan",
                    allowed_planning_time=100.0,
                )
            )
            plan_s = time.perf_counter() - t0
            rt, server_plan, overhead, held = [], [], [], []
            for i, (t, state) in enumerate(states):
                t0 = time.perf_counter()
                reply = client.replan(
                    "bench-plan", t, state, _faults(t), id=f"bench-re-{i}", allowed_planning_time=60
                )
                rt.append(time.perf_counter() - t0)
                server_plan.append(reply.timing["plan"])
                overhead.append(rt[-1] - reply.timing["plan"])
                held.append(bool(reply.plan.stats["replan"]["held"]))
            t, state = states[len(states) // 2]
            t0 = time.perf_counter()
            cold = client.replan(
                "never-sent",
                t,
                state,
                _faults(t),
                robot="paper-uvms",
                task=TASK,
                method="udmp-nlp",
                allowed_planning_time=60,
            )
            not_held = {
                "round_trip_s": time.perf_counter() - t0,
                "held": cold.plan.stats["replan"]["held"],
                "iterations": cold.plan.stats["iterations"],
            }
    finally:
        server.close()
    return {
        "startup_s": startup,
        "first_plan_round_trip_s": plan_s,
        "first_plan_server_s": first.timing["plan"],
        "round_trip_s": _summary(rt),
        "plan_s": _summary(server_plan),
        "overhead_ms": {k: v * 1e3 if k != "n" else v for k, v in _summary(overhead).items()},
        "all_held": all(held),
        "not_held": not_held,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="states per instant")
    parser.add_argument("--cold-runs", type=int, default=3, help="cold full plans")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-service", action="store_true")
    args = parser.parse_args(argv)
    out: dict = {"load_average_1min_start": os.getloadavg()[0]}
    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    cold_s, cold_it = [], []
    plan = None
    for _ in range(max(args.cold_runs, 2)):
        t0 = time.perf_counter()
        plan = planner.plan(
            robot, TASK, method="udmp-nlp", options={"intervals": 200}, dynamics=dyn
        )
        cold_s.append(time.perf_counter() - t0)
        cold_it.append(plan.stats["iterations"])
    cold_full = float(np.median(cold_s[1:]))
    out["cold_full_plan"] = {
        "seconds": _summary(cold_s[1:]),
        "first_s": cold_s[0],
        "iterations": cold_it[-1],
        "intervals": 200,
        "status": plan.stats["status"],
    }
    states = _states(plan, args.repeats, args.seed)
    out.update(_in_process(robot, dyn, plan, states, cold_full))
    if not args.no_service:
        out["service"] = _service(states)
    out["goals"] = {  # issue 31: median <= 0.25 s and p95 <= 0.4 s
        "warm_median_at_most_0.25_s": out["warm"]["seconds"]["median"] <= 0.25,
        "warm_p95_at_most_0.4_s": out["warm"]["seconds"]["p95"] <= 0.4,
        "warm_at_most_a_third_of_cold_full_plan": out["warm"]["ratio_to_cold_full_plan"] <= 1 / 3,
    }
    if "service" in out:
        out["goals"]["service_overhead_median_below_10_ms"] = (
            out["service"]["overhead_ms"]["median"] < 10.0
        )
    out["load_average_1min_end"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Sections of the NLP benchmark (``benchmarks/nlp.py``) measured through the planner:
the cold starts against the old default, and the re-plan routes.

``starts``: every cold problem (:func:`nlp_problems.cold_problems`) planned with the old
default start (``initial_guess = "ik"``: the kinematic guess, IPOPT's adaptive barrier)
and the new one (``"auto"``), in turn in one process (A B A B ...), each ``repeat``
times after an untimed build: iterations, objective, status, the plan's wall time, the
time inside IPOPT and its milliseconds per iteration, with the ratios new / old.

``replan``: the N = 200 plan (new default) re-planned at ``times`` from off-plan states
(2 cm, 5 cm/s, 1 deg; :func:`nlp_problems.off_plan_states`) with T1 + T5 failing then,
every route on the same states in turn: the primal start of today (the previous plan,
its thrust re-allocated; monotone barrier from 1e-3), that start with its thrust at the
centre of the bounds, the shifted primal-dual start (the previous solution's multipliers
moved onto the re-plan's grid, :class:`problems.trajectory.ShiftedStart`) at two barrier
starts, a coarser horizon class (70 intervals at 6 s instead of 100), and a looser
optimality tolerance. Every plan's safety is checked (status, failed thrusters, reserve,
clearance).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
from nlp_problems import RAMP, cold_problems, off_plan_states

OLD = {"initial_guess": "ik"}
NEW: dict[str, Any] = {}


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def _plan(kw: dict, options: dict) -> dict:
    import planner
    from models.errors import UVMSPlannerError

    args = dict(kw)
    args["options"] = {**kw.get("options", {}), **options}
    robot = args.pop("robot")
    t0 = time.perf_counter()
    try:
        plan = planner.plan(robot, args.pop("task"), **args)
    except UVMSPlannerError as exc:
        return {"error": f"{type(exc).__name__}: {exc.message[:120]}"}
    s = plan.stats
    its = int(s["iterations"])
    return {
        "iterations": its,
        "objective": float(s["objective"]),
        "status": s["status"],
        "start": (s.get("start") or {}).get("guess"),
        "plan_s": time.perf_counter() - t0,
        "ipopt_s": float(s["ipopt_time"]),
        "ms_per_iteration": 1e3 * float(s["ipopt_time"]) / max(its, 1),
        "intervals": int(s["intervals"]),
        "load": _load(),
    }


def _median(runs: list[dict], key: str) -> float | None:
    vals = [r[key] for r in runs if key in r]
    return float(np.median(vals)) if vals else None


def section_starts(repeat: int = 1, n_random: int = 3, seed: int = 0) -> dict:
    """The start table (module docstring)."""
    rows: dict[str, dict] = {}
    for name, kw in cold_problems(n_random, seed).items():
        _plan(kw, {**OLD, "max_iter": 1})  # untimed: loads the build (may fail: no matter)
        runs: dict[str, list[dict]] = {"old": [], "new": []}
        for _ in range(repeat):
            for label, options in (("old", OLD), ("new", NEW)):
                runs[label].append(_plan(kw, options))
        row: dict[str, Any] = {}
        for label, rs in runs.items():
            first = rs[0]
            row[label] = {
                k: first[k]
                for k in ("iterations", "objective", "status", "start", "error", "intervals")
                if k in first
            }
            for key in ("plan_s", "ipopt_s", "ms_per_iteration", "load"):
                row[label][key] = _median(rs, key)
        old, new = row["old"], row["new"]
        if "iterations" in old and "iterations" in new:
            row["iterations_new_over_old"] = new["iterations"] / old["iterations"]
            row["objective_new_minus_old"] = new["objective"] - old["objective"]
            row["plan_time_new_over_old"] = new["plan_s"] / old["plan_s"]
        rows[name] = row
    done = [r for r in rows.values() if "iterations" in r["old"] and "iterations" in r["new"]]
    return {
        "problems": rows,
        "totals": {
            "iterations_old": sum(r["old"]["iterations"] for r in done),
            "iterations_new": sum(r["new"]["iterations"] for r in done),
            "better_optimum": sum(
                r["objective_new_minus_old"] < -1e-4 * abs(r["old"]["objective"]) for r in done
            ),
            "worse_optimum": sum(
                r["objective_new_minus_old"] > 1e-4 * abs(r["old"]["objective"]) for r in done
            ),
            "problems": len(done),
        },
    }


# ------------------------------------------------------------------------- re-plans
class _Spy:
    """Records the last ``TrajectoryNLP.solve`` call (arguments and result) of this
    process, so that a route can re-solve the very request the planner made."""

    def __init__(self) -> None:
        import problems.trajectory.nlp as nlp_module

        self.module, self.original, self.last = nlp_module, nlp_module.TrajectoryNLP.solve, None
        spy = self

        def solve(nlp, *args, **kwargs):
            res = spy.original(nlp, *args, **kwargs)
            spy.last = (nlp, args, kwargs, res)
            return res

        nlp_module.TrajectoryNLP.solve = solve

    def close(self) -> None:
        self.module.TrajectoryNLP.solve = self.original


def _check(plan: Any, robot: Any, faults: list) -> dict:
    failed = [robot.actuator_names.index(n) for n, _ in faults]
    lim = np.abs(np.asarray(robot.actuator_limits, dtype=float)).max(axis=1)
    return {
        "status": plan.stats["status"],
        "failed_thrust_max_N": float(np.abs(plan.F[:, failed]).max()),
        "thrust_peak_over_limit": float((np.abs(plan.F) / lim).max()),
        "min_clearance_m": plan.metrics.get("min_clearance"),
    }


def section_replan(times: tuple[float, ...] = (6.0,), repeats: int = 5, seed: int = 0) -> dict:
    """The re-plan routes (module docstring)."""
    import models
    import planner
    from problems.trajectory import ShiftedStart

    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    spy = _Spy()
    try:
        first = planner.plan(
            robot, RAMP, method="udmp-nlp", options={"intervals": 200}, dynamics=dyn
        )
        plan_nlp, _, _, plan_res = spy.last
        states = off_plan_states(first, times, repeats, seed)
        planner.replan(first, *states[0], faults=[("T1", times[0]), ("T5", times[0])], dynamics=dyn)
        routes: dict[str, list[dict]] = {}

        def record(name: str, its: int, obj: float, wall: float, ipopt: float, check: dict) -> None:
            routes.setdefault(name, []).append(
                {
                    "iterations": its,
                    "objective": obj,
                    "wall_s": wall,
                    "ipopt_s": ipopt,
                    **check,
                    "load": _load(),
                }
            )

        options = {
            "primal (today's default)": None,
            "primal, thrust centred": {"guess_thrust": "centre"},
            "coarser horizon (70 intervals)": {"intervals": 70},
            "tol 1e-3": {"tol": 1e-3},
        }
        for t, state in states:
            faults = [("T1", t), ("T5", t)]
            for name, opts in options.items():
                t0 = time.perf_counter()
                new = planner.replan(first, t, state, faults=faults, dynamics=dyn, options=opts)
                wall = time.perf_counter() - t0
                s = new.stats
                record(
                    name,
                    s["iterations"],
                    s["objective"],
                    wall,
                    s["ipopt_time"],
                    _check(new, robot, faults),
                )
                if opts is None:
                    nlp, args, kwargs, _ = spy.last  # the request the planner made
            for name, mu in (("shifted primal-dual", None), ("shifted primal-dual, mu 1e-5", 1e-5)):
                kw = dict(kwargs)
                kw["warm_start"] = ShiftedStart(kwargs["warm_start"], plan_res, plan_nlp.layout)
                if mu is not None:
                    kw["settings"] = kwargs["settings"].updated(warm_mu_init=mu)
                t0 = time.perf_counter()
                res = nlp.solve(*args, **kw)
                wall = time.perf_counter() - t0
                F = np.asarray(res.F)
                failed = [robot.actuator_names.index(n) for n, _ in faults]
                check = {
                    "status": "ok" if res.success else res.status,
                    "failed_thrust_max_N": float(np.abs(F[:, failed]).max()),
                    "min_clearance_m": float(res.clearance.min()),
                }
                record(name, res.iterations, res.objective, wall, res.ipopt_time, check)
    finally:
        spy.close()
    out = {}
    for name, rs in routes.items():
        walls = np.array([r["wall_s"] for r in rs])
        its = [r["iterations"] for r in rs]
        out[name] = {
            "iterations": its,
            "iterations_median": float(np.median(its)),
            "objective_median": float(np.median([r["objective"] for r in rs])),
            "wall_median_s": float(np.median(walls)),
            "wall_p95_s": float(np.percentile(walls, 95)),
            "ms_per_iteration": 1e3
            * float(np.median([r["ipopt_s"] for r in rs]))
            / max(float(np.median(its)), 1.0),
            "statuses": sorted({r["status"] for r in rs}),
            "failed_thrust_max_N": max(r["failed_thrust_max_N"] for r in rs),
            "min_clearance_m": min(
                r["min_clearance_m"] for r in rs if r["min_clearance_m"] is not None
            ),
            "load": [min(r["load"] for r in rs), max(r["load"] for r in rs)],
        }
    base = out["primal (today's default)"]["wall_median_s"]
    for row in out.values():
        row["wall_over_primal"] = row["wall_median_s"] / base
    return {
        "plan": {"iterations": first.stats["iterations"], "objective": first.stats["objective"]},
        "routes": out,
        "times": list(times),
        "states": len(states),
    }

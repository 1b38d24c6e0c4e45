"""Allocation QP benchmark: microseconds per step over a whole trajectory, per backend.

Prints JSON. All backends and the closed form are measured side by side in one run on
the same smooth ``tau`` sequence (a 9 x 11 allocation matrix: 8 thrusters + 3 joint
motors, the paper's section 7.3 limits, thrusters 1 and 5 failing at 6 s).

Figures per backend: median and 95th-percentile wall time of ``AllocationQP.solve``
per step [us] (the whole call: checks, bounds, solve, clipping, result), the same
through ``solve_trajectory``, mean iterations, the largest bound violation of the
returned ``F`` (must be 0), the largest clipping of the solver's point (its
tolerance), the largest force difference from daqp (an exact active-set solution) and
the largest ``|unmet|`` (daqp is required: it is the reference). Also measured:
OSQP without its active-set limit step, both QPs in ``mode="scale"``, and daqp through
``qpsolvers.solve_problem`` (``"qpsolvers:daqp"``: what the stateless path costs; the
``"quadprog"`` backend takes that path too). The closed
form is timed twice: through the same ``AllocationQP`` interface, and as the bare
precomputed matrix product plus clipping (the paper's method at its cheapest).

Usage: ``python benchmarks/allocation.py [--steps 500] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from problems.allocation import AllocationQP, available_backends
from problems.allocation.closed_form import weighted_pseudoinverse

DT = 0.02  # [s]
FAULT_TIME = 6.0  # [s]
FAILED = (0, 4)  # thrusters "1" and "5" of the paper


def vehicle_allocation_matrix() -> np.ndarray:
    """(9, 11): 8 thrusters (forces ``d``, moments ``r x d``) then 3 joint motors."""
    r = np.array(
        [
            [0.0, 1.25, 0.0],
            [0.0, -1.25, 0.0],
            [1.75, 0.0, 0.0],
            [-1.75, 0.0, 0.0],
            [0.0, 0.75, 0.0],
            [0.0, -0.75, 0.0],
            [1.25, 0.0, 0.0],
            [-1.25, 0.0, 0.0],
        ]
    )
    d = np.array([[1.0, 0, 0]] * 2 + [[0, 1.0, 0]] * 2 + [[0, 0, 1.0]] * 4)
    E = np.zeros((9, 11))
    E[:3, :8] = d.T
    E[3:6, :8] = np.cross(r, d).T
    E[6:, 8:] = np.eye(3)
    return E


LIMITS = np.array(
    [[-400.0, 400.0]] * 4
    + [[-200.0, 200.0]] * 4
    + [[-200.0, 200.0], [-100.0, 100.0], [-50.0, 50.0]]
)


def tau_sequence(steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Smooth (steps, 9) demand and (steps, 11) masks; some steps out of reach."""
    t = np.arange(steps) * DT
    amp = np.array([500.0, 300.0, 250.0, 60.0, 80.0, 150.0, 120.0, 60.0, 30.0])
    freq = np.array([0.11, 0.17, 0.13, 0.23, 0.19, 0.07, 0.29, 0.31, 0.37])  # [Hz]
    phase = np.linspace(0.0, 2.0, 9)
    tau = amp * np.sin(2 * np.pi * freq * t[:, None] + phase)
    masks = np.ones((steps, 11))
    masks[np.ix_(t >= FAULT_TIME, list(FAILED))] = 0.0
    return tau, masks


def bound_violation(F: np.ndarray, masks: np.ndarray) -> float:
    """Largest violation [N] of ``F_min <= F <= F_max`` and of ``F = 0`` when failed."""
    over = np.maximum(F - LIMITS[:, 1], 0.0) + np.maximum(LIMITS[:, 0] - F, 0.0)
    failed = np.abs(F) * (masks == 0)
    return float(max(over.max(), failed.max()))


def time_closed_form_bare(tau: np.ndarray, masks: np.ndarray, E: np.ndarray) -> dict:
    """Precomputed pseudoinverse per mask, ``F = clip(X tau)``: the cheapest baseline."""
    cache: dict[bytes, np.ndarray] = {}
    for mk in np.unique(masks, axis=0):
        cache[mk.tobytes()] = weighted_pseudoinverse(E, mk)
    lo, hi = LIMITS[:, 0], LIMITS[:, 1]
    F = np.empty((tau.shape[0], E.shape[1]))
    times = np.empty(tau.shape[0])
    for k in range(tau.shape[0]):
        t0 = time.perf_counter()
        X = cache[masks[k].tobytes()]
        F[k] = np.minimum(np.maximum(X @ tau[k], lo), hi)
        times[k] = time.perf_counter() - t0
    return {"times": times, "F": F}


def run_backend(name: str, tau: np.ndarray, masks: np.ndarray, E: np.ndarray, **kw) -> dict:
    qp = AllocationQP(E, LIMITS, backend=name, **kw)
    N = tau.shape[0]
    F = np.empty((N, E.shape[1]))
    unmet = np.empty_like(tau)
    times = np.empty(N)
    its = np.empty(N)
    clip = np.empty(N)
    status = []
    for k in range(N):
        r = qp.solve(tau[k], mask=masks[k])
        F[k], unmet[k], times[k] = r.F, r.unmet, r.solve_time
        its[k], clip[k] = r.iterations, r.clipped
        status.append(r.status)
    qp2 = AllocationQP(E, LIMITS, backend=name, **kw)
    traj = qp2.solve_trajectory(tau, masks)
    return {
        "F": F,
        "unmet": unmet,
        "times": times,
        "traj_times": traj.solve_time,
        "iterations": its,
        "clip": clip,
        "status": status,
        "slack_weight": qp.slack_weight,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--repeat", type=int, default=3, help="runs per backend; the best median")
    args = ap.parse_args()
    E = vehicle_allocation_matrix()
    tau, masks = tau_sequence(args.steps)

    direct = [name for name in available_backends() if not name.startswith("qpsolvers:")]
    configs: dict[str, tuple[str, dict]] = {name: (name, {}) for name in direct}
    # the same solver as "daqp", through qpsolvers.solve_problem (rebuilt every step)
    configs["qpsolvers:daqp"] = ("qpsolvers:daqp", {})
    configs["osqp-no-refine"] = ("osqp", {"backend_options": {"refine": False}})
    configs["osqp-scale"] = ("osqp", {"mode": "scale"})
    configs["daqp-scale"] = ("daqp", {"mode": "scale"})
    results: dict[str, dict] = {}
    for label, (backend, kw) in configs.items():
        runs = [run_backend(backend, tau, masks, E, **kw) for _ in range(args.repeat)]
        results[label] = min(runs, key=lambda r: np.median(r["times"]))
    bare = min(
        (time_closed_form_bare(tau, masks, E) for _ in range(args.repeat)),
        key=lambda r: np.median(r["times"]),
    )

    def us(a: np.ndarray, q: float = 50) -> float:
        return round(float(np.percentile(a, q) * 1e6), 2)

    bare_us = us(bare["times"])
    cf_us = us(results["closed-form"]["times"])
    out: dict = {
        "benchmark": "allocation",
        "steps": args.steps,
        "dt_s": DT,
        "problem": "9 x 11 (8 thrusters + 3 joints), section 7.3 limits, thrusters 0 and 4 fail",
        "unreachable_steps": int(np.sum(np.abs(results["daqp"]["unmet"]).max(axis=1) > 1e-3)),
        "machine": platform.processor() or platform.machine(),
        "closed_form_bare": {
            "median_us": bare_us,
            "p95_us": us(bare["times"], 95),
            "max_bound_violation": bound_violation(bare["F"], masks),
            "max_unmet": float(np.abs(tau - bare["F"] @ E.T).max()),
        },
        "backends": {},
    }
    for label, r in results.items():
        ref = results["daqp-scale" if label.endswith("-scale") else "daqp"]
        out["backends"][label] = {
            "slack_weight": r["slack_weight"],
            "median_us": us(r["times"]),
            "p95_us": us(r["times"], 95),
            "median_us_solve_trajectory": us(r["traj_times"]),
            "mean_iterations": round(float(r["iterations"].mean()), 2),
            "max_bound_violation": bound_violation(r["F"], masks),
            "max_clipping": float(r["clip"].max()),
            "max_abs_F_diff_vs_daqp": float(np.abs(r["F"] - ref["F"]).max()),
            "max_unmet": float(np.abs(r["unmet"]).max()),
            "non_optimal_steps": int(sum(s != "optimal" for s in r["status"])),
            "ratio_vs_closed_form_same_interface": round(us(r["times"]) / cf_us, 2),
            "ratio_vs_closed_form_bare": round(us(r["times"]) / bare_us, 2),
        }
    default = out["backends"]["osqp"]
    out["default_backend"] = "osqp"
    out["goal"] = {
        "default_within_5x_of_closed_form_same_interface": default[
            "ratio_vs_closed_form_same_interface"
        ]
        <= 5.0,
        "default_within_5x_of_closed_form_bare": default["ratio_vs_closed_form_bare"] <= 5.0,
        "never_outside_a_bound": all(
            b["max_bound_violation"] == 0.0 for b in out["backends"].values()
        ),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

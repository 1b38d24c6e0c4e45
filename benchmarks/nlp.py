"""Trajectory NLP benchmark: build (cache miss / hit), cold and warm solves, side by side
with a straightforward ``casadi.Opti`` + ``expand=True`` formulation of the same problem.

Problem: paper-uvms, the ramped square (12.5 s), section 7.3 limits, without faults and
with T1 and T5 failed at 6 s, end-effector band 1 mm, N = 100 and 200 intervals.

* **ours** -- :class:`problems.TrajectoryNLP`: compiled stage functions, hand-assembled
  exact derivatives. ``build_miss`` compiles into an empty cache folder (one process);
  a *second process* then measures ``build_hit`` (loading that folder) and the solves.
* **reference** -- the same transcription (trapezoidal, lifted accelerations,
  inverse-dynamics rows, same bounds, band and objective) written with ``casadi.Opti`` in
  a loop over the nodes and ``expand=True``: what a user writes by hand. Its ``build`` is
  the first ``opti.solve()`` minus IPOPT's own time. It has no thrust-rate rows (ours
  carries them with infinite bounds). Two IPOPT configurations, both in every run:

  - ``reference_plain``: IPOPT's defaults with our termination tolerances (``tol``,
    ``acceptable_tol``, ``constr_viol_tol``, ``max_iter``), so both stop at the same
    accuracy. This is the hand-written baseline of the issue's goal.
  - ``reference_tuned``: the very IPOPT settings we use (adaptive barrier, ``mu_min``,
    MUMPS ordering and scaling). This isolates what the formulation and compiled code
    buy; the solver settings are then shared.

Where the time goes: every solve reports ``eval_s`` (function and derivative
evaluations) and ``ipopt_internal_s`` (the rest of IPOPT, mostly MUMPS factorisations).
Both programs hand IPOPT the same sparse KKT structure, so at equal iteration counts our
speed-up over a reference cannot exceed ``reference time / reference ipopt_internal``
(reported as ``speedup_ceiling_at_equal_iterations``): faster evaluation removes only
the evaluation part. Our solves also report ``system_s`` and ``minor_faults`` (kernel time
and page faults during the solve: memory that MUMPS's factorisations fault in afresh, see
``problems.trajectory.ipopt.MUMPS_MEM_PERCENT``).

Solves: ``cold`` from the same kinematic guess; ``warm`` re-plans a slightly changed
request (start position offsets of 6 / 3 mm, a joint 3 mrad off, 1.5 cm/s surge):
ours with its previous primal-dual solution (``warm``) and with the primal only
(``warm_primal``, as the reference); ``warm_large`` is a 2 cm / 5 cm/s change;
``warm_fault`` moves the fault time from 6 s to 5 s.

Every case runs in a fresh subprocess (``OPENBLAS_NUM_THREADS=1``) so that peak resident
memory (``ru_maxrss``) is per measurement. Prints JSON.

Every worker runs ``--repeat`` times (default 3, fresh processes); the report gives the
median of each number (iterations do not vary) and the spread of the cold times.

Usage: python benchmarks/nlp.py [--N 100 200] [--repeat 3] [--no-reference]
                                [--integrator trapezoidal]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

FAULTS = {"none": [], "T1+T5@6s": [(0, 6.0), (4, 6.0)]}
SMALL = {"dq": [0.006, 0.003, 0, 0, 0, 0, 0.003, 0, 0], "w0_surge": 0.015}
LARGE = {"dq": [0.02, 0.01, 0, 0, 0, 0, 0.01, 0, 0], "w0_surge": 0.05}


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _problem(N: int, faults: str):
    import models
    from planner.tasks import load_task
    from problems.trajectory import interval_masks

    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    task = load_task("square", ramp=True)
    t = np.linspace(0.0, task.duration, N + 1)
    q0 = np.array(robot.home_q)
    ee_ref = dyn.ee_position(q0) + task.position(t)
    masks = interval_masks(robot, FAULTS[faults], t)
    return robot, dyn, t, q0, ee_ref, masks


def _perturbed(dyn, q0, ee_ref, change):
    q1 = q0 + np.asarray(change["dq"])
    w1 = np.zeros_like(q0)
    w1[0] = change["w0_surge"]
    return q1, w1, ee_ref + (dyn.ee_position(q1) - ee_ref[0])


def _clock() -> tuple[float, float, float, int]:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return time.perf_counter(), time.process_time(), usage.ru_stime, usage.ru_minflt


def _summary(res, t0: tuple[float, float, float, int]) -> dict:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "time_s": time.perf_counter() - t0[0],
        "cpu_s": time.process_time() - t0[1],
        "system_s": usage.ru_stime - t0[2],  # kernel time (page faults, mostly)
        "minor_faults": usage.ru_minflt - t0[3],
        "ipopt_s": res.ipopt_time,
        "eval_s": res.eval_time,
        "ipopt_internal_s": res.ipopt_time - res.eval_time,
        "iterations": res.iterations,
        "status": res.status,
        "objective": res.objective,
    }


# --------------------------------------------------------------------------- workers
def worker_build(N: int, cache_dir: str, integrator: str) -> dict:
    import models
    from problems.trajectory import SolverCache, TrajectoryNLP

    robot = models.load_robot("paper-uvms")
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    nlp = TrajectoryNLP.build(robot, N, {"integrator": integrator}, cache=SolverCache(cache_dir))
    out = {"build_miss_s": time.perf_counter() - t0, "cache_hit": nlp.cache_hit}
    meta = nlp._core.meta
    out.update(
        compiled=nlp.compiled,
        symbolic_s=meta.get("symbolic_seconds"),
        compile_s=meta.get("compile_seconds"),
        peak_rss_build_mb=_rss_mb(),
        rss_before_build_mb=rss0,
    )
    return out


def worker_solve(N: int, faults: str, cache_dir: str, integrator: str) -> dict:
    from problems.trajectory import SolverCache, TrajectoryNLP, interval_masks

    robot, dyn, t, q0, ee_ref, masks = _problem(N, faults)
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    nlp = TrajectoryNLP.build(robot, N, {"integrator": integrator}, cache=SolverCache(cache_dir))
    out: dict = {"build_hit_s": time.perf_counter() - t0, "cache_hit": nlp.cache_hit}
    rss_build = _rss_mb()
    t0 = _clock()
    cold = nlp.solve(t, ee_ref, q0, masks=masks)
    out["cold"] = _summary(cold, t0)
    q1, w1, ref1 = _perturbed(dyn, q0, ee_ref, SMALL)
    t0 = _clock()
    out["warm"] = _summary(nlp.solve(t, ref1, q1, w1, masks=masks, warm_start=cold), t0)
    prim = {"t": cold.t, "q": cold.q, "w": cold.w, "w_dot": cold.w_dot, "F": cold.F_nodes}
    t0 = _clock()
    out["warm_primal"] = _summary(nlp.solve(t, ref1, q1, w1, masks=masks, warm_start=prim), t0)
    q2, w2, ref2 = _perturbed(dyn, q0, ee_ref, LARGE)
    t0 = _clock()
    out["warm_large"] = _summary(nlp.solve(t, ref2, q2, w2, masks=masks, warm_start=cold), t0)
    if FAULTS[faults]:
        m5 = interval_masks(robot, [(i, 5.0) for i, _ in FAULTS[faults]], t)
        t0 = _clock()
        out["warm_fault"] = _summary(nlp.solve(t, ee_ref, q0, masks=m5, warm_start=cold), t0)
    out["max_ee_error_m"] = float(np.max(np.abs(cold.ee_error)))
    out["rss_before_build_mb"] = rss0
    out["peak_rss_after_build_mb"] = rss_build
    out["peak_rss_solve_mb"] = _rss_mb()
    return out


_EVALS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")
_KEEP_PLAIN = ("print_level", "sb", "tol", "acceptable_tol", "constr_viol_tol", "max_iter")


def _ref_summary(stats: dict, wall: float) -> dict:
    ip = float(stats.get("t_wall_total", wall))
    ev = sum(float(stats.get(f"t_wall_{k}", 0.0)) for k in _EVALS)
    return {
        "time_s": ip,
        "cpu_s": float(stats.get("t_proc_total", 0.0)),
        "wall_s": wall,
        "eval_s": ev,
        "ipopt_internal_s": ip - ev,
        "iterations": stats.get("iter_count"),
        "status": stats.get("return_status"),
    }


def worker_reference(N: int, faults: str, settings: str = "tuned") -> dict:
    """The hand-written Opti + expand version of the same problem (``settings``:
    ``"tuned"`` = our IPOPT options, ``"plain"`` = IPOPT defaults + our tolerances)."""
    import casadi as ca

    import models
    from problems.trajectory import NLPSettings, ipopt_options
    from problems.trajectory.guess import ik_guess

    robot, dyn, t, q0, ee_ref, masks = _problem(N, faults)
    fn = dyn.functions
    n, p = robot.n_dof, robot.n_actuators
    h = float(t[1] - t[0])
    E = np.asarray(robot.allocation_matrix)
    lim = np.asarray(robot.actuator_limits)
    F_max = np.abs(lim).max(axis=1)
    tau_s = np.abs(E) @ F_max
    modal = models.modal_analysis(robot)
    om = np.r_[[modal.vehicle_frequency] * 6, [modal.arm_frequency] * 3]
    qh = np.array(robot.home_q)
    D_ref = np.array([abs(dyn.drag_vector(qh, 0.5 * np.eye(n)[i])[i]) for i in range(n)])
    c_acc, c_jerk = 1.0 / om**4, 0.01 / om[:6] ** 6
    c_drag, c_eff, c_sm = 1.0 / D_ref**2, 1.0 / F_max**2, 0.01 / F_max**2
    tol = 1e-3
    rp = np.radians(30.0)
    jl = np.asarray(robot.joint_limits)

    rss0 = _rss_mb()
    t_build = time.perf_counter()
    opti = ca.Opti()
    Q, W = opti.variable(n, N + 1), opti.variable(n, N + 1)
    A, F = opti.variable(n, N + 1), opti.variable(p, N + 1)
    ref = opti.parameter(3, N + 1)
    q0p, w0p = opti.parameter(n), opti.parameter(n)
    lo, hi = opti.parameter(p, N + 1), opti.parameter(p, N + 1)
    J = 0
    opti.subject_to(Q[:, 0] == q0p)
    opti.subject_to(W[:, 0] == w0p)
    for k in range(N + 1):
        wk = 0.5 if k in (0, N) else 1.0
        tau = fn["inverse_dynamics"](Q[:, k], W[:, k], A[:, k])
        opti.subject_to((tau - ca.mtimes(E, F[:, k])) / tau_s == 0)
        if k > 0:
            p_ee = fn["ee_position"](Q[:, k])
            opti.subject_to(opti.bounded(ref[:, k] - tol, p_ee, ref[:, k] + tol))
        opti.subject_to(opti.bounded(lo[:, k], F[:, k], hi[:, k]))
        opti.subject_to(opti.bounded(-rp, Q[3:5, k], rp))
        opti.subject_to(opti.bounded(jl[:, 0], Q[6:, k], jl[:, 1]))
        D = fn["drag_vector"](Q[:, k], W[:, k])
        J += wk * h * ca.dot(c_acc, A[:, k] ** 2)
        J += wk * h * (ca.dot(c_drag, D**2) + ca.dot(c_eff, F[:, k] ** 2))
        if k < N:
            qd0 = fn["qdot"](Q[:, k], W[:, k])
            qd1 = fn["qdot"](Q[:, k + 1], W[:, k + 1])
            opti.subject_to(Q[:, k + 1] - Q[:, k] - h / 2 * (qd0 + qd1) == 0)
            opti.subject_to(W[:, k + 1] - W[:, k] - h / 2 * (A[:, k] + A[:, k + 1]) == 0)
            J += ca.dot(c_jerk, (A[:6, k + 1] - A[:6, k]) ** 2) / h
            J += ca.dot(c_sm, (F[:, k + 1] - F[:, k]) ** 2) / h
    opti.minimize(J)
    ipopt = ipopt_options(NLPSettings())  # the very same IPOPT settings as ours
    if settings == "plain":
        ipopt = {k: ipopt[k] for k in _KEEP_PLAIN}
    opti.solver("ipopt", {"expand": True, "print_time": True}, ipopt)  # for t_wall_total
    t_formulate = time.perf_counter() - t_build

    node_masks = np.ones((N + 1, p))
    node_masks[:-1] *= masks
    node_masks[1:] *= masks
    F_lo, F_hi = lim[:, 0] * node_masks, lim[:, 1] * node_masks

    def solve(q_start, w_start, reference, guess):
        opti.set_value(ref, reference.T)
        opti.set_value(q0p, q_start)
        opti.set_value(w0p, w_start)
        opti.set_value(lo, F_lo.T)
        opti.set_value(hi, F_hi.T)
        for var, val in zip((Q, W, A, F), guess):
            opti.set_initial(var, val.T)
        t0 = time.perf_counter()
        try:
            sol = opti.solve()
            stats, ok = sol.stats(), True
        except RuntimeError:
            stats, ok = opti.stats(), False
        wall = time.perf_counter() - t0
        vals = tuple(np.atleast_2d(opti.debug.value(v)).T for v in (Q, W, A, F))
        return wall, stats, ok, vals

    g0 = ik_guess(dyn, t, ee_ref, q0, np.zeros(n), node_masks, F_lo, F_hi, rp)
    wall, st, _, vals = solve(q0, np.zeros(n), ee_ref, (g0.q, g0.w, g0.a, g0.F))
    cold = _ref_summary(st, wall)
    out = {
        "settings": settings,
        "build_s": t_formulate + wall - cold["time_s"],
        "formulate_s": t_formulate,
        "cold": cold,
        "peak_rss_build_and_cold_mb": _rss_mb(),
        "rss_before_build_mb": rss0,
    }
    q1, w1, ref1 = _perturbed(dyn, q0, ee_ref, SMALL)
    wall, st, _, _ = solve(q1, w1, ref1, vals)
    out["warm_primal"] = _ref_summary(st, wall)
    out["peak_rss_mb"] = _rss_mb()
    return out


# --------------------------------------------------------------------------- driver
def _run(kind: str, *args: str) -> dict:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", kind, *args]
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if out.returncode != 0:
        return {"error": out.stderr.strip().splitlines()[-1] if out.stderr else "failed"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def _ratio(a, b):
    try:
        return float(a) / float(b)
    except (TypeError, ValueError, ZeroDivisionError):
        return None


def _median(runs: list) -> object:
    """Median of every numeric leaf over repeated runs (other leaves from the first)."""
    first = runs[0]
    if isinstance(first, dict):
        return {k: _median([r.get(k) for r in runs if isinstance(r, dict)]) for k in first}
    nums = [r for r in runs if isinstance(r, (int, float)) and not isinstance(r, bool)]
    if nums and len(nums) == len(runs):
        return float(np.median(nums))
    return first


def _repeated(repeat: int, kind: str, *args: str) -> dict:
    runs = [_run(kind, *args) for _ in range(repeat)]
    ok = [r for r in runs if "error" not in r]
    if not ok:
        return runs[0]
    out = _median(ok)
    out["runs"] = len(ok)
    if "cold" in out:
        out["cold"]["time_s_all"] = [r["cold"]["time_s"] for r in ok]
    return out


_PAIRS = (
    ("cold", "cold", "cold"),
    ("warm_primal", "warm_primal", "warm_primal"),
    ("warm (ours primal-dual)", "warm_primal", "warm"),
)


def _speedups(ours: dict, ref: dict) -> dict:
    out = {
        "build_miss": _ratio(ref.get("build_s"), ours.get("build_miss_s")),
        "build_hit": _ratio(ref.get("build_s"), ours.get("build_hit_s")),
    }
    for name, r, m in _PAIRS:
        out[name] = _ratio(ref.get(r, {}).get("time_s"), ours.get(m, {}).get("time_s"))
    return out


def _ceiling(ref: dict) -> dict:
    """Largest speed-up over ``ref`` reachable at its iteration count by evaluation alone."""
    return {
        k: _ratio(ref.get(k, {}).get("time_s"), ref.get(k, {}).get("ipopt_internal_s"))
        for k in ("cold", "warm_primal")
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[100, 200])
    ap.add_argument("--faults", nargs="+", default=list(FAULTS), choices=list(FAULTS))
    ap.add_argument("--integrator", default="trapezoidal")
    ap.add_argument("--repeat", type=int, default=3, help="runs per worker (medians)")
    ap.add_argument("--no-reference", action="store_true")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("args", nargs="*", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        fns = {"build": worker_build, "solve": worker_solve, "reference": worker_reference}
        conv = [int(x) if x.isdigit() else x for x in a.args]
        print(json.dumps(fns[a.worker](*conv), default=float))
        return
    if a.repeat < 1:
        ap.error("--repeat: must be >= 1")

    import casadi

    report: dict = {
        "benchmark": "trajectory-nlp",
        "robot": "paper-uvms",
        "task": "square (ramped, 12.5 s)",
        "integrator": a.integrator,
        "casadi": casadi.__version__,
        "cpus": os.cpu_count(),
        "repeat": a.repeat,
        "cases": [],
    }
    for N in a.N:
        with tempfile.TemporaryDirectory(prefix="uvms-nlp-bench-") as cache_dir:
            build = _run("build", str(N), cache_dir, a.integrator)
            for faults in a.faults:
                case = {"N": N, "faults": faults, "ours": dict(build)}
                case["ours"].update(
                    _repeated(a.repeat, "solve", str(N), faults, cache_dir, a.integrator)
                )
                if not a.no_reference:
                    o = case["ours"]
                    for kind in ("plain", "tuned"):
                        ref = _repeated(a.repeat, "reference", str(N), faults, kind)
                        case[f"reference_{kind}"] = ref
                        case[f"speedup_vs_{kind}_reference"] = _speedups(o, ref)
                        case[f"cpu_speedup_vs_{kind}_reference"] = {
                            k: _ratio(ref.get(r, {}).get("cpu_s"), o.get(m, {}).get("cpu_s"))
                            for k, r, m in _PAIRS
                        }
                        case[f"speedup_ceiling_at_equal_iterations_{kind}"] = _ceiling(ref)
                report["cases"].append(case)
                print(json.dumps(case, default=float), file=sys.stderr, flush=True)
    print(json.dumps(report, indent=1, default=float))


if __name__ == "__main__":
    main()

"""Trajectory NLP benchmark: the cold starts against the old default, the re-plan routes,
the first use of a new robot file, and the solver itself side by side with a
straightforward ``casadi.Opti`` + ``expand=True`` formulation of the same problem.

Sections (``--sections``, default all; each prints iterations, objective and times per
case, with the load average beside them: iteration counts are deterministic, times are
ratios within one run):

* ``starts`` (:mod:`nlp_sections`): every cold problem (the named tasks, their scenarios'
  faults, random start postures) planned with the old default start (the kinematic guess)
  and the new one (the closed form's kinematics, thrust centred, monotone barrier), in
  turn in one process.
* ``replan`` (:mod:`nlp_sections`): the N = 200 plan re-planned at 6 s (``--replan-times``)
  from off-plan states with T1 + T5 failing then, every route on the same states: the
  primal start (today's), thrust centred, shifted primal-dual (two barrier starts), a
  coarser horizon class, a looser tolerance.
* ``first-use`` (:mod:`nlp_first_use`): a new robot file in fresh processes with empty
  caches: the first plan served interpreted while the compile runs in the background,
  against the first plan waiting for the compiler, and a plan from the cached code.
* ``solver``: the solver level below, without the reference (``reference`` adds it).

Solver level, ramped square (12.5 s), N = 100 and 200, without faults and with T1 and T5
failed at 6 s, end-effector band 1 mm:

* **ours** -- :class:`problems.TrajectoryNLP`: compiled stage functions, hand-assembled
  exact derivatives. ``build_miss`` compiles into an empty cache folder (one process,
  ``compile_mode = "wait"``); a *second process* then measures ``build_hit`` (loading
  that folder) and the solves.
* **reference** (:mod:`nlp_reference`) -- the same transcription written with
  ``casadi.Opti`` in a loop over the nodes and ``expand=True``: what a user writes by
  hand. Its ``build`` is the first ``opti.solve()`` minus IPOPT's own time. It has no
  thrust-rate rows. Two IPOPT configurations: ``reference_plain`` (IPOPT's defaults with
  our termination tolerances) and ``reference_tuned`` (our IPOPT settings).

Every solve reports ``eval_s`` and ``ipopt_internal_s`` (the rest of IPOPT, mostly MUMPS
factorisations); at equal iteration counts our speed-up over a reference cannot exceed
``reference time / reference ipopt_internal`` (``speedup_ceiling_at_equal_iterations``).
Solves: ``cold`` from the kinematic guess (the solver level's own default); ``warm``
re-solves a slightly changed request (6 / 3 mm, a joint 3 mrad off, 1.5 cm/s surge) from
the previous primal-dual solution, ``warm_primal`` from its primal only, ``warm_large`` a
2 cm / 5 cm/s change, ``warm_fault`` the fault time moved from 6 s to 5 s. Every solver
case runs in a fresh subprocess (``OPENBLAS_NUM_THREADS=1``), ``--repeat`` times (median).

Usage: python benchmarks/nlp.py [--sections starts replan first-use solver reference]
                                [--N 100 200] [--repeat 3] [--starts-repeat 1]
                                [--replan-times 6] [--replan-repeats 5] [--random 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from nlp_problems import FAULTS, LARGE, SMALL, clock, perturbed, rss_mb, solver_problem, summary
from nlp_reference import worker_reference

SECTIONS = ("starts", "replan", "first-use", "solver", "reference")


# --------------------------------------------------------------------------- workers
def worker_build(N: int, cache_dir: str, integrator: str) -> dict:
    import models
    from problems.trajectory import SolverCache, TrajectoryNLP

    robot = models.load_robot("paper-uvms")
    rss0 = rss_mb()
    t0 = time.perf_counter()
    cache = SolverCache(cache_dir, compile_mode="wait")  # the compile's own time
    nlp = TrajectoryNLP.build(robot, N, {"integrator": integrator}, cache=cache)
    out = {"build_miss_s": time.perf_counter() - t0, "cache_hit": nlp.cache_hit}
    meta = nlp._core.meta
    out.update(
        compiled=nlp.compiled,
        symbolic_s=meta.get("symbolic_seconds"),
        compile_s=meta.get("compile_seconds"),
        peak_rss_build_mb=rss_mb(),
        rss_before_build_mb=rss0,
    )
    return out


def worker_solve(N: int, faults: str, cache_dir: str, integrator: str) -> dict:
    from problems.trajectory import SolverCache, TrajectoryNLP, interval_masks

    robot, dyn, t, q0, ee_ref, masks = solver_problem(N, faults)
    rss0 = rss_mb()
    t0 = time.perf_counter()
    nlp = TrajectoryNLP.build(robot, N, {"integrator": integrator}, cache=SolverCache(cache_dir))
    out: dict = {"build_hit_s": time.perf_counter() - t0, "cache_hit": nlp.cache_hit}
    rss_build = rss_mb()
    t0 = clock()
    cold = nlp.solve(t, ee_ref, q0, masks=masks)
    out["cold"] = summary(cold, t0)
    q1, w1, ref1 = perturbed(dyn, q0, ee_ref, SMALL)
    t0 = clock()
    out["warm"] = summary(nlp.solve(t, ref1, q1, w1, masks=masks, warm_start=cold), t0)
    prim = {"t": cold.t, "q": cold.q, "w": cold.w, "w_dot": cold.w_dot, "F": cold.F_nodes}
    t0 = clock()
    out["warm_primal"] = summary(nlp.solve(t, ref1, q1, w1, masks=masks, warm_start=prim), t0)
    q2, w2, ref2 = perturbed(dyn, q0, ee_ref, LARGE)
    t0 = clock()
    out["warm_large"] = summary(nlp.solve(t, ref2, q2, w2, masks=masks, warm_start=cold), t0)
    if FAULTS[faults]:
        m5 = interval_masks(robot, [(i, 5.0) for i, _ in FAULTS[faults]], t)
        t0 = clock()
        out["warm_fault"] = summary(nlp.solve(t, ee_ref, q0, masks=m5, warm_start=cold), t0)
    out["max_ee_error_m"] = float(np.max(np.abs(cold.ee_error)))
    out["rss_before_build_mb"] = rss0
    out["peak_rss_after_build_mb"] = rss_build
    out["peak_rss_solve_mb"] = rss_mb()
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


def _solver(a: argparse.Namespace, reference: bool) -> list[dict]:
    cases = []
    for N in a.N:
        with tempfile.TemporaryDirectory(prefix="uvms-nlp-bench-") as cache_dir:
            build = _run("build", str(N), cache_dir, a.integrator)
            for faults in a.faults:
                case = {"N": N, "faults": faults, "ours": dict(build)}
                case["ours"].update(
                    _repeated(a.repeat, "solve", str(N), faults, cache_dir, a.integrator)
                )
                if reference:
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
                cases.append(case)
                print(json.dumps(case, default=float), file=sys.stderr, flush=True)
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--sections", nargs="+", default=list(SECTIONS), choices=SECTIONS)
    ap.add_argument("--N", type=int, nargs="+", default=[100, 200])
    ap.add_argument("--faults", nargs="+", default=list(FAULTS), choices=list(FAULTS))
    ap.add_argument("--integrator", default="trapezoidal")
    ap.add_argument("--repeat", type=int, default=3, help="runs per solver worker (medians)")
    ap.add_argument("--starts-repeat", type=int, default=1, help="runs per start and problem")
    ap.add_argument("--random", type=int, default=3, help="random start postures")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--replan-times", type=float, nargs="+", default=[6.0])
    ap.add_argument("--replan-repeats", type=int, default=5, help="off-plan states per time")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    ap.add_argument("args", nargs="*", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        fns = {"build": worker_build, "solve": worker_solve, "reference": worker_reference}
        conv = [int(x) if x.isdigit() else x for x in a.args]
        print(json.dumps(fns[a.worker](*conv), default=float))
        return
    if min(a.repeat, a.starts_repeat, a.replan_repeats) < 1:
        ap.error("--repeat, --starts-repeat, --replan-repeats: must be >= 1")

    import casadi

    report: dict = {
        "benchmark": "trajectory-nlp",
        "robot": "paper-uvms",
        "casadi": casadi.__version__,
        "cpus": os.cpu_count(),
        "load_average_start": os.getloadavg(),
    }
    if "starts" in a.sections:
        from nlp_sections import section_starts

        report["starts"] = section_starts(a.starts_repeat, a.random, a.seed)
        print(json.dumps({"starts": report["starts"]}, default=float), file=sys.stderr, flush=True)
    if "replan" in a.sections:
        from nlp_sections import section_replan

        report["replan"] = section_replan(tuple(a.replan_times), a.replan_repeats, a.seed)
        print(json.dumps({"replan": report["replan"]}, default=float), file=sys.stderr, flush=True)
    if "first-use" in a.sections:
        from nlp_first_use import section_first_use

        report["first_use"] = section_first_use()
        print(json.dumps({"first_use": report["first_use"]}, default=float), file=sys.stderr)
    if "solver" in a.sections or "reference" in a.sections:
        report["integrator"] = a.integrator
        report["repeat"] = a.repeat
        report["cases"] = _solver(a, "reference" in a.sections)
    report["load_average_end"] = os.getloadavg()
    print(json.dumps(report, indent=1, default=float))


if __name__ == "__main__":
    main()

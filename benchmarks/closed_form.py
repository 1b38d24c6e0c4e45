"""Closed-form plans before/after compilation, side by side in one run, as JSON.

"before" is the interpreted implementation the compiled one replaced (kept, as the
reference, in ``tests/planner/closed_form_legacy.py``): a per-step Python loop around
CasADi calls and numpy SVDs, and a per-interval Python allocation. "after" is the product
(``planner.plan``). Both run the same requests interleaved (tasks loaded once), so they
see the same machine load; the JSON gives the median plan time of each, the speed-up, the
largest difference between their plans, the plan time per number of steps in one compiled
call (``--blocks``), and two plans on two threads against one (next to native code that
releases the GIL, which shows whether a second core was free at the time).

``--sensitivity`` perturbs every pseudoinverse of the "before" implementation by 1e-15
and reports how far its own plan moves, next to the after-vs-before difference.

Usage:
    python benchmarks/closed_form.py [--repeat 7] [--threads-repeat 5] [--blocks 1,16,64,256]
    python benchmarks/closed_form.py --freeze tests/data/closed_form_reference.npz [--only CASE ...]
    python benchmarks/closed_form.py --sensitivity [CASE ...]

``--freeze`` writes the frozen reference plans of ``tests/planner/test_closed_form_reference.py``
with the "before" implementation (a few scenarios' tasks, both methods, options that change
the compiled configuration; rows subsampled to keep the file small).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np

# Run from anywhere: this folder's scripts must not shadow the packages; the "before"
# implementation and the frozen cases live with the tests that use them as their oracle.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent / "tests" / "planner"))

import closed_form_legacy as legacy  # noqa: E402
from closed_form_legacy import (  # noqa: E402
    CASES,
    FAULTS,
    RAMPED_SQUARE,
    _differences,
    before,
    plan_case,
    rows,
)

import models  # noqa: E402
import planner  # noqa: E402
import planner.methods._closed_form_step as _step_module  # noqa: E402


def freeze(path: Path, only: list[str] | None = None) -> None:
    """Write the reference plans of :data:`CASES` with the "before" implementation;
    ``only``: re-freeze these case ids and keep the others as ``path`` holds them."""
    arrays: dict[str, np.ndarray] = {"cases": np.array(json.dumps(CASES))}
    if only:
        unknown = sorted(set(only) - {c["id"] for c in CASES})
        if unknown:
            raise SystemExit(f"--only: unknown case ids {unknown}")
        with np.load(path) as old:
            arrays |= {k: old[k] for k in old.files if k != "cases" and k.split("/")[0] not in only}
    dynamics: dict[str, Any] = {}
    with before():
        for case in CASES:
            if only and case["id"] not in only:
                continue
            p = plan_case(case, dynamics)
            idx = rows(len(p.t))
            cid = case["id"]
            arrays[f"{cid}/n_nodes"] = np.array(len(p.t))
            for key in ("q", "w", "w_dot"):
                arrays[f"{cid}/{key}"] = getattr(p, key)[idx]
            arrays[f"{cid}/F"] = p.F[idx[idx < len(p.F)]]
            arrays[f"{cid}/unmet_max"] = np.array(p.stats["allocation_unmet_max"])
            print(f"{cid}: {len(p.t) - 1} intervals", file=sys.stderr)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KB)", file=sys.stderr)


# ----------------------------------------------------------------------------- measure
def sensitivity(case_id: str) -> dict[str, Any]:
    """How far the "before" plan of a case moves when every pseudoinverse it takes is
    perturbed by 1e-15 (relative), next to the after-vs-before difference: where the
    first is large, the case is decided by rounding."""
    import problems.allocation.closed_form as closed_form

    case = next(c for c in CASES if c["id"] == case_id)
    dyn: dict[str, Any] = {}
    after = plan_case(case, dyn)
    exact = closed_form.weighted_pseudoinverse

    def perturbed(*args, **kwargs):
        return exact(*args, **kwargs) * (1.0 + 1e-15)

    with before():
        ref = plan_case(case, dyn)
        with (
            mock.patch.object(closed_form, "weighted_pseudoinverse", perturbed),
            mock.patch.object(legacy, "weighted_pseudoinverse", perturbed),
        ):
            moved = plan_case(case, dyn)
    return {
        "case": case_id,
        "after_vs_before": _differences(after, ref),
        "before_perturbed_vs_before": _differences(moved, ref),
    }


def _parallel(run: Callable[[], None], repeat: int) -> dict[str, float]:
    """``run()`` alone and two ``run()`` on two threads at once, back to back ``repeat``
    times: the median ratio of the wall times (1: in parallel, 2: one after the other,
    from the GIL or from no free core) and the process CPU time per wall second of the
    two-thread runs (cores in use: 2 in parallel on free cores, 1 serialised)."""
    ratios, cores = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        one = time.perf_counter() - t0
        threads = [threading.Thread(target=run) for _ in range(2)]
        c0, t0 = time.process_time(), time.perf_counter()
        for th in threads:
            th.start()
        for th in threads:
            th.join()
        two = time.perf_counter() - t0
        ratios.append(two / one)
        cores.append((time.process_time() - c0) / two)
    return {
        "ratio_two_threads_over_one": statistics.median(ratios),
        "cores_in_use_two_threads": statistics.median(cores),
    }


def _control() -> None:
    """Native work that releases the GIL (hashlib on 16 MiB): what parallel looks like now."""
    data = b"\0" * (1 << 24)
    for _ in range(3):
        hashlib.sha256(data).digest()


def _timed(run: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--threads-repeat", type=int, default=5)
    ap.add_argument("--blocks", default="1,16,64,256", help="steps per compiled call to try")
    ap.add_argument("--freeze", type=Path, default=None, help="write the reference plans")
    ap.add_argument("--only", nargs="+", default=None, metavar="CASE", help="--freeze: these")
    ap.add_argument("--sensitivity", nargs="*", default=None, metavar="CASE")
    args = ap.parse_args()
    if args.freeze is not None:
        freeze(args.freeze, args.only)
        return
    if args.sensitivity is not None:
        ids = args.sensitivity or ["ramp-udmp", "ramp-udmp-undamped", "odin-pi", "odin-udmp"]
        print(json.dumps([sensitivity(c) for c in ids], indent=2))
        return
    dyn = {"paper-uvms": models.Dynamics(models.load_robot("paper-uvms"))}
    tasks = {
        "square": planner.load_task("square"),
        "ramped-square": planner.load_task(RAMPED_SQUARE),
    }
    cases = {
        f"{name}/{method}": {"task": task, "method": method, "faults": FAULTS}
        for name, task in tasks.items()
        for method in ("pseudoinverse", "udmp-closed-form")
    }
    for case in cases.values():  # compile or load once, outside the timing
        plan_case(case, dyn)
    times: dict[str, dict[str, list[float]]] = {c: {"before": [], "after": []} for c in cases}
    diff: dict[str, dict[str, float]] = {}
    for _ in range(args.repeat):
        for name, case in cases.items():  # interleaved: same machine load
            t0 = time.perf_counter()
            with before():
                old = plan_case(case, dyn)
            times[name]["before"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            new = plan_case(case, dyn)
            times[name]["after"].append(time.perf_counter() - t0)
            diff[name] = _differences(new, old)
    out: dict[str, Any] = {"benchmark": "closed_form", "robot": "paper-uvms", "faults": FAULTS}
    out["repeat"] = args.repeat
    out["load_average_1min"] = os.getloadavg()[0]
    out["task_load_s"] = {  # planner.plan given a task spec also builds the task
        name: _timed(lambda s=spec: planner.load_task(s), args.repeat)
        for name, spec in (("square", "square"), ("ramped-square", RAMPED_SQUARE))
    }
    out["plans"] = {}
    for name, tt in times.items():
        b, a = statistics.median(tt["before"]), statistics.median(tt["after"])
        out["plans"][name] = {
            "intervals": len(cases[name]["task"].time_grid()) - 1,
            "before_s": b,
            "after_s": a,
            "speedup": b / a,
            "relative_difference": diff[name],
        }
    ramp = cases["ramped-square/udmp-closed-form"]

    def plans(case: dict[str, Any], n: int) -> Callable[[], None]:
        return lambda: [plan_case(case, dyn) for _ in range(n)]

    out["block_steps"] = {}  # steps per compiled call
    for block in (int(b) for b in args.blocks.split(",")):
        with mock.patch.object(_step_module, "BLOCK_STEPS", block):
            plan_case(ramp, dyn)  # compile or load
            out["block_steps"][str(block)] = _timed(lambda: plan_case(ramp, dyn), args.repeat)
    pi = cases["ramped-square/pseudoinverse"]
    out["threads"] = {  # ramped square, 10 plans per thread after, 1 before
        "control_native_gil_released": _parallel(_control, args.threads_repeat),
        "after_udmp": _parallel(plans(ramp, 10), args.threads_repeat),
        "after_pseudoinverse": _parallel(plans(pi, 10), args.threads_repeat),
    }
    with before():  # the patch is process-wide: both threads run the interpreted code
        out["threads"]["before_udmp"] = _parallel(plans(ramp, 1), args.threads_repeat)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()

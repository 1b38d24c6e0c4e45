"""Closed-form plans against frozen reference plans of the interpreted implementation.

``tests/data/closed_form_reference.npz`` holds plans of the scenarios' tasks (square, ramped
square, circle, line, the ODIN moves) with both closed-form methods, faults on and off, and
options that change the compiled configuration (bands, drag gradient, damping) or only its
inputs (weights, gains, substeps, start state, actuator limits). They were written by the
per-step Python implementation (``python benchmarks/closed_form.py --freeze PATH``, which
times the product against that implementation, kept in ``closed_form_legacy.py`` beside
this test); rows are every 5th node and the last.

The frozen plans pin the options of their time: every case runs with
:data:`LEGACY_OPTIONS` (the pseudoinverse's path from rest to rest through the corners,
UDMP's former damping-ratio weights and posture gain; issue 13 changed these defaults).
``line-udmp-start`` was re-frozen after issue 13 fixed the start velocity of the closed
forms (``q' = B w0``; both implementations had solved ``B q' = w0``), the only case with a
start velocity; the four ODIN cases after issue 13 changed the ODIN preset's buoyancy (1.2 %
-> 0.2 N). Both with ``benchmarks/closed_form.py --freeze PATH --only CASE ...``.
"""

from __future__ import annotations

import json
from pathlib import Path

import closed_form_legacy as legacy
import numpy as np
import pytest
from conftest import at_home_depth

import models
import planner

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

DATA = Path(__file__).resolve().parents[1] / "data" / "closed_form_reference.npz"
#: Largest difference to the frozen plans, relative to each array's peak (at least 1).
TOL = {"frozen_plan": 1e-9}
#: Cases whose frozen plan is decided by rounding, with the measured reason: a 1e-15
#: relative perturbation of every pseudoinverse in the *frozen* (interpreted)
#: implementation moves its own plan by the amount given, so no reimplementation can
#: meet 1e-9 there (``python benchmarks/closed_form.py --sensitivity`` measures both).
TOL_ROUNDING = {
    # undamped, W_2 on the arm's rank-2 Jacobian: q moves 1.7e-6 under the perturbation;
    # the compiled plan is 3e-7 from the interpreted one run on the same machine (checked
    # below at 1e-5), but 1.6e-5 from the file on another machine (AMD EPYC, numpy
    # 2.4.6): the file's rounding is its machine's, so against the file 1e-4
    "ramp-udmp-undamped": {"q": 1e-4, "w": 1e-4, "w_dot": 1e-4, "F": 1e-4},
    # (the ODIN cases were rounding-decided with the former 1.2 % buoyancy, F 1.9e-4; with
    # the 0.2 N of issue 13 they are not: F moves 3.7e-13 under the perturbation)
}
#: Rounding-decided cases, compiled against interpreted on the same machine.
TOL_SAME_MACHINE = 1e-5


#: Options every frozen case runs with, per method (the defaults when they were frozen).
LEGACY_OPTIONS = {
    "pseudoinverse": {"timing": "waypoints"},
    "udmp-closed-form": {"weights": "damping-ratio", "k_posture": 1.0},
}


@pytest.fixture(scope="module")
def frozen():
    with np.load(DATA) as data:
        return {k: data[k] for k in data.files}


def _cases() -> list[dict]:
    with np.load(DATA) as data:
        return json.loads(str(data["cases"]))


@pytest.fixture(scope="module")
def dynamics(paper_dyn):
    return {"paper-uvms": paper_dyn, "odin": models.Dynamics(models.load_robot("odin"))}


def _rows(n_nodes: int) -> np.ndarray:
    return np.unique(np.r_[np.arange(0, n_nodes, 5), n_nodes - 1])


@pytest.mark.parametrize("case", _cases(), ids=lambda c: c["id"])
def test_plan_matches_the_frozen_reference(case, frozen, dynamics):
    dyn = dynamics[case.get("robot", "paper-uvms")]
    kwargs = {
        k: case[k] for k in ("method", "options", "start_state", "actuator_limits") if k in case
    }
    kwargs["options"] = {**LEGACY_OPTIONS[case["method"]], **case.get("options", {})}
    faults = [tuple(f) for f in case.get("faults", ())]
    p = planner.plan(dyn.robot, case["task"], faults=faults, dynamics=dyn, **kwargs)
    cid = case["id"]
    assert len(p.t) == int(frozen[f"{cid}/n_nodes"])
    idx = _rows(len(p.t))
    got = {"q": p.q[idx], "w": p.w[idx], "w_dot": p.w_dot[idx], "F": p.F[idx[idx < len(p.F)]]}
    for key, value in got.items():
        ref = frozen[f"{cid}/{key}"]
        if key == "q" and "start_state" not in case:  # frozen from a home at the surface
            ref = at_home_depth(ref, dyn.robot)
        scale = max(1.0, float(np.abs(ref).max()))
        err = float(np.abs(value - ref).max()) / scale
        tol = TOL_ROUNDING.get(cid, {}).get(key, TOL["frozen_plan"])
        assert err <= tol, f"{cid}: {key} differs by {err:.3g} (relative)"
    ref_unmet = float(frozen[f"{cid}/unmet_max"])
    unmet = p.stats["allocation_unmet_max"]
    assert abs(unmet - ref_unmet) <= TOL["frozen_plan"] * max(1.0, ref_unmet)


@pytest.mark.parametrize("cid", sorted(TOL_ROUNDING))
def test_rounding_decided_cases_match_the_interpreted_plan_on_this_machine(cid, dynamics):
    """Where the file can only be met loosely (its machine's rounding), the compiled plan
    must still agree with the interpreted implementation computed here."""
    case = next(c for c in legacy.CASES if c["id"] == cid)
    dyn = dict(dynamics)
    after = legacy.plan_case(case, dyn)
    with legacy.before():
        ref = legacy.plan_case(case, dyn)
    for key, err in legacy._differences(after, ref).items():
        assert err <= TOL_SAME_MACHINE, f"{cid}: {key} differs by {err:.3g} (relative)"


def test_the_frozen_cases_cover_both_methods_and_the_scenarios():
    cases = _cases()
    assert {c["method"] for c in cases} == {"pseudoinverse", "udmp-closed-form"}
    tasks = {c["task"] if isinstance(c["task"], str) else c["task"]["name"] for c in cases}
    assert tasks == {"square", "circle", "line", "odin-depth-sway-surge"}
    assert any(c.get("faults") for c in cases) and any(not c.get("faults") for c in cases)

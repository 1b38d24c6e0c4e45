"""IPOPT iteration counts of the NLP benchmark problems, pinned (+-10 %), and the safety of
their plans: a change that costs iterations (a start, a setting, a row) shows here.

Problems (``benchmarks/nlp.py --sections starts replan``): paper-uvms, the ramped square;
cold plans at N = 200 without faults and with T1 + T5 failed at 6 s, the main job's plan
(default grid, 185 intervals, T1 + T5), and the re-plan at 6 s of the N = 200 plan from
its state perturbed by 2 cm, 5 cm/s and 1 deg (``default_rng(0)``) with T1 + T5 failing
then. Iteration counts are deterministic (same build, same MUMPS); the objectives are
those of the old default (the kinematic guess) or better.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner

pytestmark = pytest.mark.slow

RAMP = {"name": "square", "params": {"ramp": True}}
T15 = [("T1", 6.0), ("T5", 6.0)]
#: case -> (iterations, objective at most): iterations of the new default start; the
#: objectives of the old default, the kinematic guess (104 / 64 / 74 iterations).
PINNED = {
    "N200-none": (31, 16.34705 * (1 + 1e-4)),
    "N200-T1+T5": (31, 17.40682),
    "main-job": (34, 17.56106),
}
REPLAN_ITERATIONS = 18


@pytest.fixture(scope="module")
def plans(paper_robot, paper_dyn):
    kw = {"method": "udmp-nlp", "dynamics": paper_dyn}
    return {
        "N200-none": planner.plan(paper_robot, RAMP, options={"intervals": 200}, **kw),
        "N200-T1+T5": planner.plan(paper_robot, RAMP, faults=T15, options={"intervals": 200}, **kw),
        "main-job": planner.plan(paper_robot, RAMP, faults=T15, **kw),
    }


def _off_plan(plan: planner.Plan, t: float) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    q = np.array([np.interp(t, plan.t, plan.q[:, j]) for j in range(plan.q.shape[1])])
    w = np.array([np.interp(t, plan.t, plan.w[:, j]) for j in range(plan.w.shape[1])])
    units = rng.normal(size=(3, 3))
    units /= np.linalg.norm(units, axis=1, keepdims=True)
    q[:3] += 0.02 * units[0]
    w[:3] += 0.05 * units[1]
    q[3:6] += math.radians(1.0) * units[2]
    return {"q": q, "w": w}


def _assert_safe(plan: planner.Plan, robot, faults, yaw0: float) -> None:
    """Clearance, reserve, heading band, failed thrusters at zero (and every check)."""
    assert plan.stats["status"] == "ok" and plan.stats["violations"] == [], plan.stats
    assert plan.metrics["min_clearance"] >= -1e-6
    assert plan.metrics["min_clearance_between_nodes"] >= -1e-3
    lim = np.abs(np.asarray(robot.actuator_limits, dtype=float)).max(axis=1)
    assert np.all(np.abs(plan.F) <= 0.9 * lim + 1e-6)  # the 10 % reserve
    # the band, eased on its side for a start turning out of it (stats["heading_escape"])
    excess = (plan.stats.get("heading_escape") or {}).get("excess", 0.0)
    assert np.all(np.abs(plan.q[:, 5] - yaw0) <= math.radians(45.0) + excess + 1e-6)
    for name, t_f in faults:
        j = robot.actuator_names.index(name)
        assert np.all(plan.F[plan.t[1:] > t_f, j] == 0.0)


@pytest.mark.parametrize("case", list(PINNED))
def test_cold_plans_take_their_pinned_iterations_to_an_optimum_no_worse(case, plans, paper_robot):
    plan = plans[case]
    iterations, objective = PINNED[case]
    assert plan.stats["start"]["guess"] == "udmp-closed-form"
    assert abs(plan.stats["iterations"] - iterations) <= 0.1 * iterations, plan.stats["iterations"]
    assert plan.stats["objective"] <= objective
    _assert_safe(plan, paper_robot, T15 if "T1" in case or "main" in case else [], plan.q[0, 5])


def test_the_replan_at_6_s_takes_its_pinned_iterations(plans, paper_robot, paper_dyn):
    first = plans["N200-none"]
    faults = [("T1", 6.0), ("T5", 6.0)]
    new = planner.replan(first, 6.0, _off_plan(first, 6.0), faults=faults, dynamics=paper_dyn)
    assert len(new.t) - 1 == 100 and new.stats["replan"]["warm_start"] == "primal"
    its = new.stats["iterations"]
    assert abs(its - REPLAN_ITERATIONS) <= max(1, 0.1 * REPLAN_ITERATIONS), its
    _assert_safe(new, paper_robot, faults, first.q[0, 5])

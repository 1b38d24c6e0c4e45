"""Section 5.2 as the paper ran it: the ODIN-type circle, Cases 1-3 (scenario
circle-faults-saturation), and the square as printed (square-paper, the start transient)."""

from __future__ import annotations

import numpy as np
import pytest

import models
import planner
from planner.comparison import load_scenario, run_comparison
from problems.allocation.closed_form import weighted_pseudoinverse

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

HORIZONTAL = ["T5", "T6", "T7", "T8"]


@pytest.fixture(scope="module")
def circle():
    return run_comparison("circle-faults-saturation", plots=False)


def test_the_unsaturated_plan_demands_more_than_the_limits(circle):
    """Fig. 16: after thruster 5 fails, thruster 7 near 200 N against +-150 N. Case 2's plan
    (measured T7 217 N, T6 and T8 142 N; 109 N on each before the fault)."""
    plan = circle.plans["case2"]
    names = models.load_robot("odin-type").actuator_names
    peak = dict(zip(names, np.abs(plan.F).max(axis=0)))
    assert max(peak[n] for n in HORIZONTAL) > 150.0
    assert peak["T7"] == max(peak.values())
    before = plan.t[:-1] < 7.0
    assert np.abs(plan.F[before][:, 4:]).max() < 150.0  # the faults make it exceed
    assert circle.rows["case2"]["sim_metrics"]["time_at_saturation_total"] == 0.0


def test_case3_saturates_a_healthy_thruster_and_the_law_keeps_the_limits(circle):
    for label in ("case3", "case3-saturation-law"):
        sim = circle.rows[label]["sim_metrics"]
        saturated = {n: t for n, t in sim["time_at_saturation"].items() if t > 0}
        assert saturated and set(saturated) <= {"T6", "T7", "T8"}, saturated
        assert sim["failed_delivered_max"] == 0.0
    law = circle.rows["case3-saturation-law"]["sim_metrics"]
    assert law["thrust_peak_ratio_max"] <= 1.0 + 1e-3
    # the price: larger tracking errors than Case 2 (paper: "the tracking errors are more
    # for the thruster saturation case")
    case2 = circle.rows["case2"]["sim_metrics"]["own_error_rms"]
    assert law["own_error_rms"] > 5 * case2


def test_the_weights_change_the_allocation_where_they_can(circle):
    """The saturation controller's commands differ with and without the weights. The
    plan's allocation cannot: the circle asks a pure force of a symmetric layout, whose
    least-norm allocation gives opposite thrusters opposite forces and eqs. 33-35 equal
    weights; weights equal on opposite pairs do not move the solution (checked here on
    the allocation matrix), weights that differ do."""
    a = circle.rollouts["case3-saturation-law"].F_cmd
    b = circle.rollouts["case3-law-no-weights"].F_cmd
    assert np.abs(a - b).max() > 0.1
    assert np.abs(circle.plans["case3"].F - circle.plans["case3-no-weights"].F).max() < 0.01
    E = np.asarray(models.load_robot("odin-type").allocation_matrix)[:, 4:]  # horizontals
    tau = np.array([120.0, -80.0, 0.0, 0.0, 0.0, 0.0])  # a pure horizontal force [N]
    least = weighted_pseudoinverse(E, np.ones(4)) @ tau
    np.testing.assert_allclose(least[0], -least[2], atol=1e-9)  # opposite thrusters
    paired = weighted_pseudoinverse(E, 1.0 / np.array([5.0, 1.0, 5.0, 1.0])) @ tau
    np.testing.assert_allclose(paired, least, atol=1e-9)
    uneven = weighted_pseudoinverse(E, 1.0 / np.array([5.0, 1.0, 1.0, 1.0])) @ tau
    assert np.abs(uneven - least).max() > 1.0


def test_the_circle_scenario_is_the_papers():
    scn = load_scenario("circle-faults-saturation")
    assert scn.robot == "odin-type" and scn.faults == (("T5", 7.0), ("T1", 12.0))
    task = planner.load_task(scn.task)
    assert task.duration == 20.0 and not task.time_warp
    robot = scn.load_robot()
    assert np.degrees(robot.home_q[5]) == pytest.approx(90.0)
    case3 = next(m for m in scn.methods if m["label"] == "case3")
    limits = case3["actuator_limits"]
    assert all(limits[n] == [-150.0, 150.0] for n in HORIZONTAL)
    assert all(limits[f"T{i}"] == [-50.0, 50.0] for i in (1, 2, 3, 4))
    # the vehicle starts on the circle: its start velocity is the task's
    v0 = models.Dynamics(robot).ee_velocity(robot.home_q, np.array(scn.start_state["w"]))
    np.testing.assert_allclose(np.ravel(v0), task.velocity(0.0)[0], atol=1e-6)


def test_the_papers_square_plans_with_every_method_and_a_start_transient():
    """Sec. 7.3 as printed: 10 s, no ramp, T1 + T5 at 6 s; the NLP starts at rest on a
    task that starts moving (catch-up window), the others by their task-space feedback."""
    scn = load_scenario("square-paper")
    task = planner.load_task(scn.task)
    assert task.duration == 10.0 and np.linalg.norm(task.start_velocity) > 0.5
    res = run_comparison(scn, methods=["udmp-nlp"], simulate=False, plots=False)
    row = res.rows["udmp-nlp"]
    assert row["status"] == "ok", row["error"]
    catch = row["plan_stats"]["catch_up"]
    assert catch["velocity_mismatch"] == pytest.approx(np.linalg.norm(task.start_velocity))
    assert catch["ee_error_max_after"] <= 1.001e-3  # the band is the tolerance after it
    assert catch["window"] > 1.0  # lengthened to the vehicle's catch-up time
    assert {m["method"] for m in scn.methods} == {"pseudoinverse", "udmp-closed-form", "udmp-nlp"}

"""A start state against the clearances: bodies that already overlap are refused at once by
every method (no plan can start there); a start inside a clearance but not touching is
planned by ``udmp-nlp`` with that clearance eased from the start value and regained at
the escape profile (``problems.trajectory.bounds.escape_distance``)."""

from __future__ import annotations

import time

import numpy as np
import pytest

import planner
from models.errors import InfeasibleProblemError
from planner.plan_result import describe_violation
from planner.requests.environment import Environment
from planner.violations import CLEARANCE_TOL, clearance_report
from problems.trajectory.bounds import ESCAPE_ACCELERATION, ESCAPE_SPEED, escape_distance

LINE = {"name": "line", "params": {"length": 1.0, "duration": 5.0, "direction": [0, 1, 0]}}
# The hull's bow is at x = 1.0 m at home: a 0.3 m sphere at x = 1.33 m leaves 3 cm, inside
# a 5 cm clearance (2 cm short); at x = 1.2 m it overlaps the hull by 10 cm.
# (at the home depth, z = 5 m)
NEAR = {"obstacles": [{"sphere": {"center": [1.33, 0, 5.0], "radius": 0.3}}], "clearance": 0.05}
INTO = {"obstacles": [{"sphere": {"center": [1.2, 0, 5.0], "radius": 0.3}}], "clearance": 0.05}


def _start_clearance(robot, q0, env_dict):
    env = Environment.parse(env_dict, "environment")
    return clearance_report(robot, np.array([0.0]), np.asarray(q0)[None], env)[0]


def test_the_escape_profile_starts_at_rest_and_is_continuous():
    a, v = ESCAPE_ACCELERATION, ESCAPE_SPEED
    tau = np.array([0.0, 1.0, v / a, v / a + 1.0])
    d = escape_distance(tau)
    assert d[0] == 0.0 and d[1] == pytest.approx(0.5 * a)
    assert d[2] == pytest.approx(0.5 * v * v / a)  # both branches meet at v / a
    assert d[3] - d[2] == pytest.approx(v)  # then at the cruise speed
    eps = 1e-6
    gap = escape_distance(v / a + eps) - escape_distance(v / a - eps)
    assert abs(gap) <= 2.0 * v * eps * (1 + 1e-6)  # no jump where the branches meet


@pytest.mark.parametrize("method", ["pseudoinverse", "udmp-closed-form", "udmp-nlp"])
@pytest.mark.timing
def test_overlapping_bodies_at_the_start_are_refused_at_once(paper_robot, paper_dyn, method):
    row = _start_clearance(paper_robot, paper_robot.home_q, INTO)
    assert row["pair"] == "hull / sphere 0" and row["min_clearance"] + 0.05 < -0.05
    t0 = time.perf_counter()
    with pytest.raises(InfeasibleProblemError) as e:
        planner.plan(paper_robot, LINE, method, environment=INTO, dynamics=paper_dyn)
    assert time.perf_counter() - t0 < 5.0  # no solver run (the NLP took 25 s to refuse)
    assert e.value.field == "environment"
    assert "hull / sphere 0 by 0.1 m" in e.value.message and "t = 0 s" in e.value.message
    seabed = {"seabed": {"depth": 2.0}}  # above the start (5 m deep)
    with pytest.raises(InfeasibleProblemError, match="seabed") as e:
        planner.plan(paper_robot, LINE, method, environment=seabed, dynamics=paper_dyn)
    assert e.value.field == "environment"


def test_an_arm_through_its_own_hull_at_the_start_is_refused(paper_robot, paper_dyn):
    q0 = np.array(paper_robot.home_q)
    q0[6] = np.deg2rad(150.0)  # J1 swings link 1 through the body
    start = {"q": q0.tolist(), "w": [0.0] * 9}
    with pytest.raises(InfeasibleProblemError, match="J1 link / hull") as e:
        planner.plan(paper_robot, LINE, "udmp-closed-form", start_state=start, dynamics=paper_dyn)
    assert e.value.field == "start_state.q"


def test_a_replan_from_a_state_inside_an_obstacle_is_refused(paper_robot, paper_dyn):
    plan = planner.plan(paper_robot, LINE, "udmp-closed-form", dynamics=paper_dyn)
    k = len(plan.t) // 2
    state = {"q": plan.q[k].tolist(), "w": plan.w[k].tolist()}
    centre = (plan.q[k, :3] + [0.5, 0.0, 0.0]).tolist()  # the hull's middle plus 0.5 m
    env = {"obstacles": [{"sphere": {"center": centre, "radius": 0.4}}]}
    with pytest.raises(InfeasibleProblemError, match="hull / sphere 0") as e:
        planner.replan(plan, float(plan.t[k]), state, environment=env, dynamics=paper_dyn)
    assert e.value.field == "environment"


@pytest.mark.slow
def test_the_nlp_moves_out_of_a_clearance_it_starts_inside(paper_robot, paper_dyn):
    """2 cm inside a 5 cm clearance at the start: the plan holds the start value there,
    never falls below the eased bound, and has the clearance back within the profile's
    time (0.89 s for 2 cm); the plan says so (status "violations", at t = 0)."""
    c0 = _start_clearance(paper_robot, paper_robot.home_q, NEAR)["min_clearance"]
    assert -0.03 < c0 < -0.01
    p = planner.plan(
        paper_robot,
        LINE,
        "udmp-nlp",
        environment=NEAR,
        dynamics=paper_dyn,
        options={"intervals": 50},
    )
    assert p.stats["solver_status"] == "Solve_Succeeded"
    assert p.stats["status"] == "violations"
    (hit,) = p.stats["violations"]
    assert hit["kind"] == "collision" and hit["time"] == 0.0
    assert hit["clearance"] == pytest.approx(c0, abs=1e-6)
    regained = float(np.sqrt(2.0 * -c0 / ESCAPE_ACCELERATION))
    assert hit["from"] == 0.0 and 0.0 < hit["until"] <= regained  # only while escaping
    assert "(inside from 0.00 to" in describe_violation(hit)
    env = Environment.parse(NEAR, "environment")
    c = np.array(
        [
            clearance_report(paper_robot, p.t[k : k + 1], p.q[k : k + 1], env)[0]["min_clearance"]
            for k in range(len(p.t))
        ]
    )
    # the NLP's rows are conservative (sampled with a margin): the fine check is above them
    assert np.all(c >= np.minimum(c0 + escape_distance(p.t - p.t[0]), 0.0) - CLEARANCE_TOL)
    assert np.all(c[p.t >= regained + 1e-9] >= -CLEARANCE_TOL)
    assert np.max(np.linalg.norm(p.ee - p.ee_ref, axis=1)) <= 1.5e-3  # still on the task


@pytest.mark.slow
def test_a_replan_from_a_state_that_drifted_inside_a_clearance_moves_out(paper_robot, paper_dyn):
    """The pilot's case: mid-task the measured vehicle is 2 cm short of an obstacle's 5 cm
    clearance (it drifted); the re-plan from that state regains the clearance instead of
    being refused, and stays on the task."""
    plan = planner.plan(
        paper_robot, LINE, "udmp-nlp", dynamics=paper_dyn, options={"intervals": 50}
    )
    k = len(plan.t) // 2
    t_now = float(plan.t[k])
    state = {"q": plan.q[k].tolist(), "w": plan.w[k].tolist()}
    # a sphere ahead of the bow at the measured pose: the bow 3 cm from its surface
    R_yaw = plan.q[k, 5]
    bow = plan.q[k, :3] + 1.33 * np.array([np.cos(R_yaw), np.sin(R_yaw), 0.0])
    env = {"obstacles": [{"sphere": {"center": bow.tolist(), "radius": 0.3}}], "clearance": 0.05}
    c0 = _start_clearance(paper_robot, plan.q[k], env)["min_clearance"]
    assert -0.03 < c0 < -0.01, c0
    new = planner.replan(plan, t_now, state, environment=env, dynamics=paper_dyn)
    assert new.stats["solver_status"] == "Solve_Succeeded"
    (hit,) = new.stats["violations"]
    assert hit["from"] == pytest.approx(t_now) and hit["clearance"] == pytest.approx(c0, abs=1e-6)
    assert hit["until"] - t_now <= float(np.sqrt(2.0 * -c0 / ESCAPE_ACCELERATION))
    assert np.max(np.linalg.norm(new.ee - new.ee_ref, axis=1)[1:]) <= 1.5e-3

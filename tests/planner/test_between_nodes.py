"""The task error between a plan's nodes: the Hermite midpoints and the plan metric."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

import planner
from planner.between_nodes import BETWEEN_MAX_SAMPLES, between_samples, motion_bound, path_lengths
from planner.metrics import hermite_midpoints, hermite_points
from planner.plan_result import describe_violation


def test_hermite_midpoints_match_scipys_cubic_hermite_spline_on_an_uneven_grid():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.05, 0.3, 12))
    x = rng.normal(size=(12, 4))
    x_dot = rng.normal(size=(12, 4))
    expected = CubicHermiteSpline(t, x, x_dot, axis=0)(0.5 * (t[:-1] + t[1:]))
    np.testing.assert_allclose(hermite_midpoints(t, x, x_dot), expected, rtol=0, atol=1e-12)


def test_hermite_midpoints_are_exact_for_a_cubic():
    t = np.linspace(-1.0, 2.0, 7)

    def x(s):
        return np.stack([2 * s**3 - s + 1, -(s**2) + 3 * s], axis=1)

    def x_dot(s):
        return np.stack([6 * s**2 - 1, -2 * s + 3], axis=1)

    mid = 0.5 * (t[:-1] + t[1:])
    np.testing.assert_allclose(hermite_midpoints(t, x(t), x_dot(t)), x(mid), atol=1e-12)


@pytest.mark.slow
def test_a_plan_reports_the_task_error_at_its_interval_midpoints(paper_robot, paper_dyn):
    task = planner.load_task("circle", diameter=0.6, period=4.0, ramp=True)
    plan = planner.plan(paper_robot, task, method="pseudoinverse")
    t, q = plan.t, plan.q
    # brute force: scipy's spline of every coordinate, the kinematics at the midpoints
    qd = np.asarray(paper_dyn.qdot(q, plan.w))
    mid = 0.5 * (t[:-1] + t[1:])
    q_mid = CubicHermiteSpline(t, q, qd, axis=0)(mid)
    origin = plan.ee_ref[0] - task.position(t[:1])[0]  # the task placed at the start
    ref_mid = origin + task.position(mid)
    err = np.linalg.norm(np.asarray(paper_dyn.ee_position(q_mid)) - ref_mid, axis=1)
    between = plan.metrics["ee_error_between_max"]
    assert abs(between - err.max()) < 1e-12
    # the closed form's grid is fine: between its nodes the error is what the nodes show
    assert abs(between - plan.metrics["ee_error_max"]) < 0.05 * plan.metrics["ee_error_max"]
    assert ("task error between nodes", f"{between:.4g} m") in plan.summary_rows()


# ------------------------------------------------------------- collisions between the nodes
def test_hermite_points_match_scipy_at_any_fraction_and_on_chosen_intervals():
    rng = np.random.default_rng(11)
    t = np.cumsum(rng.uniform(0.05, 0.3, 9))
    x, x_dot = rng.normal(size=(9, 3)), rng.normal(size=(9, 3))
    spline = CubicHermiteSpline(t, x, x_dot, axis=0)
    for s in (0.0, 0.2, 0.5, 0.9, 1.0):
        expected = spline(t[:-1] + s * np.diff(t))
        np.testing.assert_allclose(hermite_points(t, x, x_dot, s), expected, atol=1e-12)
        k = np.array([1, 4, 7])
        np.testing.assert_allclose(
            hermite_points(t, x, x_dot, s, intervals=k), expected[k], atol=1e-12
        )


def test_the_motion_bound_covers_the_end_effectors_path_between_nodes(paper_robot, paper_dyn):
    """Brute force: the end-effector (the arm's farthest point) sampled densely along the
    Hermite path; its path length inside every interval stays below the bound."""
    plan = planner.plan(
        paper_robot, {"name": "square", "params": {"dt": 0.25}}, method="pseudoinverse"
    )
    t, q = plan.t, plan.q
    qd = np.asarray(paper_dyn.qdot(q, plan.w))
    length = _ee_path_lengths(paper_dyn, t, q, qd)
    bound = motion_bound(paper_robot, t, q, qd)
    assert np.all(length <= bound) and length.max() > 0.05  # it moves, and within the bound


def _ee_path_lengths(dyn, t, q, qd, n=81):
    fractions = np.linspace(0.0, 1.0, n)
    ee = np.stack(
        [
            np.asarray(dyn.ee_position(hermite_points(t, q, qd, s))).reshape(-1, 3)
            for s in fractions
        ],
        axis=1,
    )  # (N, n, 3)
    return np.linalg.norm(np.diff(ee, axis=1), axis=2).sum(axis=1)


def test_a_joint_that_swings_out_and_back_between_equal_nodes_is_sampled(paper_robot, paper_dyn):
    """Both nodes at home, joint 1 at +1 then -1 rad/s over 0.5 s: the straight step is 0,
    the Hermite path swings 0.125 rad out and back (the bound counted only the step and
    skipped the interval)."""
    t = np.array([0.0, 0.5])
    q = np.tile(paper_robot.home_q, (2, 1))
    qd = np.zeros_like(q)
    qd[:, 6] = [1.0, -1.0]
    L = path_lengths(t, q, qd)
    assert L[0, 6] == pytest.approx(8 / 27 * 0.5 * 2)  # >= the true 0.25 rad
    s = np.linspace(0.0, 1.0, 401)
    j1 = np.array([hermite_points(t, q, qd, v)[0, 6] for v in s])
    assert np.abs(np.diff(j1)).sum() == pytest.approx(0.25, rel=1e-4) and 0.25 <= L[0, 6]
    bound = motion_bound(paper_robot, t, q, qd)
    assert _ee_path_lengths(paper_dyn, t, q, qd)[0] <= bound[0]
    t_b, _ = between_samples(paper_robot, t, q, qd, np.array([0.02, 0.02]), 1e-3)
    assert len(t_b) == BETWEEN_MAX_SAMPLES  # sampled, and finely: the arm tip swings far


def test_between_samples_split_each_interval_by_its_motion_and_skip_clear_ones(paper_robot):
    """The vehicle moves 0.25 m in x on the first second (rates matching the step) and
    stays on the second: 3 parts (2 samples) there, the midpoint on the second."""
    t = np.array([0.0, 1.0, 2.0])
    q = np.tile(paper_robot.home_q, (3, 1))
    q[1:, 0] += 0.25
    qd = np.zeros_like(q)
    qd[0, 0] = qd[1, 0] = 0.25
    assert motion_bound(paper_robot, t, q, qd) == pytest.approx([0.25, 0.25 * 8 / 27 * 1.0])
    t_b, q_b = between_samples(paper_robot, t, q, qd)
    np.testing.assert_allclose(t_b, [1 / 3, 2 / 3, 1.5])
    assert q_b.shape == (3, q.shape[1]) and q_b[0, 0] == pytest.approx(q[0, 0] + 0.25 / 3)
    far = np.full(3, 10.0)  # every node 10 m from any contact: nothing to sample
    assert len(between_samples(paper_robot, t, q, qd, far)[0]) == 0
    near = np.array([0.0, 0.0, 10.0])  # only the first interval can reach a contact
    np.testing.assert_allclose(between_samples(paper_robot, t, q, qd, near)[0], [1 / 3, 2 / 3])


def test_a_link_that_passes_through_a_thin_obstacle_between_nodes_is_a_collision(paper_robot):
    """A 2 cm sphere where the end-effector passes between two nodes 0.5 s apart: both
    nodes are clear (it used to be "ok"), link 3 drives through it between them."""
    task = {
        "name": "line",
        "params": {"length": 2.0, "duration": 5.0, "direction": [0, 1, 0], "dt": 0.5},
    }
    free = planner.plan(paper_robot, task, method="pseudoinverse")
    k = int(np.argmax(np.linalg.norm(np.diff(free.ee, axis=0), axis=1)))
    centre = (0.5 * (free.ee[k] + free.ee[k + 1])).tolist()
    env = {"obstacles": [{"sphere": {"center": centre, "radius": 0.02}}], "clearance": 0.0}
    plan = planner.plan(paper_robot, task, method="pseudoinverse", environment=env)
    assert plan.metrics["min_clearance"] > 0.01  # the nodes are clear
    (hit,) = [v for v in plan.stats["violations"] if v["kind"] == "collision"]
    assert hit["between_nodes"] and "sphere 0" in hit["pair"] and hit["clearance"] < -0.05
    assert plan.t[k] < hit["time"] < plan.t[k + 1]
    assert plan.metrics["min_clearance_between_nodes"] == hit["clearance"]
    assert "between nodes" in describe_violation(hit)

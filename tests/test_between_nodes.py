"""The task error between a plan's nodes: the Hermite midpoints and the plan metric."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicHermiteSpline

import planner
from planner.metrics import hermite_midpoints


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

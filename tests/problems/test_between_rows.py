"""The clearance rows between the nodes (problems/trajectory/between.py): the path is the
cubic Hermite interpolant a plan check samples, and a plan that keeps away from the
environment is left as it is."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from problems.trajectory.between import FRACTIONS, between_lift, hermite_interior


def test_the_path_between_nodes_is_the_cubic_hermite_interpolant(paper_dyn, paper_robot):
    """Against scipy's spline through the nodes with the rates q' = B(q) w."""
    rng = np.random.default_rng(3)
    n = paper_robot.n_dof
    t = np.cumsum(np.r_[0.0, rng.uniform(0.05, 0.3, 6)])  # uneven steps
    q = np.array(paper_robot.home_q) + 0.2 * rng.normal(size=(t.size, n))
    w = rng.normal(size=(t.size, n))
    qd = np.einsum("kij,kj->ki", np.asarray(paper_dyn.velocity_transform(q)), w)
    spline = CubicHermiteSpline(t, q, qd, axis=0)
    inner = hermite_interior(paper_dyn, t, q, w)
    assert inner.shape == (t.size - 1, len(FRACTIONS), n)
    times = t[:-1, None] + np.asarray(FRACTIONS)[None, :] * np.diff(t)[:, None]
    np.testing.assert_allclose(inner, spline(times), rtol=0, atol=1e-12)


@pytest.mark.slow
def test_without_a_seabed_or_obstacles_nothing_is_measured(paper_robot):
    """Rows of links against the hull are a conservative bound: never lifted."""
    import planner
    from problems.trajectory import TrajectoryNLP

    ramp = {"name": "square", "params": {"ramp": True}}
    plan = planner.plan(paper_robot, ramp, method="udmp-nlp", options={"intervals": 40})
    assert plan.stats["between_rounds"] == 0
    nlp = TrajectoryNLP.build(paper_robot, 40)
    assert nlp.clearance_names and not any("seabed" in n for n in nlp.clearance_names)
    assert between_lift(nlp._core, None, None, None) is None  # not even evaluated

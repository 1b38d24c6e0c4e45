"""The free surface: plans that take a body out of the water are not ok."""

from __future__ import annotations

import numpy as np
import pytest

import models
import planner
from models.spatial import rpy_matrix
from planner.plan_result import describe_violation
from planner.violations import surface_violations

RISE = {"name": "line", "params": {"length": 6.0, "duration": 30.0, "direction": [0, 0, -1]}}


@pytest.mark.parametrize("name", ["paper-uvms", "odin", "odin-type"])
def test_the_presets_start_under_water(name):
    robot = models.load_robot(name)
    assert robot.home_q[2] == 5.0
    q = np.array(robot.home_q)[None]
    assert surface_violations(robot, np.zeros(1), q) == []


def test_a_plan_that_lifts_the_hull_out_of_the_water_is_not_ok(paper_robot):
    """6 m up from 1 m deep: the hull leaves the water (it used to be "ok"). Independent
    check: the highest point of the ellipsoid hull (semi-axes ``a``, centred on the body
    origin) is ``z - |diag(a) R^T e_z|`` (its support function along up)."""
    start = np.array(paper_robot.home_q)
    start[2] = 1.0
    plan = planner.plan(
        paper_robot, RISE, method="pseudoinverse", start_state={"q": start.tolist()}
    )
    assert plan.stats["status"] == "violations"
    hull = next(
        v for v in plan.stats["violations"] if v["kind"] == "surface" and v["body"] == "hull"
    )
    a = np.asarray(paper_robot.vehicle.semi_axes)
    top = np.array(
        [
            z - np.linalg.norm(a * (np.asarray(rpy_matrix(*att), dtype=float).T @ [0.0, 0.0, 1.0]))
            for z, att in zip(plan.q[:, 2], plan.q[:, 3:6])
        ]
    )  # NED: up is -z
    assert hull["height"] == pytest.approx(-top.min(), abs=1e-6)
    out = plan.t[top < 0]
    assert hull["from"] == pytest.approx(out[0]) and hull["until"] == pytest.approx(out[-1])
    assert "hull" in describe_violation(hull) and "above the surface" in describe_violation(hull)
    # from the home depth the same rise stays under water for the hull's first metres
    deep = planner.plan(paper_robot, RISE, method="pseudoinverse")
    assert deep.q[:, 2].min() > 0.0 and not [
        v for v in deep.stats["violations"] if v["kind"] == "surface" and v["body"] == "hull"
    ]

"""The fair errors of a comparison (planner.comparison.tracking) against geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
from planner.comparison.tracking import (
    geometric_path,
    path_distance,
    plan_errors,
    rollout_errors,
)
from planner.tasks import load_task

RAMPED = {"name": "square", "params": {"ramp": True}}
TOL = {"exact": 1e-12, "chord": 1e-6}  # [m]; chord: sagitta of the sampled circle


def test_path_distance_is_the_distance_to_the_curve():
    task = load_task("circle")  # radius 1.325 m, centre (-R, 0, 0)
    R = 1.325
    path = geometric_path(task)
    rng = np.random.default_rng(0)
    angle = rng.uniform(0, 2 * np.pi, 200)
    radius = R + rng.uniform(-0.3, 0.3, 200)
    pts = np.c_[-R + radius * np.cos(angle), radius * np.sin(angle), rng.uniform(-0.2, 0.2, 200)]
    expected = np.hypot(radius - R, pts[:, 2])
    np.testing.assert_allclose(path_distance(pts, path), expected, atol=TOL["chord"])


def test_path_error_ignores_timing_and_task_error_does_not(paper_robot, paper_dyn):
    """The raw square flown on another clock (2 s late): no path error, a task error."""
    task = load_task("square").anchored(np.array([1.0, 2.0, 3.0]))
    t = np.linspace(0.0, 10.0, 1001)
    late = task.raw_position(np.clip(t - 2.0, 0.0, None))
    assert path_distance(late, geometric_path(task)).max() < TOL["exact"]
    assert np.linalg.norm(late - task.position(t), axis=1).max() > 1.0


def test_a_replayed_plan_has_no_own_error_and_its_known_path_error(paper_robot, paper_dyn):
    """Replaying the plan itself: own error exactly 0. The conventional path of the ramped
    square cuts each interior corner with a parabolic blend of tb; its midpoint, on the
    corner's bisector, is |dv| tb / 8 from the corner, i.e. |dv| tb / (8 sqrt 2) =
    0.8 tb / 8 = 5 cm from both sides: the path error of the path itself."""
    task = load_task(RAMPED)
    tb = 0.5
    conv = task.with_corner_blends(tb)
    t = np.linspace(0.0, task.duration, 5001)
    mid = np.asarray(task.waypoints[0])[1:-1]  # blend midpoints (task time)
    err = plan_errors(task, conv.position(np.union1d(t, mid)))
    assert err["path_error_max"] == pytest.approx(0.8 * tb / 8, rel=1e-6)
    pl = planner.plan(paper_robot, RAMPED, method="pseudoinverse", dynamics=paper_dyn)
    anchored = task.anchored(pl.ee_ref[0])
    replay = rollout_errors(paper_dyn, anchored, pl.t, pl.q, pl.ee)
    assert replay["own_error_max"] == 0.0
    assert replay["path_error_max"] == pytest.approx(
        plan_errors(anchored, pl.ee)["path_error_max"], rel=1e-12
    )
    # the plan follows its path (blends included) to 2.5 cm at the start, 5 mm after
    assert replay["path_error_max"] == pytest.approx(0.05, abs=0.005)
    assert replay["task_error_rms"] == pytest.approx(pl.metrics["ee_error_rms"], rel=1e-12)


@pytest.mark.slow
def test_closed_loop_errors_obey_the_triangle_inequality(paper_robot, paper_dyn):
    """Flown without noise or model error on ideal thrusters that never saturate, the own
    error is small, and the flight's distance to the path differs from the plan's by at
    most the own error."""
    robot = paper_robot.with_actuator_limits({n: [-1e5, 1e5] for n in paper_robot.actuator_names})
    pl = planner.plan(robot, RAMPED, method="udmp-closed-form", dynamics=paper_dyn)
    ro = planner.simulate(robot, pl, thrusters="ideal")
    task = load_task(RAMPED).anchored(pl.ee_ref[0])
    err = rollout_errors(paper_dyn, task, ro.t, ro.q_ref, ro.ee)
    assert err["own_error_max"] < 0.015  # measured 7.5 mm (2.5 mm RMS)
    path = geometric_path(task)
    own = np.linalg.norm(ro.ee - np.asarray(paper_dyn.ee_position(ro.q_ref)), axis=1)
    flown = path_distance(ro.ee, path)
    planned = path_distance(np.asarray(paper_dyn.ee_position(ro.q_ref)), path)
    assert np.all(np.abs(flown - planned) <= own + 1e-9)
    assert math.isclose(err["path_error_max"], flown.max())

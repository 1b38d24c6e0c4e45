"""The NLP's start transient: a task that starts moving while the robot is at rest (the
paper's own 10 s unramped square) is planned with the end-effector band relaxed over a
catch-up window, then tight (issue 13 item 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
from models.errors import InfeasibleProblemError
from planner.methods.catch_up import catch_up_time
from planner.methods.context import Deadline, PlanningContext
from planner.requests.environment import Environment

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes


def test_catch_up_time_is_the_bang_bang_time_of_a_point_mass(paper_robot, paper_dyn):
    """Along body x at the home pose: a = sum |e_i . x| F_i / M_xx, and the bang-bang
    catch-up of a target moving at v from rest takes (2 + sqrt 2) v / a; a start error e
    alone takes 2 sqrt(e / a) (accelerate half way, brake half way)."""
    task = planner.load_task("square")
    q0 = np.array(paper_robot.home_q)  # level, yaw 0: body x is NED x
    ctx = PlanningContext(
        paper_robot,
        paper_dyn,
        task,
        task.time_grid(),
        q0,
        np.zeros_like(q0),
        (),
        Deadline(None),
        Environment.parse(None, "environment"),
    )
    E = np.asarray(paper_robot.thruster_matrix)[:3]
    lim = np.abs(np.asarray(paper_robot.actuator_limits)[: paper_robot.n_thrusters]).max(axis=1)
    a = float(np.sum(np.abs(E[0]) * lim)) / float(np.asarray(paper_dyn.mass_matrix(q0))[0, 0])
    x = np.array([1.0, 0.0, 0.0])
    assert catch_up_time(ctx, x, 0.0, 0.5) == pytest.approx((2 + math.sqrt(2)) * 0.5 / a)
    assert catch_up_time(ctx, x, 0.2, 0.0) == pytest.approx(2 * math.sqrt(0.2 / a))
    # the reserve takes thrust away: longer
    assert catch_up_time(ctx, x, 0.0, 0.5, reserve=0.1) > catch_up_time(ctx, x, 0.0, 0.5)


@pytest.fixture(scope="module")
def unramped(paper_robot, paper_dyn):
    """The paper's square as printed: 10 s, no ramp, T1 + T5 failing at 6 s."""
    return planner.plan(
        paper_robot,
        {"name": "square", "params": {"ramp": False}},
        method="udmp-nlp",
        faults=[("T1", 6.0), ("T5", 6.0)],
        dynamics=paper_dyn,
    )


def test_the_unramped_square_is_planned_with_a_start_transient(unramped):
    stats = unramped.stats
    assert stats["status"] == "ok" and stats["feasible"], stats.get("violations")
    cu = stats["catch_up"]
    # the robot starts at rest while the task moves at ~0.58 m/s (30 harmonics)
    assert cu["start_error"] == 0.0 and cu["velocity_mismatch"] > 0.5
    # the 1 s asked is lengthened to what the vehicle needs (its thrust, its mass)
    assert cu["asked"] == 1.0 and cu["window"] == cu["vehicle_catch_up_time"] > 1.0
    # it lags inside the window and is back on the task (the 1 mm band) after it
    err = np.linalg.norm(unramped.ee - unramped.ee_ref, axis=1)
    after = unramped.t >= cu["window"]
    assert err[~after].max() == pytest.approx(cu["ee_error_max_in_window"]) and err.max() > 0.05
    assert err[after].max() <= 1e-3 + 1e-6
    # the band it stayed in: tol + (e0 + v0 T) (1 - t / T)^2
    s = np.clip(1 - unramped.t / cu["window"], 0, None)
    band = 1e-3 + (cu["start_error"] + cu["velocity_mismatch"] * cu["window"]) * s**2
    assert np.all(err <= band + 1e-6)
    # the failed thrusters give nothing after 6 s
    late = unramped.t[:-1] >= 6.0
    assert np.abs(unramped.F[late][:, [0, 4]]).max() <= 1e-6


def test_without_a_window_the_velocity_jump_is_refused(paper_robot, paper_dyn):
    with pytest.raises(InfeasibleProblemError, match="ramp"):
        planner.plan(
            paper_robot,
            {"name": "square", "params": {"ramp": False}},
            method="udmp-nlp",
            dynamics=paper_dyn,
            options={"catch_up_window": 0.0},
        )

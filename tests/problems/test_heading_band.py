"""The NLP's heading band: an angle (wrapped), and a start outside it is planned back in."""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
from problems.trajectory.bounds import (
    ESCAPE_YAW_ACCELERATION,
    ESCAPE_YAW_RATE,
    escape_distance,
    heading_band,
)

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

BAND = math.radians(45.0)
LINE = {"name": "line", "params": {"length": 1.0, "duration": 6.0}}


def test_the_band_is_centred_on_the_requested_heading_nearest_the_start_yaw():
    hb = heading_band(3.1 - 2 * math.pi, 3.1, BAND)  # a wrapped reading of the same yaw
    assert hb.center == pytest.approx(3.1 - 2 * math.pi) and hb.excess == 0.0
    assert heading_band(0.0, 2 * math.pi, BAND).center == pytest.approx(0.0, abs=1e-12)
    assert heading_band(0.0, 1000.0, BAND).center == pytest.approx(
        1000.0 - 2 * math.pi * round(1000.0 / (2 * math.pi))
    )
    none = heading_band(0.7, None, BAND)
    assert (none.center, none.start_offset, none.excess) == (0.7, 0.0, 0.0)
    assert heading_band(2.0, 0.0, math.inf).excess == 0.0  # no band


def test_a_start_outside_the_band_eases_its_side_back_along_the_escape_profile():
    hb = heading_band(1.0 + BAND + 0.5, 1.0, BAND)  # 0.5 rad above the band
    assert hb.excess == pytest.approx(0.5) and hb.start_offset > 0
    tau = np.linspace(0.0, 10.0, 1001)
    lo, hi = hb.limits(tau)
    assert np.all(lo == pytest.approx(1.0 - BAND))  # the other side is the band
    assert hi[0] == pytest.approx(1.0 + BAND + 0.5)  # the start is inside its bounds
    assert np.all(np.diff(hi) <= 1e-15)  # never widens
    turned = escape_distance(tau, ESCAPE_YAW_ACCELERATION, ESCAPE_YAW_RATE)
    np.testing.assert_allclose(hi, 1.0 + BAND + np.maximum(0.5 - turned, 0.0))
    back = hb.back_after()  # 0.5 rad: 2 s to reach 0.1 rad/s (0.1 rad), then 4 s
    assert back == pytest.approx(6.0)
    assert hb.limits(np.array([back - 0.01]))[1][0] > 1.0 + BAND
    assert hb.limits(np.array([back]))[1][0] == pytest.approx(1.0 + BAND)
    below = heading_band(1.0 - BAND - 0.05, 1.0, BAND)  # below: the lower side eases
    lo, hi = below.limits(np.array([0.0, 10.0]))
    assert lo[0] == pytest.approx(1.0 - BAND - 0.05) and lo[1] == pytest.approx(1.0 - BAND)
    assert below.back_after() == pytest.approx(math.sqrt(2 * 0.05 / ESCAPE_YAW_ACCELERATION))


@pytest.fixture(scope="module")
def plan_at_3_1(paper_robot):
    q = np.array(paper_robot.home_q)
    q[5] = 3.1
    return planner.plan(
        paper_robot,
        LINE,
        method="udmp-nlp",
        start_state={"q": q.tolist()},
        options={"intervals": 60},
    )


def test_a_replan_from_a_wrapped_yaw_reading_keeps_the_first_plans_band(plan_at_3_1):
    """A navigation filter reports yaw in (-pi, pi]: 3.1 - 2 pi for the plan's 3.1 rad.
    The re-plan used to be infeasible ("integration defect of q in yaw of 6.281")."""
    p, k = plan_at_3_1, 20
    q = p.q[k].copy()
    q[5] -= 2 * math.pi
    new = planner.replan(p, p.t[k], {"q": q.tolist(), "w": p.w[k].tolist()})
    assert new.stats["status"] == "ok" and "heading_escape" not in new.stats
    center = 3.1 - 2 * math.pi
    assert np.all(np.abs(new.q[:, 5] - center) <= BAND + 1e-9)
    assert np.abs(new.q[:, 5] - q[5]).max() < 0.1  # the same heading, not a turn of 2 pi
    unwrapped = planner.replan(p, p.t[k], {"q": p.q[k].tolist(), "w": p.w[k].tolist()})
    # the warm start is the same plan moved by -2 pi, so the solve is the same one
    assert new.stats["iterations"] <= unwrapped.stats["iterations"] + 2


def test_a_heading_centre_given_as_the_start_yaw_plus_2_pi_is_the_start_yaw(paper_robot):
    plain = planner.plan(paper_robot, LINE, method="udmp-nlp", options={"intervals": 60})
    turned = planner.plan(
        paper_robot,
        LINE,
        method="udmp-nlp",
        options={"intervals": 60, "heading_center": 2 * math.pi},
    )
    assert turned.stats["status"] == "ok"
    assert turned.stats["iterations"] == plain.stats["iterations"]
    assert turned.stats["objective"] == pytest.approx(plain.stats["objective"], rel=1e-9)


def test_a_replan_from_outside_the_band_turns_back_inside_within_the_profile(plan_at_3_1):
    p, k = plan_at_3_1, 10
    q = p.q[k].copy()
    q[5] = 3.1 - BAND - 0.1  # the vehicle turned 0.1 rad past the band's edge
    new = planner.replan(p, p.t[k], {"q": q.tolist(), "w": p.w[k].tolist()})
    esc = new.stats["heading_escape"]
    # (the plan's own yaw rate there, a few mrad/s, adds its stop: < 0.1 mrad, 0.1 s)
    assert esc["excess"] == pytest.approx(0.1, abs=1e-4) and esc["start_offset"] < 0
    back = 0.1 / ESCAPE_YAW_RATE + 0.5 * ESCAPE_YAW_RATE / ESCAPE_YAW_ACCELERATION
    assert esc["back_after"] == pytest.approx(back, abs=0.1)
    lo, _ = heading_band(q[5], 3.1, BAND).limits(new.t - new.t[0])
    assert np.all(new.q[:, 5] >= lo - 1e-7)  # never below the eased bound
    back = new.t - new.t[0] >= esc["back_after"]
    assert np.all(new.q[back, 5] >= 3.1 - BAND - 1e-7)  # inside from then on


def test_a_start_still_turning_away_from_the_band_first_stops_then_turns_back():
    hb = heading_band(1.0 + BAND + 0.1, 1.0, BAND, yaw_rate=0.1)  # outside, turning out
    stop = 0.1 / ESCAPE_YAW_ACCELERATION  # 2 s to stop, 0.1 rad further out
    assert hb.outward_rate == 0.1 and hb.stop_time == pytest.approx(stop)
    assert hb.excess == pytest.approx(0.1 + 0.1**2 / (2 * ESCAPE_YAW_ACCELERATION))
    _, hi = hb.limits(np.array([0.0, stop, hb.back_after()]))
    assert hi[0] == hi[1] == pytest.approx(1.0 + BAND + hb.excess)  # room to stop
    assert hi[2] == pytest.approx(1.0 + BAND)
    assert heading_band(1.0 + BAND + 0.1, 1.0, BAND, yaw_rate=-0.1).outward_rate == 0.0
    inside = heading_band(1.0 + BAND - 0.01, 1.0, BAND, yaw_rate=0.2)  # 0.4 rad to stop
    assert inside.excess == pytest.approx(0.4 - 0.01) and inside.start_offset > 0


def test_a_replan_of_a_vehicle_turning_out_of_the_band_is_planned(plan_at_3_1):
    """0.1 rad past the band's lower edge and still turning away at 0.1 rad/s (the
    eased bound without the stop made node 1 need 2 rad/s^2)."""
    p, k = plan_at_3_1, 10
    q, w = p.q[k].copy(), p.w[k].copy()
    q[5] = 3.1 - BAND - 0.1
    w[5] = -0.1  # level hull: the body yaw rate is the yaw's rate
    new = planner.replan(p, p.t[k], {"q": q.tolist(), "w": w.tolist()})
    esc = new.stats["heading_escape"]
    rate = -esc["outward_rate"]  # the yaw's rate: the body rate through B(q) (roll, pitch ~ 0)
    assert rate == pytest.approx(-0.1, rel=1e-3)
    lo, _ = heading_band(q[5], 3.1, BAND, yaw_rate=rate).limits(new.t - new.t[0])
    assert np.all(new.q[:, 5] >= lo - 1e-7)
    assert new.q[:, 5].min() < q[5]  # it did turn further out before coming back

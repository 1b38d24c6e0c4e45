"""Simulation in a true current that differs from the planned one: the plant's physics, the
seeded error, the Gauss-Markov disturbance, and the closed loop with known and blind plans."""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
from models.currents import CurrentProfile
from models.errors import InvalidRequestError
from planner.simulation import ClosedLoop, simulate
from planner.simulation.currents import GaussMarkov, TrueCurrent

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

LINE = {"name": "line", "params": {"length": 1.0, "duration": 6.0}}
CROSS = np.array([0.0, 0.3, 0.0])
TRACK_TOL_IDEAL = 2.5e-3  # [m or rad], max |q - q_ref| (as tests/test_simulate.py)


@pytest.fixture(scope="module")
def plans(paper_robot, paper_dyn):
    known = planner.plan(
        paper_robot,
        LINE,
        method="udmp-closed-form",
        dynamics=paper_dyn,
        environment={"current": CROSS.tolist()},
    )
    blind = planner.plan(paper_robot, LINE, method="udmp-closed-form", dynamics=paper_dyn)
    return known, blind


def test_a_body_left_alone_ends_up_drifting_with_the_water(paper_robot):
    """No thrust, no restoring: the plant in a current accelerates until it moves with the
    water (the relative velocity, not the absolute one, is damped)."""
    loop = ClosedLoop(
        paper_robot,
        thrusters="ideal",
        dt=0.01,
        control_dt=0.1,
        dynamics_options={"restoring": False},
    )
    plant = loop._current_parts().plant
    nd, p = paper_robot.n_dof, paper_robot.n_actuators
    x = np.concatenate([paper_robot.home_q, np.zeros(nd)])
    v_c = np.array([0.2, -0.3, 0.05])
    zeros, masks = np.zeros(p), np.ones((p, loop.n_sub))
    for _ in range(2000):  # 200 s, ten times the slowest relative-velocity time constant
        x = np.asarray(plant.period(x, zeros, masks, v_c)).ravel()
    v_ned = np.asarray(loop.plant_dyn.qdot(x[:nd], x[nd:]))[:3]
    np.testing.assert_allclose(v_ned, v_c, atol=2e-3)
    assert np.abs(x[nd + 3 : nd + 6]).max() < 1e-3  # not spinning
    # the still-water plant keeps it where it is
    y = np.concatenate([paper_robot.home_q, np.zeros(nd)])
    y = np.asarray(loop.functions["plant_period"](y, zeros, masks)).ravel()
    assert np.abs(y[nd : nd + 3]).max() < 1e-9


def test_gauss_markov_disturbance_has_its_variance_and_correlation_time():
    """The stationary first-order Gauss-Markov process: std ``sigma`` and autocorrelation
    ``exp(-lag / T)`` (checked at lag T over 400 correlation times)."""
    gm = GaussMarkov(std=0.05, time_constant=20.0)
    t = np.arange(0.0, 8000.0, 0.5)
    b = gm.sample(np.random.default_rng(0), t)
    assert np.all(b[:, 2] == 0.0)  # horizontal unless asked
    for j in (0, 1):
        assert np.std(b[:, j]) == pytest.approx(0.05, rel=0.1)
        lag = int(20.0 / 0.5)
        rho = np.corrcoef(b[:-lag, j], b[lag:, j])[0, 1]
        assert rho == pytest.approx(math.exp(-1.0), abs=0.08)
    assert abs(np.corrcoef(b[:, 0], b[:, 1])[0, 1]) < 0.1  # independent components


def test_current_error_is_seeded_and_within_its_bounds():
    errors = {"speed": 0.1, "direction_deg": 30.0}
    draws = []
    for seed in range(20):
        w = TrueCurrent.of_run(CROSS, error=errors, seed=seed)
        v = w.mean.values[0]
        speed = np.linalg.norm(v)
        angle = math.degrees(math.atan2(v[1], v[0])) - 90.0
        assert abs(speed - 0.3) <= 0.1 + 1e-12 and abs(angle) <= 30.0 + 1e-9
        assert w.settings["speed_error"] == pytest.approx(speed - 0.3)
        draws.append(v)
    again = TrueCurrent.of_run(CROSS, error=errors, seed=3).mean.values[0]
    np.testing.assert_array_equal(again, draws[3])
    assert np.ptp(np.array(draws)[:, 0]) > 0.05  # the seeds differ
    # on still water: a current of up to that speed in a drawn direction
    still = TrueCurrent.of_run(None, error={"speed": 0.2}, seed=1)
    assert 0.0 < np.linalg.norm(still.mean.values[0]) <= 0.2
    assert TrueCurrent.of_run(None) is None and TrueCurrent.of_run([0, 0, 0], [0, 0, 0]) is None
    with pytest.raises(InvalidRequestError) as info:
        TrueCurrent.of_run(CROSS, error={"speed": -1.0})
    assert info.value.field == "current_error.speed"
    with pytest.raises(InvalidRequestError) as info:
        TrueCurrent.of_run(CROSS, disturbance={"tau": 3.0})
    assert info.value.field == "current_disturbance.tau"


def test_a_plan_in_the_current_is_flown_in_it_as_well_as_in_still_water(paper_robot, plans):
    """Default: the true current is the planned one, which the controller knows: the
    tracking of the still-water case; the blind plan in the same water drifts off."""
    known, blind = plans
    ro_known = simulate(paper_robot, known, thrusters="ideal")
    assert np.abs(ro_known.q - ro_known.q_ref).max() < TRACK_TOL_IDEAL
    np.testing.assert_allclose(ro_known.current, np.tile(CROSS, (len(ro_known.t) - 1, 1)))
    assert ro_known.settings["current"]["planned"] == CROSS.tolist()
    # ballpark of the still-water plan flown in still water (measured: 1.03x)
    ro_still = simulate(paper_robot, blind, thrusters="ideal")
    assert ro_known.metrics["ee_error_rms"] < 1.5 * ro_still.metrics["ee_error_rms"]
    ro_blind = simulate(paper_robot, blind, thrusters="ideal", current=CROSS)
    assert np.abs(ro_blind.q - ro_blind.q_ref).max() > 5 * TRACK_TOL_IDEAL
    assert ro_blind.metrics["ee_error_rms"] > 10 * ro_known.metrics["ee_error_rms"]
    assert ro_blind.settings["current"]["planned"] == [0.0, 0.0, 0.0]


def test_error_and_disturbance_reach_the_plant_and_cost_tracking(paper_robot, plans):
    known, _ = plans
    loop = ClosedLoop(paper_robot, thrusters="ideal", seed=4)
    exact = loop.run(known)
    off = loop.run(
        known,
        current_error={"speed": 0.15, "direction_deg": 40.0},
        current_disturbance={"std": 0.05, "time_constant": 10.0},
    )
    assert not np.allclose(off.current, exact.current)
    assert off.metrics["ee_error_rms"] > exact.metrics["ee_error_rms"]
    again = loop.run(
        known,
        current_error={"speed": 0.15, "direction_deg": 40.0},
        current_disturbance={"std": 0.05, "time_constant": 10.0},
    )
    np.testing.assert_array_equal(again.q, off.q)  # seeded: the same run
    # a piecewise-linear true current
    ramp = CurrentProfile.of([0.0, 6.0], [[0.0, 0.0, 0.0], CROSS])
    ro = loop.run(known, current=ramp)
    np.testing.assert_allclose(ro.current[[0, -1], 1], [0.0, 0.3 * (ro.t[-2] / 6.0)])


def test_thrust_budget_metrics(paper_robot, plans):
    known, _ = plans
    ro = simulate(paper_robot, known, thrusters="ideal")
    lim = np.asarray(paper_robot.actuator_limits)[: paper_robot.n_thrusters]
    F = ro.F_cmd[:, : paper_robot.n_thrusters]
    share = np.where(F >= 0, F / lim[:, 1], F / lim[:, 0]).max(axis=1)
    assert ro.metrics["thrust_use_mean"] == pytest.approx(share.mean(), rel=1e-12)
    assert 0.0 < ro.metrics["thrust_use_mean"] < 1.0
    assert ro.metrics["time_in_reserve"] == pytest.approx(np.sum(share > 0.9) * 0.01)


def test_the_runs_disturbance_is_seeded_with_the_documented_defaults():
    """``TrueCurrent.series``: one seed, one path (other seeds differ); the default process
    (0.05 m/s, 60 s) has that stationary std and ``exp(-1)`` autocorrelation at 60 s lag,
    about the mean current (its error drawn from the same seed)."""
    t = np.arange(0.0, 24000.0, 1.0)  # 400 correlation times
    run = lambda seed: TrueCurrent.of_run(  # noqa: E731
        CROSS, error={"speed": 0.05, "direction_deg": 10.0}, disturbance={}, seed=seed
    )
    a, b, other = run(7), run(7), run(8)
    assert a.disturbance == GaussMarkov(std=0.05, time_constant=60.0)
    va = a.series(t)
    np.testing.assert_array_equal(va, b.series(t))
    assert not np.allclose(va, other.series(t))
    d = va - a.mean.values[0]
    assert np.all(d[:, 2] == 0.0)
    for j in (0, 1):
        assert np.std(d[:, j]) == pytest.approx(0.05, rel=0.1)
        assert np.mean(d[:, j]) == pytest.approx(0.0, abs=0.01)
        rho = np.corrcoef(d[:-60, j], d[60:, j])[0, 1]
        assert rho == pytest.approx(math.exp(-1.0), abs=0.08)

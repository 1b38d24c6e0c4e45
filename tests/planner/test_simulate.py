"""Closed-loop simulation: tracking, energy conservation, faults, bounds, seeds."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError, UnknownNameError
from planner.simulation import ClosedLoop, simulate

# Measured figures (paper-uvms, 1 m line in 6 s, udmp-closed-form, dt 2 ms, 100 Hz):
# ideal thrusters: max |q - q_ref| 1.1 mm, ee error vs the plan's own ee 0.5 mm rms;
# Healey thrusters: 8 mm (the ~0.1 s thruster lag). Energy drift (no drag, no restoring,
# no thrust, 5 s): ~1e-11 relative.
TRACK_TOL_IDEAL = 2.5e-3  # [m or rad], max |q - q_ref|
TRACK_TOL_HEALEY = 1.5e-2  # [m or rad]
ENERGY_DRIFT = 1e-8  # relative


@pytest.fixture(scope="module")
def line_plan(paper_robot):
    task = {"name": "line", "params": {"length": 1.0, "duration": 6.0}}
    return planner.plan(paper_robot, task, method="udmp-closed-form")


@pytest.fixture(scope="module")
def faulted_plan(paper_robot):
    task = {"name": "square", "params": {"ramp": True}}
    return planner.plan(paper_robot, task, method="udmp-closed-form", faults=[(0, 6.0), (4, 6.0)])


def test_plan_is_feasible(line_plan):
    assert line_plan.metrics["thrust_peak_ratio_max"] < 1.0


@pytest.mark.slow
def test_tracks_feasible_plan_ideal_thrusters(paper_robot, line_plan):
    ro = simulate(paper_robot, line_plan, thrusters="ideal")
    err = np.abs(ro.q - ro.q_ref).max()
    assert err < TRACK_TOL_IDEAL
    ee_plan = np.column_stack([np.interp(ro.t, line_plan.t, line_plan.ee[:, j]) for j in range(3)])
    assert np.sqrt(np.mean(np.sum((ro.ee - ee_plan) ** 2, axis=1))) < 1e-3
    assert ro.metrics["time_at_saturation_total"] == 0.0


@pytest.mark.slow
def test_tracks_feasible_plan_healey(paper_robot, line_plan):
    ro = simulate(paper_robot, line_plan, thrusters="healey")
    assert np.abs(ro.q - ro.q_ref).max() < TRACK_TOL_HEALEY
    assert ro.metrics["ee_error_rms"] < 1e-2
    # Healey outputs present and physical: current and voltage finite, power positive on
    # average, energy = integral of power.
    assert np.all(np.isfinite(ro.motor_current)) and np.all(np.isfinite(ro.motor_voltage))
    assert ro.metrics["energy"] > 0
    assert ro.energy[-1] == pytest.approx(ro.metrics["energy"], rel=1e-12)


def test_energy_conserved_without_drag_restoring_thrust(paper_robot):
    loop = ClosedLoop(
        paper_robot,
        thrusters="ideal",
        dynamics_options={"drag": False, "restoring": False},
    )
    f = loop.functions["plant_period"]
    dyn = loop.plant_dyn
    rng = np.random.default_rng(3)
    nd, p = paper_robot.n_dof, paper_robot.n_actuators
    q = np.array(paper_robot.home_q) + np.concatenate([np.zeros(6), rng.uniform(-0.3, 0.3, 3)])
    w = rng.normal(scale=0.3, size=nd)
    x = np.concatenate([q, w])
    T0 = float(dyn.kinetic_energy(q, w))
    zeros, masks = np.zeros(p), np.ones((p, loop.n_sub))
    for _ in range(500):  # 5 s
        x = np.asarray(f(x, zeros, masks)).ravel()
    T1 = float(dyn.kinetic_energy(x[:nd], x[nd:]))
    assert T0 > 1.0
    assert abs(T1 - T0) / T0 < ENERGY_DRIFT
    # something moved: not a trivially frozen state
    assert np.linalg.norm(x[:nd] - q) > 0.1


@pytest.mark.slow
def test_failed_actuator_delivers_zero(paper_robot, faulted_plan):
    # 6.0 s from the plan, plus one fault time off the control grid.
    faults = [(0, 6.0), (4, 6.0), (7, 6.503)]
    ro = simulate(paper_robot, faulted_plan, faults=faults, duration=7.5)
    t = ro.t[:-1]
    for idx, tf in faults:
        after = t >= tf + ro.settings["control_dt"]
        assert after.any()
        assert np.all(ro.F_delivered[after, idx] == 0.0)
        assert np.all(ro.F_cmd[t >= tf, idx] == 0.0)
        before = t < tf - 0.5
        assert np.abs(ro.F_delivered[before, idx]).max() > 1.0  # it was working before
    assert ro.metrics["failed_delivered_max"] == 0.0


@pytest.mark.slow
def test_allocation_inside_bounds(paper_robot, faulted_plan):
    ro = simulate(paper_robot, faulted_plan, duration=8.0, noise="paper", model_error=0.1)
    lim = paper_robot.actuator_limits
    assert np.all(ro.F_cmd >= lim[:, 0]) and np.all(ro.F_cmd <= lim[:, 1])
    assert ro.metrics["command_outside_bounds"] == 0.0
    # this plan exceeds the limits, so the allocation does saturate
    assert ro.metrics["time_at_saturation_total"] > 0.0


# Delivered Healey thrust against the physical (actuator) limits on the faulted square
# (udmp-closed-form, plan peak 6 x limit, noise, 10 % model error), whole 12.5 s: before
# the drive limited its speed, peak delivered / limit 1.066 (T2, the vehicle moving
# against its thrust); with the limit 1.0002 (the speed limiter's 5 ms lag while the
# inflow changes; 1.0011 on square-case1, the vehicle accelerating at 1.07 m/s^2
# against T4).
DELIVERED_OVER_LIMIT = 1e-3  # relative


@pytest.mark.slow
def test_delivered_thrust_never_beyond_limits(paper_robot, faulted_plan):
    ro = simulate(paper_robot, faulted_plan, noise="paper", model_error=0.1)
    lo, hi = paper_robot.actuator_limits[:, 0], paper_robot.actuator_limits[:, 1]
    tol = DELIVERED_OVER_LIMIT
    assert np.all(ro.F_delivered <= hi * (1 + tol)) and np.all(ro.F_delivered >= lo * (1 + tol))
    assert ro.metrics["thrust_peak_ratio_max"] <= 1 + tol
    assert ro.metrics["delivered_at_limit_time_total"] > 0.5  # T2-T4 sit at their limits


def test_delivered_at_limit_counted_per_actuator():
    """A known pattern: actuator A at +limit on 0.2-0.5 s and at -limit (within 1 %) on
    0.8-0.9 s; B at 98 % (not counted), then failed while its force is at the limit."""
    from planner.simulation.rollout import metrics_of

    K, dt = 100, 0.01
    t = np.arange(K + 1) * dt
    F = np.zeros((K, 2))
    F[20:50, 0], F[80:90, 0] = 100.0, -199.0  # limits A: [-200, 100]
    F[:, 1] = 49.0  # limits B: [-50, 50]: 98 %
    mask = np.ones((K, 2))
    F[60:, 1], mask[60:, 1] = 50.0, 0.0  # at the limit only after its fault
    z = np.zeros((K + 1, 3))
    fields = dict(
        t=t,
        ee=z,
        ee_ref=z,
        power=np.zeros((K, 2)),
        motor_current=np.zeros((K, 2)),
        F_cmd=F,
        F_delivered=F,
        mask=mask,
        drag=np.zeros((K, 6)),
        w=np.zeros((K + 1, 6)),
        w_dot=np.zeros((K, 6)),
        actuator_names=("A", "B"),
        actuator_limits=np.array([[-200.0, 100.0], [-50.0, 50.0]]),
    )
    m = metrics_of(fields)
    assert m["delivered_at_limit_time"] == pytest.approx({"A": 0.4, "B": 0.0})
    assert m["delivered_at_limit_count"] == {"A": 2, "B": 0}
    assert m["delivered_at_limit_time_total"] == pytest.approx(0.4)
    assert m["delivered_at_limit_count_total"] == 2


@pytest.mark.slow
def test_seed_reproducible(paper_robot, line_plan):
    kw = dict(noise="paper", model_error=0.1, duration=2.0)
    a = simulate(paper_robot, line_plan, seed=0, **kw)
    b = simulate(paper_robot, line_plan, seed=0, **kw)
    c = simulate(paper_robot, line_plan, seed=1, **kw)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.F_cmd, b.F_cmd)
    assert not np.array_equal(a.q, c.q)
    assert np.abs(a.q - c.q).max() > 1e-5


def test_model_error_changes_plant(paper_robot):
    loop = ClosedLoop(paper_robot, model_error=0.1, seed=2)
    v0, v1 = paper_robot.vehicle, loop.plant_robot.vehicle
    k = v1.mass / v0.mass
    assert 0.9 <= k <= 1.1 and k != 1.0
    assert v1.volume / v0.volume == pytest.approx(k)  # trim kept
    assert 0.9 <= v1.linear_damping[0, 0] / v0.linear_damping[0, 0] <= 1.1


def test_bad_arguments(paper_robot, line_plan):
    with pytest.raises(UnknownNameError):
        simulate(paper_robot, line_plan, thrusters="magic")
    with pytest.raises(InvalidRequestError):
        simulate(paper_robot, line_plan, noise={"colour": (0, 1)})
    with pytest.raises(InvalidRequestError):
        simulate(paper_robot, line_plan, model_error=2.0)
    with pytest.raises(InvalidRequestError):
        simulate(paper_robot, line_plan, dt=0.003, control_dt=0.01)


# ---------------------------------------------------------------- saturation controller
# Measured (paper-uvms, dt 2 ms, 100 Hz, ideal thrusters, default gains: triple poles at
# 1.5 / 3 / 6 rad/s, k_sat = 1):
# * feasible 1 m line in 6 s: max |q - q_ref| 0.68 mm (computed torque: 1.09 mm), ee error
#   vs the plan's ee ~0.7 mm rms, jerk demand met to 1e-13, no saturation.
# * demanding line (pseudoinverse plan, 1 m in 3 s, plan peak 1.89 x limit), 4 s: the
#   computed-torque demand through the unbounded pseudoinverse exceeds T1/T2's 400 N by
#   465 N for 0.73 s (the QP then sits on the bound for 0.73 s); the saturation law's
#   commands stay inside, at the bound (clip margin) for 0.41 s, identical with k_sat = 0:
#   on this plan only T1/T2 can push surge, so the weights have nothing to redistribute.
#   Its tracking is worse: max |q - q_ref| 90 mm vs 39 mm.
# * faulted square (plan peak 6 x limit), 8 s: time at saturation 2.31 s without the
#   weights (k_sat = 0), 2.14 s with k_sat = 1 (-7 %); computed torque + QP 2.73 s.
TRACK_TOL_SAT_IDEAL = 1.5e-3  # [m or rad], max |q - q_ref|


@pytest.fixture(scope="module")
def demanding_line_plan(paper_robot):
    task = {"name": "line", "params": {"length": 1.0, "duration": 3.0}}
    return planner.plan(paper_robot, task, method="pseudoinverse")


def test_saturation_terms_match_finite_differences(paper_robot):
    from models.dynamics import Dynamics
    from planner.simulation.saturation import build_saturation_terms

    dyn = Dynamics(paper_robot)
    E = np.asarray(paper_robot.allocation_matrix)
    f = build_saturation_terms(dyn, E)
    rng = np.random.default_rng(5)
    nd, p = paper_robot.n_dof, paper_robot.n_actuators
    q = np.array(paper_robot.home_q) + 0.1 * rng.normal(size=nd)
    w = 0.2 * rng.normal(size=nd)
    F = 20.0 * rng.normal(size=p)
    eta, _, gam, qdot = (np.asarray(o) for o in f(q, w, F))
    M, B = dyn.mass_matrix(q), dyn.velocity_transform(q)
    assert np.allclose(eta, B @ np.linalg.solve(M, E), atol=1e-12)  # eta = B M^-1 E
    w_dot = np.ravel(dyn.forward_dynamics(q, w, E @ F))

    def qdd(s):  # q'' along the motion with F held
        e, la, _, _ = f(q + s * qdot.ravel(), w + s * w_dot, F)
        return np.asarray(e) @ F + np.asarray(la).ravel()

    h = 1e-6
    gam_fd = (qdd(h) - qdd(-h)) / (2 * h)
    assert np.abs(gam.ravel()).max() > 1.0  # not trivially zero
    assert np.allclose(gam.ravel(), gam_fd, atol=1e-6)


@pytest.mark.slow
def test_saturation_tracks_feasible_plan_ideal_thrusters(paper_robot, line_plan):
    ro = simulate(paper_robot, line_plan, thrusters="ideal", controller="saturation")
    assert ro.settings["controller"] == "saturation"
    err = np.abs(ro.q - ro.q_ref).max()
    assert err < TRACK_TOL_SAT_IDEAL
    ee_plan = np.column_stack([np.interp(ro.t, line_plan.t, line_plan.ee[:, j]) for j in range(3)])
    assert np.sqrt(np.mean(np.sum((ro.ee - ee_plan) ** 2, axis=1))) < 1.5e-3
    m = ro.metrics
    assert m["time_at_saturation_total"] == 0.0 and m["saturation_clip_time"] == 0.0
    assert m["jerk_unmet_max"] < 1e-8  # q''' = v: eta has full row rank
    assert m["command_outside_bounds"] == 0.0


@pytest.mark.timing
@pytest.mark.parametrize("controller", ["computed-torque", "saturation"])
def test_a_rollout_runs_faster_than_real_time(paper_robot, line_plan, controller):
    # measured 0.07-0.13 of real time on a quiet 2-core machine; 1.0 leaves room for load
    ro = simulate(paper_robot, line_plan, thrusters="ideal", controller=controller)
    assert ro.metrics["wall_time_ratio"] < 1.0


@pytest.mark.slow
def test_saturation_stays_inside_limits_on_demanding_plan(paper_robot, demanding_line_plan):
    from problems.allocation.closed_form import allocate_closed_form

    assert demanding_line_plan.metrics["thrust_peak_ratio_max"] > 1.5
    lim = np.asarray(paper_robot.actuator_limits)
    E = np.asarray(paper_robot.allocation_matrix)
    kw = dict(thrusters="ideal", duration=4.0)
    ct = simulate(paper_robot, demanding_line_plan, **kw)
    sat = simulate(paper_robot, demanding_line_plan, controller="saturation", **kw)
    # computed torque + plain pseudoinverse allocation (+ clipping) would exceed the limits
    F_pinv, _ = allocate_closed_form(E, ct.tau_cmd)
    assert np.max(F_pinv - lim[:, 1]) > 100.0
    # the saturation law's commands stay inside
    assert np.all(sat.F_cmd >= lim[:, 0]) and np.all(sat.F_cmd <= lim[:, 1])
    assert sat.metrics["command_outside_bounds"] == 0.0
    # it spends less time at the bound than computed torque + QP (0.41 s vs 0.73 s) ...
    t_ct = ct.metrics["time_at_saturation_total"]
    t_sat = sat.metrics["time_at_saturation_total"]
    assert 0.0 < t_sat < 0.8 * t_ct
    # ... but tracks worse on this plan (90 mm vs 39 mm): it is not a free lunch
    assert np.abs(sat.q - sat.q_ref).max() > np.abs(ct.q - ct.q_ref).max()


@pytest.mark.slow
def test_saturation_weights_reduce_time_at_saturation(paper_robot, faulted_plan):
    kw = dict(thrusters="ideal", duration=8.0, controller="saturation")
    off = simulate(paper_robot, faulted_plan, gains={"k_sat": 0.0}, **kw)
    on = simulate(paper_robot, faulted_plan, **kw)
    assert off.metrics["saturation_weight_max"] == 1.0
    assert on.metrics["saturation_weight_max"] > 100.0
    t_off = off.metrics["time_at_saturation_total"]
    t_on = on.metrics["time_at_saturation_total"]
    assert t_off > 1.0
    assert t_on < 0.97 * t_off  # measured 2.14 s vs 2.31 s
    for ro in (off, on):
        assert ro.metrics["command_outside_bounds"] == 0.0


@pytest.mark.slow
def test_saturation_failed_actuators_get_zero_command(paper_robot, faulted_plan):
    faults = [(0, 6.0), (4, 6.0), (7, 6.503)]
    ro = simulate(paper_robot, faulted_plan, faults=faults, duration=7.5, controller="saturation")
    t = ro.t[:-1]
    for idx, tf in faults:
        assert np.all(ro.F_cmd[t >= tf, idx] == 0.0)
        after = t >= tf + ro.settings["control_dt"]
        assert after.any()
        assert np.all(ro.F_delivered[after, idx] == 0.0)
        assert np.abs(ro.F_cmd[t < tf - 0.5, idx]).max() > 1.0  # it was working before
    assert ro.metrics["failed_delivered_max"] == 0.0
    assert np.all(np.isfinite(ro.q))


def test_unknown_controller_lists_both(paper_robot, line_plan):
    with pytest.raises(UnknownNameError) as exc:
        simulate(paper_robot, line_plan, controller="magic")
    msg = str(exc.value)
    assert "magic" in msg and "computed-torque" in msg and "saturation" in msg
    assert exc.value.field == "controller"


def test_saturation_gains_validated(paper_robot, line_plan):
    with pytest.raises(InvalidRequestError, match="Hurwitz"):
        simulate(
            paper_robot,
            line_plan,
            controller="saturation",
            gains={"k_1": 1.0, "k_2": 1.0, "k_3": 2.0},  # k_1 k_2 < k_3: unstable
            duration=0.1,
        )
    with pytest.raises(InvalidRequestError, match="k_p"):
        simulate(paper_robot, line_plan, controller="saturation", gains={"k_p": 1.0})
    from planner.simulation import default_gains

    d = default_gains(paper_robot, "saturation")
    roots = np.roots([1.0, d["k_1"][0], d["k_2"][0], d["k_3"][0]])
    assert np.allclose(roots, -1.5, atol=1e-4)  # triple pole at -omega_n


@pytest.mark.slow
def test_cli_simulate_saturation(paper_robot, line_plan, tmp_path, capsys):
    import json

    from planner.cli import main

    path = tmp_path / "line.npz"
    line_plan.save(str(path))
    out = tmp_path / "m.json"
    rc = main(
        [
            "simulate",
            str(path),
            "--controller",
            "saturation",
            "--thrusters",
            "ideal",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["settings"]["controller"] == "saturation"
    assert doc["metrics"]["ee_error_max"] < 5e-3
    with pytest.raises(SystemExit):  # argparse rejects a controller not in the choices
        main(["simulate", str(path), "--controller", "magic"])


def test_plan_of_another_robot_is_refused():
    import models
    import planner as pl
    from models.errors import InvalidRequestError

    plan = pl.plan(
        "paper-uvms",
        {"name": "line", "params": {"length": 1.0, "duration": 4.0}},
        method="pseudoinverse",
    )
    with pytest.raises(InvalidRequestError, match="cannot be flown"):
        pl.simulate(models.load_robot("odin"), plan)
    with pytest.raises(InvalidRequestError, match="seed"):
        pl.simulate(models.load_robot("paper-uvms"), plan, seed="x")

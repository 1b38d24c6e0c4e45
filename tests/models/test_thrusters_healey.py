"""Tests of models.thrusters.healey: the Healey model (paper eqs. 44-49) and its Functions."""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np
import pytest
from thruster_helpers import (
    PRESETS,
    TOL,
    blade_reference,
    max_stable_dt,
    reference_speed_closed_form,
    rise_time,
)

from models.errors import InvalidRequestError, RobotDescriptionError
from models.thrusters import FirstOrderThruster, HealeyThruster, IdealThruster, ThrusterParams


# ---------------------------------------------------------------------------------------
# Eq. 44 and the blade model
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PRESETS)
def test_reference_speed_eq44_closed_form(name):
    p = ThrusterParams.preset(name)
    m = HealeyThruster(p, 1)
    F = np.concatenate([-np.geomspace(1e-2, 1.0, 20), np.geomspace(1e-2, 1.0, 20)])
    F = F * p.max_thrust
    exact = reference_speed_closed_form(p, F)
    got = m.reference_speed(F[:, None])[:, 0]
    bound = p.eps_F**2 / (4 * F**2) + 1e-14  # smoothing error (module doc)
    assert np.all(np.abs(got / exact - 1.0) <= bound)
    # the CasADi Function is the same expression
    fn = m.functions["healey_reference_speed"]
    assert float(fn(F[-1])) == pytest.approx(got[-1], rel=1e-15)
    assert float(fn(0.0)) == 0.0
    # Tecnadyne: sqrt(580 / (580 / 160^2)) = 160 rad/s exactly
    assert m.reference_speed(p.max_thrust)[()] == pytest.approx(p.max_speed, rel=1e-8)


@pytest.mark.parametrize("name", PRESETS)
def test_blade_model_matches_atan2_form_in_all_quadrants(name):
    p = ThrusterParams.preset(name)
    rng = np.random.default_rng(7)
    n = 64
    m = HealeyThruster(p, n)
    Omega = rng.uniform(-1.2, 1.2, n) * p.max_speed
    u = rng.uniform(-3.0, 3.0, n)
    T_ref, Q_ref, V = blade_reference(p, Omega, u)
    V_s = np.sqrt(V**2 + p.eps_v**2)
    out = m.evaluate(Omega, np.zeros(n), u)
    # the polynomial (double-angle) form equals the atan2 form, with V -> V_s
    np.testing.assert_allclose(out.thrust, T_ref * V / V_s, rtol=1e-10, atol=1e-10)
    # Omega_dot = (K_t i - K_f Omega - Q) / I, with the implementation's current
    Q_impl = p.torque_constant * out.current - p.friction * Omega - p.inertia * out.omega_dot
    np.testing.assert_allclose(Q_impl, Q_ref * V / V_s, rtol=1e-9, atol=1e-9)


def test_inflow_effects_are_physical():
    p = ThrusterParams.preset("tecnadyne-2010")
    m = HealeyThruster(p, 5)
    u = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    out = m.evaluate(np.full(5, 0.5 * p.max_speed), np.zeros(5), u)
    assert np.all(np.diff(out.thrust) < 0.0)  # advance (u > 0) lowers thrust
    # a stopped propeller in a stream: pure drag, T = -1/2 rho A C_D (1 + cos 2 gamma) u|u|
    stopped = m.evaluate(np.zeros(5), np.zeros(5), u)
    k = 0.5 * p.rho * p.duct_area * p.C_D * (1 + math.cos(2 * p.pitch))
    V_s = np.sqrt(u**2 + p.eps_v**2)
    np.testing.assert_allclose(stopped.thrust, -k * u**3 / V_s, rtol=1e-12, atol=1e-12)
    # steady state with inflow: Newton still converges; advance lowers the delivered thrust
    F = np.full(5, 0.5 * p.max_thrust)
    ss = m.steady_state(F, np.array([-3.0, -1.0, 0.0, 1.0, 3.0]))
    assert ss.iterations <= 6 and ss.residual < 1e-6
    assert np.all(np.diff(ss.thrust) < 0.0)


# ---------------------------------------------------------------------------------------
# Steady state (the "thruster model steady state")
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PRESETS)
def test_steady_state_thrust_equals_command(name):
    p = ThrusterParams.preset(name)
    F = np.concatenate(
        [np.linspace(-1.0, 1.0, 81), np.geomspace(1e-6, 1e-2, 9), -np.geomspace(1e-6, 1e-2, 9)]
    )
    F = F * p.max_thrust
    m = HealeyThruster(p, F.size)
    ss = m.steady_state(F)
    assert ss.residual < 1e-6 * p.max_speed / p.time_constant
    assert ss.iterations <= 5
    err = np.abs(ss.thrust_error)
    assert err.max() <= TOL["steady_abs"] * p.max_thrust
    big = np.abs(F) >= 0.01 * p.max_thrust
    assert np.max(err[big] / np.abs(F[big])) <= TOL["steady_rel"]
    # and the speed is the reference speed of eq. 44
    np.testing.assert_allclose(ss.omega[big], ss.reference_speed[big], rtol=TOL["steady_rel"])


@pytest.mark.parametrize("name", PRESETS)
def test_steady_state_without_friction_feedforward_matches_prediction(name):
    """Paper's eq. 45 (sign fixed) without K_f Omega_r: speed low by the predicted amount."""
    p0 = ThrusterParams.preset(name)
    kwargs = {f: getattr(p0, f) for f in p0.__dataclass_fields__ if f != "notes"}
    p = ThrusterParams(**{**kwargs, "friction_feedforward": False})
    F = np.array([0.1, 0.5, 1.0]) * p.max_thrust
    ss = HealeyThruster(p, 3).steady_state(F)
    Om = reference_speed_closed_form(p, F)
    dOm = -p.friction * Om / (p.feedback_gain + p.friction + 2 * p.alpha1 * p.alpha2 * Om)
    predicted = 2 * dOm / Om  # relative thrust error, first order
    got = ss.thrust_error / F
    np.testing.assert_allclose(got, predicted, rtol=0.1)
    assert np.all(got < -1e-3)  # a visible error (0.2-1.4 %) that the feed-forward removes


@pytest.mark.parametrize("name", PRESETS)
def test_power_positive_and_sign_symmetry(name):
    p = ThrusterParams.preset(name)
    F = np.linspace(0.01, 1.0, 12) * p.max_thrust
    m = HealeyThruster(p, F.size)
    pos, neg = m.steady_state(F), m.steady_state(-F)
    assert np.all(pos.power > 0.0) and np.all(neg.power > 0.0)
    np.testing.assert_allclose(neg.thrust, -pos.thrust, rtol=1e-10)
    np.testing.assert_allclose(neg.power, pos.power, rtol=1e-10)
    # rated point: electrical power as the closed form (V i at Omega_max)
    top = HealeyThruster(p, 1).steady_state(p.max_thrust)
    assert top.power[0] == pytest.approx(p.steady_power(p.max_thrust), rel=1e-3)
    # the whole right-hand side is odd: f(-Omega, -F) = -f(Omega, F) at u = 0
    rng = np.random.default_rng(3)
    Om = rng.uniform(-1.3, 1.3, F.size) * p.max_speed
    Fc = rng.uniform(-1.2, 1.2, F.size) * p.max_thrust
    a, b = m.evaluate(Om, Fc), m.evaluate(-Om, -Fc)
    np.testing.assert_array_equal(a.thrust, -b.thrust)
    scale = p.max_speed / p.time_constant  # [rad/s^2]
    np.testing.assert_allclose(a.omega_dot, -b.omega_dot, rtol=1e-14, atol=1e-12 * scale)
    np.testing.assert_allclose(a.power, b.power, rtol=1e-14)


def test_drive_limits_bound_current_and_voltage():
    p = ThrusterParams.preset("tecnadyne-2010")
    F = np.array([1.5, -1.5, 3.0]) * p.max_thrust
    ss = HealeyThruster(p, 3).steady_state(F)
    assert np.all(np.abs(ss.current) <= p.max_current * (1 + 1e-3))
    assert np.all(np.abs(ss.voltage) <= p.max_voltage * (1 + 1e-3))
    # saturates near 1.2 x max thrust (voltage limit binds first for the presets)
    assert np.all(
        (np.abs(ss.thrust) > 1.15 * p.max_thrust) & (np.abs(ss.thrust) < 1.25 * p.max_thrust)
    )


# ---------------------------------------------------------------------------------------
# Speed limit (ThrusterParams.thrust_limits): delivered thrust never beyond the limits
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PRESETS)
@pytest.mark.slow
def test_speed_limit_keeps_delivered_thrust_inside_limits(name):
    p0 = ThrusterParams.preset(name)
    lo, hi = -0.7 * p0.max_thrust, 0.4 * p0.max_thrust  # asymmetric, inside the rating
    p = dataclasses.replace(p0, thrust_limits=(lo, hi))
    commands = np.concatenate([np.linspace(-1.5, 1.5, 13) * p0.max_thrust, [lo, hi]])
    F, U = (a.ravel() for a in np.meshgrid(commands, np.linspace(-1.0, 1.0, 9)))
    ss = HealeyThruster(p, F.size).steady_state(F, U)
    T, _, V = blade_reference(p, ss.omega, U)  # thrust at that speed, the atan2 form,
    T = T * V / np.sqrt(V**2 + p.eps_v**2)  # with the model's smoothing of 1 / V
    assert T.max() <= hi * (1 + TOL["limit_over"])
    assert T.min() >= lo * (1 + TOL["limit_over"])
    # a command beyond the limit against the inflow reaches the limit (not conservative)
    up, down = (F >= hi) & (U <= 0.0), (F <= lo) & (U >= 0.0)
    np.testing.assert_allclose(T[up], hi, rtol=TOL["limit_reach"])
    np.testing.assert_allclose(T[down], lo, rtol=TOL["limit_reach"])
    # without the limit, a command at the limit against the inflow overshoots it (the
    # inflow gives more thrust at the same speed)
    free = HealeyThruster(p0, F.size).steady_state(F, U)
    assert np.all(free.thrust[(F == hi) & (U == -1.0)] > 1.03 * hi)
    assert np.all(free.thrust[(F == lo) & (U == 1.0)] < 1.03 * lo)
    # the simulator's RK4 step (2 ms) stays well inside the stability limit
    assert max_stable_dt(HealeyThruster(p, 1)) > 0.01
    # well inside the limits, nothing changes
    inside = (F > 0.5 * lo) & (F < 0.5 * hi)
    np.testing.assert_allclose(
        ss.thrust[inside], free.thrust[inside], rtol=TOL["limit_inside"], atol=1e-9 * hi
    )


def test_thrust_limits_validated():
    p0 = ThrusterParams.preset("tecnadyne-2010")
    for bad in ((10.0, 400.0), (-400.0, -10.0), (0.0, 0.0), (-1.0, float("nan")), (1.0,)):
        with pytest.raises(RobotDescriptionError, match="thrust_limits"):
            dataclasses.replace(p0, thrust_limits=bad)
    assert dataclasses.replace(p0, thrust_limits=(0.0, 400.0)).thrust_limits == (0.0, 400.0)


# ---------------------------------------------------------------------------------------
# Dynamics: rise time, RK4, energy
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PRESETS)
def test_step_rise_time_realistic(name):
    p = ThrusterParams.preset(name)
    fractions = np.array([0.01, 0.1, 0.5, 1.0])
    m = HealeyThruster(p, fractions.size)
    t63 = rise_time(m, fractions * p.max_thrust, dt=1e-3)
    lo, hi = TOL["rise_band"]
    assert np.all((t63 > lo) & (t63 < hi)), t63
    # small commands are slower (feedback only) than large ones (torque feed-forward)
    assert t63[0] > t63[2]
    # the first-order equivalent uses the full-step rise time
    assert p.time_constant == pytest.approx(t63[-1], rel=TOL["time_constant_rel"])
    # reverse steps are mirror images
    assert rise_time(m, -fractions * p.max_thrust, dt=1e-3) == pytest.approx(t63, rel=1e-9)


def test_rk4_step_is_fourth_order():
    p = ThrusterParams.preset("tecnadyne-2010")
    m = HealeyThruster(p, 1)
    cases = [  # (start thrust, commanded thrust, coarsest dt): unsaturated, and full step
        (0.1, 0.3, 0.01),
        (0.0, 1.0, 0.002),
    ]
    for F0, F1, dt0 in cases:
        x0 = m.initial_state(F0 * p.max_thrust)
        finals = []
        for dt in dt0 / 2.0 ** np.arange(4):
            N = round(0.2 / dt)
            x, _, _ = m.simulate(np.full((N, 1), F1 * p.max_thrust), dt, x0=x0)
            finals.append(x[-1, 0])
        d = np.diff(finals)
        ratios = d[:-1] / d[1:]
        lo, hi = TOL["rk4_ratio"]
        assert np.all((ratios > lo) & (ratios < hi)), ratios
    # the numpy step and the Function agree; one step from rest moves toward the command
    x1 = m.step(0.0, 0.5 * p.max_thrust, 0.01)
    assert x1[0] == float(m.step_function(0.0, 0.5 * p.max_thrust, 0.0, 0.01))
    assert 0.0 < x1[0] < m.reference_speed(0.5 * p.max_thrust)
    assert max_stable_dt(m) > 0.02  # documented RK4 limit for the simulator's step


@pytest.mark.parametrize("name", PRESETS)
def test_energy_zero_at_zero_command_and_balance(name):
    p = ThrusterParams.preset(name)
    m = HealeyThruster(p, 1)
    dt = 5e-4
    N = 2000  # 1 s
    assert m.energy(np.zeros((N, 1)), dt) == 0.0
    x, _, _ = m.simulate(np.zeros((N, 1)), dt)
    assert np.all(x == 0.0)
    # a step, a reversal and a stop: electrical energy in = copper + friction losses
    # + shaft work on the water + final kinetic energy (K_t = K_emf in SI)
    F = np.concatenate([np.full(N, 0.6), np.full(N, -0.4), np.zeros(N)])[:, None] * p.max_thrust
    x, _, _ = m.simulate(F, dt)
    Om = x[:-1, 0]
    o = m.evaluate(Om[:, None], F)  # (N, 1) along the trajectory
    o_cur, o_pow = o.current[:, 0], o.power[:, 0]
    _, Q, _ = blade_reference(p, Om, np.zeros_like(Om))
    V = np.abs(0.7 * p.radius * Om)
    Q = Q * V / np.sqrt(V**2 + p.eps_v**2)
    loss = o_cur**2 * p.resistance + p.friction * Om**2 + Q * Om
    e_in = np.trapezoid(o_pow, dx=dt)
    e_out = np.trapezoid(loss, dx=dt) + 0.5 * p.inertia * (Om[-1] ** 2 - Om[0] ** 2)
    print(f"{name}: energy in {e_in:.6g} J, losses + kinetic {e_out:.6g} J")
    assert e_in == pytest.approx(e_out, rel=TOL["energy_rel"])
    assert math.isfinite(e_in) and e_in > 0.0


def test_per_thruster_parameters():
    tec, odin = (ThrusterParams.preset(n) for n in ("tecnadyne-2010", "odin-27n"))
    mixed = HealeyThruster([tec, odin], 2)
    F = np.array([300.0, 10.0])
    ss = mixed.steady_state(F)
    assert ss.omega[0] == pytest.approx(HealeyThruster(tec).steady_state(300.0).omega[0])
    assert ss.omega[1] == pytest.approx(HealeyThruster(odin).steady_state(10.0).omega[0])
    with pytest.raises(InvalidRequestError):
        HealeyThruster([tec], 2)


# ---------------------------------------------------------------------------------------
# CasADi Functions: names, shapes, smoothness, speed
# ---------------------------------------------------------------------------------------
def test_functions_named_and_shaped():
    n = 3
    h = HealeyThruster("tecnadyne-2010", n)
    expected = {
        "healey_rhs": (3, 1),
        "healey_outputs": (3, 4),
        "healey_step": (4, 1),
        "healey_thrust_power": (3, 2),
        "healey_reference_speed": (1, 1),
        "healey_rhs_domega": (3, 1),
    }
    assert set(h.functions) == set(expected)
    for name, (n_in, n_out) in expected.items():
        fn = h.functions[name]
        assert isinstance(fn, ca.Function) and fn.name() == name
        assert (fn.n_in(), fn.n_out()) == (n_in, n_out)
    assert h.rhs.name() == "healey_rhs" and h.outputs.name() == "healey_outputs"
    assert h.step_function.name() == "healey_step"
    assert h.rhs.name_in() == ["Omega", "F_cmd", "u_a"]
    assert h.outputs.name_out() == ["F_act", "i_m", "V_m", "P_elec"]
    assert [h.step_function.size_in(i) for i in range(4)] == [(n, 1)] * 3 + [(1, 1)]
    assert all(h.outputs.size_out(i) == (n, 1) for i in range(4))
    f = FirstOrderThruster(0.1, n)
    assert f.rhs.name() == "first_order_rhs" and f.step_function.name() == "first_order_step"
    assert f.step_function.size_out(0) == (n, 1)
    i = IdealThruster(n)
    assert i.thrust_power.name() == "ideal_thrust_power" and i.rhs.size_in(0) == (0, 1)
    # embeddable: map over a horizon with the documented shapes
    mapped = h.step_function.map(5)
    assert mapped.size_in(0) == (n, 5)


def test_rhs_smooth_at_zero_and_jacobian_matches_finite_differences():
    p = ThrusterParams.preset("tecnadyne-2010")
    h = HealeyThruster(p, 1)
    Om, F, u = ca.SX.sym("Om"), ca.SX.sym("F"), ca.SX.sym("u")
    expr = h.rhs(Om, F, u)
    J = ca.Function("J", [Om, F, u], [ca.jacobian(expr, ca.vertcat(Om, F, u))])
    # finite at the origin (no |x| kinks, no division by zero)
    J0 = np.asarray(J(0.0, 0.0, 0.0), dtype=float)
    assert np.all(np.isfinite(J0))
    rng = np.random.default_rng(11)
    for _ in range(5):
        z = np.array([rng.uniform(-150, 150), rng.uniform(-500, 500), rng.uniform(-2, 2)])
        Jz = np.asarray(J(*z), dtype=float).ravel()
        fd = np.empty(3)
        for k, hstep in enumerate((1e-4, 1e-4, 1e-6)):
            e = np.zeros(3)
            e[k] = hstep
            fd[k] = (float(h.rhs(*(z + e))) - float(h.rhs(*(z - e)))) / (2 * hstep)
        np.testing.assert_allclose(Jz, fd, rtol=1e-5, atol=1e-6 * np.abs(Jz).max())


def test_input_validation():
    h = HealeyThruster("tecnadyne-2010", 2)
    with pytest.raises(InvalidRequestError) as err:
        h.step(np.zeros(3), 0.0, 0.01)
    assert err.value.field == "x"
    with pytest.raises(InvalidRequestError) as err:
        h.step(np.zeros(2), 0.0, 0.0)
    assert err.value.field == "dt"
    with pytest.raises(InvalidRequestError):
        HealeyThruster("tecnadyne-2010", 0)
    with pytest.raises(InvalidRequestError):
        h.simulate(np.zeros((10, 3)), 0.01)


@pytest.mark.timing
def test_step_eval_time():
    for n in (1, 8):
        h = HealeyThruster("tecnadyne-2010", n)
        x, F, u = np.zeros(n), np.full(n, 100.0), np.zeros(n)
        fn = h.step_function
        fn(x, F, u, 0.01)
        reps = 300
        t0 = time.perf_counter()
        for _ in range(reps):
            fn(x, F, u, 0.01)
        per_call = (time.perf_counter() - t0) / reps
        assert per_call < TOL["step_time"], per_call

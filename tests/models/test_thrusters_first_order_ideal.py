"""Tests of models.thrusters.first_order, models.thrusters.ideal and the factory."""

from __future__ import annotations

import math

import numpy as np
import pytest
from thruster_helpers import exact_solution

from models.errors import InvalidRequestError, UnknownNameError
from models.thrusters import (
    THRUSTER_MODEL_KINDS,
    FirstOrderThruster,
    HealeyThruster,
    IdealThruster,
    ThrusterParams,
    make_thruster_model,
)


def test_first_order_rk4_vs_exact_exponential():
    T = 0.1
    m = FirstOrderThruster(T, n=2)
    F0 = np.array([0.0, 300.0])
    F_cmd = np.array([400.0, -200.0])
    for dt in (0.01, 0.02):
        x1 = m.step(F0, F_cmd, dt)
        exact = exact_solution(m, F0, F_cmd, dt)
        h = dt / T
        # RK4 on a linear ODE: 1 - h + h^2/2 - h^3/6 + h^4/24 vs exp(-h)
        poly = 1 - h + h**2 / 2 - h**3 / 6 + h**4 / 24
        np.testing.assert_allclose(x1, F_cmd + (F0 - F_cmd) * poly, rtol=1e-13)
        err = np.abs(x1 - exact)
        assert np.all(err <= 1.05 * h**5 / 120 * np.abs(F0 - F_cmd))
    # over a trajectory
    N = 100
    x, F_act, P = m.simulate(np.tile(F_cmd, (N, 1)), 0.005, x0=F0)
    exact = exact_solution(m, F0, F_cmd, 0.005 * np.arange(N + 1))
    np.testing.assert_allclose(x, exact, atol=1e-6 * 600)
    np.testing.assert_array_equal(F_act, x[:-1])
    np.testing.assert_allclose(P, m.power(x[:-1]), rtol=1e-12, atol=1e-12)


def test_first_order_power_formula_and_calibration():
    p = ThrusterParams.preset("tecnadyne-2010")
    m = FirstOrderThruster.from_params(p, n=1)
    assert m.time_constant[0] == p.time_constant
    # P = k |F|^1.5 with k from the Healey rated point
    assert m.power(np.array([p.max_thrust]))[0] == pytest.approx(
        p.steady_power(p.max_thrust), rel=1e-6
    )
    assert m.power(np.array([0.0]))[0] == 0.0
    np.testing.assert_allclose(m.power(np.array([-200.0])), m.power(np.array([200.0])))
    # the implied overall efficiency vs the momentum-theory ideal (actuator disc)
    ideal = p.max_thrust**1.5 / math.sqrt(2 * p.rho * p.duct_area)
    assert 0.5 < ideal / p.steady_power(p.max_thrust) < 0.9  # 0.72
    with pytest.raises(InvalidRequestError):
        FirstOrderThruster(-0.1)


def test_factory_kinds_and_ideal_model():
    assert THRUSTER_MODEL_KINDS == ("healey", "first-order", "ideal")
    h = make_thruster_model("healey", "odin-27n", 8)
    assert isinstance(h, HealeyThruster) and h.n == 8 and h.n_states == 8
    f = make_thruster_model("first-order", "odin-27n", 8)
    assert isinstance(f, FirstOrderThruster) and f.time_constant[0] == 0.1
    ideal = make_thruster_model("ideal", None, 3)
    assert isinstance(ideal, IdealThruster) and ideal.n_states == 0
    F = np.array([-100.0, 0.0, 250.0])
    thrust, power = ideal.delivered(np.zeros(0), F)
    np.testing.assert_array_equal(thrust, F)
    tec = ThrusterParams.preset("tecnadyne-2010")
    k = tec.power_coefficient()
    # smoothed |F|^1.5 = (F^2 + eps^2)^0.75 - eps^1.5: off by at most k eps^1.5
    bound = k * tec.eps_F**1.5
    np.testing.assert_allclose(power, k * np.abs(F) ** 1.5, rtol=0, atol=bound)
    assert power[1] == 0.0
    assert ideal.step(np.zeros(0), F, 0.01).shape == (0,)
    with pytest.raises(UnknownNameError) as err:
        make_thruster_model("second-order", None, 1)
    assert "first-order" in str(err.value) and err.value.field == "thruster_model"
    with pytest.raises(UnknownNameError):
        make_thruster_model("healey", "no-such-thruster", 1)

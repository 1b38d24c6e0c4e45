"""Tests of models.thrusters.params: the presets (TOML files), their numbers, validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from thruster_helpers import DESIGNS, PRESETS, TOL, blade_reference, from_design

from models.errors import RobotDescriptionError, UnknownNameError
from models.thrusters import HealeyThruster, ThrusterParams, list_presets

# The presets as the Python builder functions of models/thruster_dynamics.py produced them
# (ThrusterParams.from_design of the design figures in thruster_helpers.DESIGNS), before
# the presets became TOML files: every digit, so the move changes no number.
FROZEN = {
    "tecnadyne-2010": {
        "name": "tecnadyne-2010",
        "rho": 1025.0,
        "radius": 0.102,
        "duct_area": 0.0326851299679482,
        "efficiency": 0.5606666376517215,
        "pitch": 0.42677910917556383,
        "alpha1": 0.0204,
        "torque_constant": 1.40625,
        "friction": 0.0036975000000000003,
        "feedback_gain": 0.11943749999999999,
        "inertia": 0.01194375,
        "resistance": 5.093632280498407,
        "emf_constant": 1.40625,
        "max_current": 13.25184,
        "max_voltage": 300.0,
        "max_thrust": 580.0,
        "time_constant": 0.1,
        "lift_coefficient": None,
        "drag_coefficient": None,
        "friction_feedforward": True,
        "smoothing_thrust": None,
        "smoothing_speed": None,
        "smoothing_current": None,
        "notes": "Tecnadyne Model 2010 class, 0.204 m propeller, ~580 N (paper sec. 6.2)",
    },
    "odin-27n": {
        "name": "odin-27n",
        "rho": 1025.0,
        "radius": 0.05,
        "duct_area": 0.007853981633974483,
        "efficiency": 0.536984386246849,
        "pitch": 0.42677910917556383,
        "alpha1": 0.01,
        "torque_constant": 0.12,
        "friction": 9e-05,
        "feedback_gain": 0.0030299999999999997,
        "inertia": 0.000303,
        "resistance": 1.523809523809524,
        "emf_constant": 0.12,
        "max_current": 3.54375,
        "max_voltage": 24.0,
        "max_thrust": 27.0,
        "time_constant": 0.1,
        "lift_coefficient": None,
        "drag_coefficient": None,
        "friction_feedforward": True,
        "smoothing_thrust": None,
        "smoothing_speed": None,
        "smoothing_current": None,
        "notes": "ODIN-class brushless thruster, ~27 N (paper sec. 4.2)",
    },
}
FROZEN_DERIVED = {
    "tecnadyne-2010": {
        "alpha2": 0.022656250000000003,
        "max_speed": 160.0,
        "C_L": 0.3520406330840726,
        "C_D": 0.22119365333240454,
        "eps_F": 0.058,
        "eps_v": 0.011424,
        "eps_i": 0.2650368,
        "power_coefficient": 0.1707680811328426,
    },
    "odin-27n": {
        "alpha2": 0.0012000000000000001,
        "max_speed": 150.0,
        "C_L": 0.32292872718290233,
        "C_D": 0.20290210339018175,
        "eps_F": 0.0027,
        "eps_v": 0.00525,
        "eps_i": 0.07087500000000001,
        "power_coefficient": 0.36373066958946426,
    },
}


# ---------------------------------------------------------------------------------------
# Parameters and presets
# ---------------------------------------------------------------------------------------
def test_presets_listed_with_paper_numbers():
    assert list_presets() == ["odin-27n", "tecnadyne-2010"]
    assert ThrusterParams.list_presets() == list_presets()
    tec = ThrusterParams.preset("tecnadyne-2010")
    assert tec.radius == pytest.approx(0.102)  # 0.204 m propeller [paper 6.2]
    assert tec.max_thrust == 580.0
    assert ThrusterParams.preset("odin-27n").max_thrust == 27.0
    with pytest.raises(UnknownNameError) as err:
        ThrusterParams.preset("tecnadyne-9999")
    assert "odin-27n" in str(err.value) and "tecnadyne-2010" in str(err.value)


@pytest.mark.parametrize("name", PRESETS)
def test_alpha2_closed_form_and_blade_consistency(name):
    p = ThrusterParams.preset(name)
    alpha2 = p.rho * p.duct_area * p.radius**2 * p.efficiency**2 * math.tan(p.pitch) ** 2
    assert p.alpha2 == pytest.approx(alpha2, rel=1e-14)
    # the presets are built so that the rated speed gives the rated thrust
    assert p.alpha2 * p.max_speed**2 == pytest.approx(p.max_thrust, rel=1e-12)
    assert 0.3 < p.efficiency < 0.8
    # at u = 0 the blade model reproduces alpha_2 and alpha_1 (theta = 0)
    T, Q, _ = blade_reference(p, np.array([p.max_speed]), np.array([0.0]))
    assert T[0] == pytest.approx(p.max_thrust, rel=1e-12)
    assert Q[0] / T[0] == pytest.approx(p.alpha1, rel=1e-12)


def test_replace_rederives_blade_coefficients():
    p = dataclasses.replace(ThrusterParams.preset("tecnadyne-2010"), efficiency=0.6)
    assert p.alpha2 > ThrusterParams.preset("tecnadyne-2010").alpha2
    assert (p.C_L, p.C_D) == p.consistent_blade_coefficients()
    F = np.array([0.2, 0.9]) * p.max_thrust
    ss = HealeyThruster(p, 2).steady_state(F)
    assert np.max(np.abs(ss.thrust_error) / F) <= TOL["steady_rel"]


def test_params_validation_names_field_and_range():
    p = ThrusterParams.preset("tecnadyne-2010")
    kwargs = {f: getattr(p, f) for f in p.__dataclass_fields__ if f != "notes"}
    with pytest.raises(RobotDescriptionError) as err:
        ThrusterParams(**{**kwargs, "rho": -1.0})
    assert err.value.field == "thruster_params.rho" and "(0, inf)" in str(err.value)
    with pytest.raises(RobotDescriptionError) as err:
        ThrusterParams(**{**kwargs, "efficiency": 1.5})
    assert err.value.field == "thruster_params.efficiency"
    with pytest.raises(RobotDescriptionError) as err:
        ThrusterParams(**{**kwargs, "max_current": 5.0})  # rated point needs 8.8 A
    assert err.value.field == "thruster_params.max_current" and "8.83" in str(err.value)


# ---------------------------------------------------------------------------------------
# Presets as TOML files
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", PRESETS)
def test_toml_presets_hold_the_frozen_numbers(name):
    p = ThrusterParams.preset(name)
    for key, value in FROZEN[name].items():
        got = getattr(p, key)
        assert type(got) is type(value) and got == value, (key, got, value)
    for key, value in FROZEN_DERIVED[name].items():
        got = getattr(p, key)
        assert (got() if callable(got) else got) == value, key


@pytest.mark.parametrize("name", PRESETS)
def test_toml_presets_are_the_design_calculation(name):
    p = ThrusterParams.preset(name)
    assert from_design(name, **DESIGNS[name]) == p  # every compared field, exactly


def test_preset_files_are_strict(tmp_path):
    from models.thrusters.params import _presets_dir, _read_preset

    text = (_presets_dir() / "odin-27n.toml").read_text()
    (tmp_path / "my-thruster.toml").write_text(text)
    assert _read_preset(tmp_path / "my-thruster.toml").name == "my-thruster"
    (tmp_path / "extra.toml").write_text(text + "max_rpm = 1432.0\n")
    with pytest.raises(RobotDescriptionError) as err:
        _read_preset(tmp_path / "extra.toml")
    assert err.value.field == "thruster_params.max_rpm" and "unknown key" in str(err.value)
    lines = [ln for ln in text.splitlines() if not ln.startswith("inertia")]
    (tmp_path / "missing.toml").write_text("\n".join(lines))
    with pytest.raises(RobotDescriptionError) as err:
        _read_preset(tmp_path / "missing.toml")
    assert err.value.field == "thruster_params.inertia" and "required" in str(err.value)
    (tmp_path / "typed.toml").write_text(text.replace("max_voltage = 24.0", 'max_voltage = "24"'))
    with pytest.raises(RobotDescriptionError) as err:
        _read_preset(tmp_path / "typed.toml")
    assert err.value.field == "thruster_params.max_voltage"

"""Robot descriptions: presets, derived quantities, and every kind of bad file."""

from __future__ import annotations

import copy
import math
import sys
import warnings

import numpy as np
import pytest

import models
from models.errors import RobotDescriptionError, UnknownNameError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _preset_dict(name: str) -> dict:
    from models.robot_file import _presets_dir

    return tomllib.loads((_presets_dir() / f"{name}.toml").read_text())


def test_presets_listed_and_load():
    assert {"paper-uvms", "odin"} <= set(models.list_robots())
    r = models.load_robot("paper-uvms")
    assert (r.n_dof, r.n_actuators, r.n_thrusters) == (9, 11, 8)
    assert r.actuator_names[:2] == ["T1", "T2"] and r.actuator_names[-1] == "J3"
    np.testing.assert_allclose(r.actuator_limits[:4], [[-400, 400]] * 4)
    np.testing.assert_allclose(r.actuator_limits[4:8], [[-200, 200]] * 4)
    np.testing.assert_allclose(r.actuator_limits[8:], [[-200, 200], [-100, 100], [-50, 50]])
    odin = models.load_robot("odin")
    assert (odin.n_dof, odin.n_actuators) == (6, 8)
    assert math.isclose(odin.home_q[5], math.pi / 2)


def test_paper_uvms_neutral_buoyancy(paper_robot):
    r = paper_robot
    rho = r.water_density
    displaced = rho * (r.vehicle.volume + sum(j.link.volume for j in r.joints))
    mass = r.vehicle.mass + sum(j.link.mass for j in r.joints)
    assert abs(displaced - mass) < 1e-3  # kg
    # Restoring generalised force: zero net force at zero roll/pitch, any yaw/position.
    dyn = models.Dynamics(r, drag=False)
    for yaw in (0.0, 1.0, -2.5):
        q = np.array(r.home_q)
        q[:3] = [3.0, -2.0, 10.0]
        q[5] = yaw
        G = dyn.restoring(q)
        R = dyn.velocity_transform(q)[:3, :3]
        assert np.linalg.norm(R @ G[:3]) < 1e-3  # N (of 11 kN weight), in NED


def test_odin_trim_fits_the_voltages_of_fig14():
    """ODIN is "slightly positively buoyant" [paper 4.2] and its simulated thruster voltages
    stay within +-2 V [paper fig. 14]. Hovering level, the thrusters hold the restoring
    force (eq. 29 allocation); with T2 failed (sec. 4.3) T1 and T3 carry half the net
    buoyancy each. The Healey steady state of those loads must stay under 2 V."""
    from models.thrusters import HealeyThruster, ThrusterParams
    from problems.allocation.closed_form import allocate_closed_form

    odin = models.load_robot("odin")
    dyn = models.Dynamics(odin, drag=False)
    net = (odin.water_density * odin.vehicle.volume - odin.vehicle.mass) * odin.gravity
    assert 0.0 < net < 1.0  # N: positive, and slight (0.2 N)
    tau = dyn.restoring(np.array(odin.home_q))  # generalised force the thrusters cancel
    thrusters = HealeyThruster(ThrusterParams.preset("odin-27n"), odin.n_thrusters)
    for failed in ((), (1,)):  # healthy; T2 failed
        mask = np.ones(odin.n_actuators)
        mask[list(failed)] = 0.0
        F, unmet = allocate_closed_form(odin.allocation_matrix, tau, mask)
        assert np.abs(unmet).max() < 1e-9
        voltage = thrusters.steady_state(F).voltage
        assert np.abs(voltage).max() < 2.0, (failed, F, voltage)
    assert np.abs(F[[0, 2]]).min() == pytest.approx(net / 2, rel=1e-6)


def test_allocation_matrix_structure(paper_robot):
    E = paper_robot.allocation_matrix
    assert E.shape == (9, 11)
    assert not E.flags.writeable
    np.testing.assert_allclose(E[6:, 8:], np.eye(3))
    np.testing.assert_allclose(E[:6, 8:], 0.0)
    # T1 at y = +1.25 pushing +x gives a negative yaw moment of 1.25 N m per N.
    np.testing.assert_allclose(E[:6, 0], [1, 0, 0, 0, 0, -1.25])
    # T5 (same bracket) at y = +0.75 pushing +z (down) gives roll +0.75.
    np.testing.assert_allclose(E[:6, 4], [0, 0, 1, 0.75, 0, 0])
    assert np.linalg.matrix_rank(E[:6, :8]) == 6
    # With T1 and T5 failed the vehicle still has full authority (paper section 7.3).
    assert np.linalg.matrix_rank(E[:6, [1, 2, 3, 5, 6, 7]]) == 6


def test_fault_mask_and_names(paper_robot):
    t = np.array([0.0, 5.9, 6.0, 9.0])
    mask = paper_robot.fault_mask([(0, 6.0), ("T5", 6.0)], t)
    assert mask.shape == (4, 11)
    np.testing.assert_array_equal(mask[:, 0], [1, 1, 0, 0])
    np.testing.assert_array_equal(mask[:, 4], [1, 1, 0, 0])
    assert mask[:, [1, 2, 3, 5, 6, 7, 8, 9, 10]].min() == 1
    faults = paper_robot.normalize_faults([{"actuator": "T5", "time": 6}, (0, 6.0)])
    assert faults == ((0, 6.0), (4, 6.0))
    with pytest.raises(UnknownNameError, match="T9"):
        paper_robot.fault_mask([("T9", 1.0)], 0.0)
    with pytest.raises(models.InvalidRequestError, match=r"range \[0, 10\]"):
        paper_robot.normalize_faults([(11, 1.0)])
    with pytest.raises(models.InvalidRequestError, match=">= 0 s"):
        paper_robot.normalize_faults([(1, -1.0)])


def test_with_actuator_limits(paper_robot):
    r2 = paper_robot.with_actuator_limits({"T1": [-100, 150]})
    np.testing.assert_allclose(r2.actuator_limits[0], [-100, 150])
    np.testing.assert_allclose(paper_robot.actuator_limits[0], [-400, 400])
    with pytest.raises(models.InvalidRequestError, match="min < max"):
        paper_robot.with_actuator_limits({"T1": [100, -100]})


def test_lamb_k_factors_against_published():
    # Lamb (1932) / Newman, Marine Hydrodynamics, table for prolate spheroids.
    table = {2.0: (0.210, 0.704, 0.240), 4.0: (0.082, 0.860, 0.608), 8.0: (0.029, 0.945, 0.840)}
    for ratio, (k1, k2, kp) in table.items():
        got = models.lamb_k_factors(ratio, 1.0)
        np.testing.assert_allclose(got, (k1, k2, kp), atol=2e-3)
    assert models.lamb_k_factors(1.0, 1.0) == (0.5, 0.5, 0.0)


def test_unknown_robot_lists_presets():
    with pytest.raises(UnknownNameError, match="paper-uvms"):
        models.load_robot("no-such-robot")


BAD_CASES = [
    ("negative mass", lambda d: d["vehicle"].__setitem__("mass", -5.0), "vehicle.mass", ">"),
    (
        "non-unit axis",
        lambda d: d["joints"][1].__setitem__("axis", [0.0, 2.0, 0.0]),
        "joints[1].axis",
        "unit vector",
    ),
    (
        "wrong matrix shape",
        lambda d: d["vehicle"].__setitem__("added_mass", [[1.0, 2.0]]),
        "vehicle.added_mass",
        "shape",
    ),
    (
        "unknown key",
        lambda d: d["vehicle"].__setitem__("colour", "yellow"),
        "vehicle.colour",
        "unknown key",
    ),
    (
        "unknown link key",
        lambda d: d["joints"][0]["link"].__setitem__("lenght", 1.0),
        "joints[0].link.lenght",
        "unknown key",
    ),
    (
        "bad limits",
        lambda d: d["thrusters"][2].__setitem__("limits", [10.0, -10.0]),
        "thrusters[2].limits",
        "min < max",
    ),
    (
        "missing thrust directions",
        lambda d: d.__setitem__("thrusters", [t for t in d["thrusters"] if t["direction"][2] == 0]),
        "thrusters",
        "span only",
    ),
    (
        "non-finite",
        lambda d: d["thrusters"][0].__setitem__("position", [0.0, float("nan"), 0.0]),
        "thrusters[0].position[1]",  # the entry, as in requests
        "finite",
    ),
    (
        "home outside limits",
        lambda d: d["joints"][0].__setitem__("home_deg", 175.0),
        "joints[0].home",
        "inside the joint limits",
    ),
    (
        "duplicate names",
        lambda d: d["thrusters"][1].__setitem__("name", "T1"),
        "thrusters/joints",
        "unique",
    ),
    (
        "non-PD inertia",
        lambda d: d["vehicle"].__setitem__("inertia", [1.0, 1.0, -1.0]),
        "vehicle.inertia",
        "positive definite",
    ),
]


@pytest.mark.parametrize(
    ("label", "mutate", "field", "text"), BAD_CASES, ids=[c[0] for c in BAD_CASES]
)
def test_bad_robot_files(label, mutate, field, text, tmp_path):
    data = copy.deepcopy(_preset_dict("paper-uvms"))
    mutate(data)
    with pytest.raises(RobotDescriptionError, match=text) as info:
        models.parse_robot(data, source="bad.toml")
    assert info.value.field == field
    assert str(info.value).startswith("bad.toml: ")


def test_bad_toml_syntax(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[robot\nname = 1")
    with pytest.raises(RobotDescriptionError, match=r"broken\.toml: not valid TOML"):
        models.load_robot(p)


def test_armless_vehicle_from_file(tmp_path):
    data = _preset_dict("paper-uvms")
    data.pop("joints")
    data.pop("end_effector")
    data["robot"]["name"] = "bare"
    r = models.parse_robot(data)
    assert (r.n_dof, r.n_actuators) == (6, 8)
    dyn = models.Dynamics(r)
    assert dyn.mass_matrix(np.zeros(6)).shape == (6, 6)


def test_fingerprint_stable_and_sensitive(paper_robot):
    again = models.load_robot("paper-uvms")
    assert again.fingerprint() == paper_robot.fingerprint()
    changed = paper_robot.with_actuator_limits({"T2": [-300, 300]})
    assert changed.fingerprint() != paper_robot.fingerprint()


def test_example_robot_file_loads():
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "custom_robot.toml"
    r = models.load_robot(path)
    assert (r.n_dof, r.n_actuators) == (8, 10)
    buoyancy = r.water_density * (r.vehicle.volume + sum(j.link.volume for j in r.joints))
    mass = r.vehicle.mass + sum(j.link.mass for j in r.joints)
    assert 1.0 < buoyancy / mass < 1.05  # slightly positively buoyant, as documented


def test_every_public_name_exists():
    import importlib

    for name in (
        "models",
        "models.robot",
        "models.robot_file",
        "models.thrusters",
        "models.thrusters.allocation",
        "models.thrusters.base",
        "models.thrusters.factory",
        "models.thrusters.first_order",
        "models.thrusters.healey",
        "models.thrusters.ideal",
        "models.thrusters.params",
        "models.thrusters.steady_state",
    ):
        module = importlib.import_module(name)
        for public in module.__all__:
            assert hasattr(module, public), f"{name}.{public}"


# ------------------------------------------------------------------ ranges and names


def _parse(data: dict) -> models.Robot:
    return models.parse_robot(data, source="bad.toml")


@pytest.mark.parametrize(
    ("where", "value"),
    [
        (lambda d: d["robot"], ""),
        (lambda d: d["robot"], "../../x"),
        (lambda d: d["robot"], "leg-1\n"),
        (lambda d: d["thrusters"][3], "a/b"),
        (lambda d: d["joints"][0], ".hidden"),
    ],
    ids=["empty", "path", "newline", "thruster slash", "joint dot"],
)
def test_names_are_plain_names(where, value):
    data = copy.deepcopy(_preset_dict("paper-uvms"))
    where(data)["name"] = value
    with pytest.raises(RobotDescriptionError, match="must be a name") as info:
        _parse(data)
    assert info.value.field.endswith("name")


def test_unknown_thruster_model_refused_at_load_time():
    data = copy.deepcopy(_preset_dict("paper-uvms"))
    data["thrusters"][2]["model"] = "bogus"
    with pytest.raises(RobotDescriptionError, match="tecnadyne-2010") as info:
        _parse(data)
    assert info.value.field == "thrusters[2].model"


# label: (path to the table, key, value, expected field)
HUGE = {
    "vehicle mass": (("vehicle",), "mass", 1e308, "vehicle.mass"),
    "huge integer": (("vehicle",), "mass", 10**400, "vehicle.mass"),
    "link mass": (("joints", 1, "link"), "mass", 1e30, "joints[1].link.mass"),
    "link length": (("joints", 0, "link"), "length", 1e-300, "joints[0].link.length"),
    "position": (("thrusters", 0), "position", [1e308, 0, 0], "thrusters[0].position[0]"),
    "limits": (("thrusters", 0), "limits", [-1e300, 1e300], "thrusters[0].limits"),
    "narrow limits": (("thrusters", 0), "limits", [0.0, 1e-300], "thrusters[0].limits"),
    "torque limits": (("joints", 0), "torque_limits", [-1e9, 1e9], "joints[0].torque_limits"),
    "density": (("environment",), "water_density", 1e308, "environment.water_density"),
    "damping": (("vehicle",), "quadratic_damping", [1e300] * 6, "vehicle.quadratic_damping[0]"),
    "ee offset": (("end_effector",), "offset", [0, 0, -1e200], "end_effector.offset[2]"),
}


@pytest.mark.parametrize("label", list(HUGE))
def test_every_number_has_a_physical_range(label):
    where, key, value, field = HUGE[label]
    data = copy.deepcopy(_preset_dict("paper-uvms"))
    table = data
    for part in where:
        table = table.setdefault(part, {}) if isinstance(part, str) else table[part]
    table[key] = value
    with pytest.raises(RobotDescriptionError, match=r"range|must be") as info:
        _parse(data)
    assert info.value.field == field


def test_weak_thruster_authority_warns_with_the_number():
    data = copy.deepcopy(_preset_dict("odin"))
    for t in data["thrusters"][:4]:  # the vertical thrusters, moved 1 cm from the axis
        t["position"] = [
            math.copysign(0.01, t["position"][0]),
            math.copysign(0.01, t["position"][1]),
            0.0,
        ]
    P = np.array([t["position"] for t in data["thrusters"]])
    D = np.array([t["direction"] for t in data["thrusters"]])
    smallest = np.linalg.svd(np.vstack([D.T, np.cross(P, D).T]), compute_uv=False)[-1]
    assert smallest == pytest.approx(0.02)  # 2 x 2 arms of 1 cm: roll and pitch
    with pytest.warns(models.WeakAuthorityWarning, match=r"smallest singular value of 0\.02\b"):
        robot = _parse(data)
    assert robot.n_thrusters == 8  # a warning, not a refusal
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _parse(_preset_dict("odin"))  # the presets do not warn


def test_deeply_nested_arrays_are_our_error(tmp_path):
    deep = "[" * 10_000 + "1.0" + "]" * 10_000
    text = (models.robot_file._presets_dir() / "odin.toml").read_text()
    path = tmp_path / "deep.toml"
    path.write_text(text.replace("mass = 125.0", f"mass = {deep}", 1))
    with pytest.raises(RobotDescriptionError, match=r"deep\.toml: .*nested too deeply"):
        models.load_robot(path)
    nested: object = 1.0
    for _ in range(10_000):
        nested = [nested]
    data = copy.deepcopy(_preset_dict("odin"))
    data["vehicle"]["center_of_gravity"] = nested
    with pytest.raises(RobotDescriptionError) as info:
        _parse(data)
    assert info.value.field == "vehicle.center_of_gravity"

"""``service.check.check_reference``: required thrust of a joint reference, known answers.

References are built for a target generalised force: at rest (``w = 0``) in the home
pose, ``w_dot = forward_dynamics(q, 0, tau)`` makes inverse dynamics return ``tau``.
paper-uvms: T1/T2 surge thrusters at y = -+1.25 m (+-400 N), T3/T4 sway at x = +-1.75 m
(+-400 N), T5..T8 vertical (+-200 N), then 3 joint motors.
"""

from __future__ import annotations

import numpy as np
import pytest

from models.errors import InvalidRequestError
from service.check import check_reference

K = 11  # samples on 0..10 s (1 s apart)


def reference_for(robot, dyn, tau_target):
    """(t, q, w, w_dot) at rest at home whose inverse dynamics is ``tau_target`` (K, 6+n)."""
    t = np.linspace(0.0, 10.0, K)
    q = np.tile(robot.home_q, (K, 1))
    w = np.zeros((K, robot.n_dof))
    tau = np.broadcast_to(tau_target, (K, robot.n_dof))
    w_dot = np.asarray(dyn.forward_dynamics(q, w, tau)).reshape(K, robot.n_dof)
    return t, q, w, w_dot


def wrench(robot, dyn, **components):
    """Restoring forces of the home pose plus the given components (x, y, z, roll, ...)."""
    tau = np.asarray(
        dyn.inverse_dynamics(robot.home_q, np.zeros(robot.n_dof), np.zeros(robot.n_dof))
    ).copy()
    for name, value in components.items():
        tau[robot.dof_names.index(name)] += value
    return tau


def by_name(result):
    return {a["name"]: a for a in result["actuators"]}


def test_small_surge_is_feasible_and_produced_exactly(paper_robot, paper_dyn):
    tau = wrench(paper_robot, paper_dyn, x=200.0)
    res = check_reference(
        paper_robot, *reference_for(paper_robot, paper_dyn, tau), dynamics=paper_dyn
    )
    np.testing.assert_allclose(res["tau"], np.tile(tau, (K, 1)), atol=1e-8)
    E = paper_robot.allocation_matrix
    np.testing.assert_allclose(res["F"] @ E.T, res["tau"], atol=1e-9)  # E F = tau
    a = by_name(res)
    assert a["T1"]["peak"] == pytest.approx(a["T2"]["peak"], rel=1e-9)  # symmetric pair
    assert a["T1"]["peak"] + a["T2"]["peak"] == pytest.approx(200.0, abs=1e-6)
    assert a["T1"]["ratio"] == pytest.approx(100.0 / 400.0, abs=1e-6)
    assert res["feasible"] and res["min_norm_within_limits"]
    assert res["bounded_check"] == "not-needed" and res["unmet_peak"] < 1e-9
    assert all(x["time_over_limit"] == 0.0 for x in res["actuators"])
    assert res["duration"] == 10.0 and res["n_samples"] == K


def test_surge_beyond_both_surge_thrusters_is_infeasible(paper_robot, paper_dyn):
    # 1000 N of surge: only T1 + T2 (800 N together) can push along x.
    tau = wrench(paper_robot, paper_dyn, x=1000.0)
    res = check_reference(
        paper_robot, *reference_for(paper_robot, paper_dyn, tau), dynamics=paper_dyn
    )
    a = by_name(res)
    assert a["T1"]["ratio"] == pytest.approx(500.0 / 400.0, rel=1e-6)
    assert a["T1"]["time_over_limit"] == pytest.approx(10.0)  # every sample, ZOH
    assert not res["feasible"] and res["bounded_check"] == "qp"
    assert res["steps_over_limit"] == K


def test_bounded_allocation_finds_a_split_the_pseudoinverse_misses(paper_robot, paper_dyn):
    # 790 N surge (T1, T2 at 395 N) + 100 N m yaw. The min-norm split gives T1/T2 a yaw
    # share of 1.25 * 100 / (2 (1.25^2 + 1.75^2)) = 13.5 N -> one of them at 408.5 N > 400;
    # the sway pair T3/T4 (lever 1.75 m) can carry all the yaw: 28.6 N each.
    tau = wrench(paper_robot, paper_dyn, x=790.0, yaw=100.0)
    res = check_reference(
        paper_robot, *reference_for(paper_robot, paper_dyn, tau), dynamics=paper_dyn
    )
    a = by_name(res)
    surge_peak = max(abs(a["T1"]["peak"]), abs(a["T2"]["peak"]))
    assert surge_peak == pytest.approx(395.0 + 1.25 * 100.0 / (2 * (1.25**2 + 1.75**2)), abs=0.5)
    assert not res["min_norm_within_limits"]
    assert res["feasible"] and res["bounded_check"] == "qp"


def test_faults_zero_the_actuator_and_report_unmet_force(paper_robot, paper_dyn):
    tau = wrench(paper_robot, paper_dyn, x=200.0)
    ref = reference_for(paper_robot, paper_dyn, tau)
    one = check_reference(paper_robot, *ref, faults=[("T1", 5.0)], dynamics=paper_dyn)
    a = by_name(one)
    assert a["T1"]["failed_at"] == 5.0 and a["T2"]["failed_at"] is None
    np.testing.assert_array_equal(one["F"][5:, 0], 0.0)  # from t = 5 s on
    assert a["T2"]["peak"] == pytest.approx(200.0, abs=1e-6)  # T2 alone then
    assert one["feasible"]
    # both surge thrusters failed: no authority along x from 5 s on
    both = check_reference(paper_robot, *ref, faults=[(0, 5.0), (1, 5.0)], dynamics=paper_dyn)
    assert not both["feasible"] and both["bounded_check"] == "not-needed"
    assert both["unmet_time"] == pytest.approx(5.0)  # [5, 10) s
    assert both["unmet_peak"] == pytest.approx(200.0, rel=1e-6)


def test_actuator_limit_overrides_scale_the_ratio(paper_robot, paper_dyn):
    tau = wrench(paper_robot, paper_dyn, x=200.0)
    ref = reference_for(paper_robot, paper_dyn, tau)
    res = check_reference(
        paper_robot,
        *ref,
        actuator_limits={"T1": [-50.0, 50.0], "T2": [-50.0, 50.0]},
        dynamics=paper_dyn,
    )
    a = by_name(res)
    assert (a["T1"]["min"], a["T1"]["max"]) == (-50.0, 50.0)
    assert a["T1"]["ratio"] == pytest.approx(2.0, rel=1e-6)  # 100 N of 50 N
    assert not res["feasible"]


def test_plan_feedforward_matches_the_check(paper_robot, paper_dyn):
    """The planner's F produces the forces the check computes independently."""
    import planner

    plan = planner.plan(paper_robot, "square", method="pseudoinverse", dynamics=paper_dyn)
    res = check_reference(paper_robot, plan.t, plan.q, plan.w, plan.w_dot, dynamics=paper_dyn)
    E = paper_robot.allocation_matrix
    scale = np.abs(res["tau"]).max()
    np.testing.assert_allclose(plan.F @ E.T, res["tau"][:-1], atol=1e-9 * scale)


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda r: (r[0][::-1], *r[1:]), "t"),
        (lambda r: (r[0], r[1][:, :5], *r[2:]), "q"),
        (lambda r: (r[0], r[1], r[2], np.full_like(r[3], np.nan)), "w_dot"),
    ],
)
def test_bad_references_are_refused(paper_robot, paper_dyn, change, field):
    ref = change(reference_for(paper_robot, paper_dyn, wrench(paper_robot, paper_dyn)))
    with pytest.raises(InvalidRequestError) as info:
        check_reference(paper_robot, *ref, dynamics=paper_dyn)
    assert info.value.field == field


# ------------------------------------------------- the reference against itself and the robot
@pytest.mark.parametrize("method", ["pseudoinverse", "udmp-closed-form", "udmp-nlp"])
@pytest.mark.slow
def test_the_planners_own_references_are_consistent(paper_robot, paper_dyn, method):
    import planner

    # the unramped square: the closed forms' accelerations jump at its corners
    plan = planner.plan(paper_robot, {"name": "square"}, method=method)
    res = check_reference(paper_robot, plan.t, plan.q, plan.w, plan.w_dot, dynamics=paper_dyn)
    kin = res["kinematics"]
    assert kin["consistent"] and kin["q"] < 0.1 and kin["w"] < 0.5
    assert res["within_joint_limits"] and res["joint_limits"] == []
    if method == "udmp-nlp":  # its trapezoidal rows hold these exactly
        assert kin["q"] < 1e-6 and kin["w"] < 1e-9 and res["feasible"]


def test_samples_that_do_not_belong_together_are_not_feasible(paper_robot, paper_dyn):
    """``q`` moving 1000 m in 10 s while ``w = 0`` (used to be feasible and collision-free)."""
    t, q, w, w_dot = reference_for(paper_robot, paper_dyn, wrench(paper_robot, paper_dyn))
    q = q.copy()
    q[:, 0] += np.linspace(0.0, 1000.0, K)
    res = check_reference(paper_robot, t, q, w, w_dot, dynamics=paper_dyn)
    kin = res["kinematics"]
    assert not kin["consistent"] and not res["feasible"] and res["collision_free"]
    assert kin["q"] == pytest.approx(100.0) and kin["worst"]["coordinate"] == "x"
    assert kin["worst"]["of"] == "q"


def test_joints_outside_their_limits_are_not_feasible(paper_robot, paper_dyn):
    t, q, w, w_dot = reference_for(paper_robot, paper_dyn, wrench(paper_robot, paper_dyn))
    q = q.copy()
    low = float(paper_robot.joint_limits[1][0])
    q[4:, 7] = low - 0.2  # J2 0.2 rad below its limit from t = 4 s on
    res = check_reference(paper_robot, t, q, w, w_dot, dynamics=paper_dyn)
    (j,) = res["joint_limits"]
    assert j["joint"] == paper_robot.joints[1].name and j["excess"] == pytest.approx(0.2)
    assert j["time"] == 4.0 and not res["within_joint_limits"] and not res["feasible"]


def test_a_yaw_that_wraps_at_pi_is_consistent_and_a_reference_out_of_the_water_is_not(
    paper_robot, paper_dyn
):
    """The vehicle turning at 0.1 rad/s through yaw = pi, level and in place (then
    ``q' = B(q) w`` holds exactly), its yaw read in (-pi, pi] as a navigation log gives
    it: the jump of 2 pi in ``q`` is no motion."""
    t = np.linspace(0.0, 10.0, K)
    q = np.tile(paper_robot.home_q, (K, 1))
    q[:, 5] = np.pi - 0.5 + 0.1 * t
    w = np.zeros_like(q)
    w[:, 5] = 0.1
    wrapped = q.copy()
    wrapped[:, 5] = np.angle(np.exp(1j * q[:, 5]))
    assert np.abs(np.diff(wrapped[:, 5])).max() > 6.0  # it wraps
    for qq in (q, wrapped):
        res = check_reference(paper_robot, t, qq, w, np.zeros_like(w), dynamics=paper_dyn)
        assert res["kinematics"]["consistent"] and res["kinematics"]["q"] < 1e-12
        assert res["under_water"] and res["surface"] == []
    q[:, 2] = 0.0  # the same at the surface: half the hull in the air
    out = check_reference(paper_robot, t, q, w, np.zeros_like(w), dynamics=paper_dyn)
    assert not out["under_water"] and not out["feasible"]
    assert "hull" in {v["body"] for v in out["surface"]}

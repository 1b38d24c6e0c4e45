"""The dynamics against mathematics and an independent multibody library (Pinocchio)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import TOL, random_state

import models


def test_mass_matrix_symmetric_positive_definite(paper_robot, paper_dyn):
    rng = np.random.default_rng(0)
    for _ in range(25):
        q, _ = random_state(paper_robot, rng)
        M = paper_dyn.mass_matrix(q)
        assert np.abs(M - M.T).max() < TOL["symmetry"]
        assert np.linalg.eigvalsh(M).min() > 1.0  # kg: far from singular


def test_mass_matrix_independent_of_vehicle_pose(paper_robot, paper_dyn):
    rng = np.random.default_rng(1)
    q, _ = random_state(paper_robot, rng)
    q2 = q.copy()
    q2[:6] = rng.normal(size=6) * 0.5
    np.testing.assert_allclose(paper_dyn.mass_matrix(q), paper_dyn.mass_matrix(q2), atol=1e-9)


def test_passivity_mdot_minus_2c(paper_robot):
    """``w^T (dM/dt - 2 C) w = 0`` (Kirchhoff's C w): kinetic energy changes only by power in."""
    dyn = models.Dynamics(paper_robot, drag=False, restoring=False)
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, w = random_state(paper_robot, rng)
        h = 1e-6
        qd = dyn.qdot(q, w)
        Mdot = (dyn.mass_matrix(q + h * qd) - dyn.mass_matrix(q - h * qd)) / (2 * h)
        Cw = dyn.coriolis(q, w)
        val = w @ Mdot @ w - 2 * w @ Cw
        assert abs(val) < 1e-5 * (1 + abs(w @ Mdot @ w))


def _rk4(dyn, q, w, tau, dt):
    def f(q, w):
        return dyn.qdot(q, w), dyn.forward_dynamics(q, w, tau)

    k1 = f(q, w)
    k2 = f(q + dt / 2 * k1[0], w + dt / 2 * k1[1])
    k3 = f(q + dt / 2 * k2[0], w + dt / 2 * k2[1])
    k4 = f(q + dt * k3[0], w + dt * k3[1])
    return (
        q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
        w + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]),
    )


@pytest.mark.slow
def test_energy_conserved_without_drag_and_restoring(paper_robot):
    dyn = models.Dynamics(paper_robot, drag=False, restoring=False)
    rng = np.random.default_rng(3)
    q, w = random_state(paper_robot, rng, scale=0.3)
    q[4] = 0.1
    T0 = dyn.kinetic_energy(q, w)
    tau = np.zeros(paper_robot.n_dof)
    dt, steps = 0.01, 1000  # 10 s
    for _ in range(steps):
        q, w = _rk4(dyn, q, w, tau, dt)
    drift = abs(dyn.kinetic_energy(q, w) - T0) / T0
    print(f"relative kinetic-energy drift over 10 s (RK4, dt=0.01): {drift:.2e}")
    assert drift < TOL["energy_drift"]


@pytest.mark.slow
def test_energy_only_decreases_with_drag(paper_robot):
    dyn = models.Dynamics(paper_robot, drag=True, restoring=False)
    rng = np.random.default_rng(4)
    q, w = random_state(paper_robot, rng, scale=0.5)
    tau = np.zeros(paper_robot.n_dof)
    T_prev = dyn.kinetic_energy(q, w)
    T0 = T_prev
    for _ in range(300):
        q, w = _rk4(dyn, q, w, tau, 0.01)
        T = dyn.kinetic_energy(q, w)
        assert T <= T_prev + 1e-9
        T_prev = T
    assert T_prev < 0.9 * T0  # drag removed a real part of it in 3 s


def test_drag_is_dissipative(paper_robot, paper_dyn):
    rng = np.random.default_rng(5)
    for _ in range(20):
        q, w = random_state(paper_robot, rng)
        assert w @ paper_dyn.drag_vector(q, w) > 0.0


def test_link_drag_depends_on_configuration(paper_robot, paper_dyn):
    """Surge with the arm stretched forward vs folded: the arm's drag changes."""
    w = np.zeros(9)
    w[2] = 1.0  # heave 1 m/s: the links see cross-flow when horizontal
    q_flat = np.zeros(9)
    q_down = np.zeros(9)
    q_down[6] = -np.pi / 2  # all three links pointing down: heave is axial for them
    d_flat = paper_dyn.drag_vector(q_flat, w)[2]
    d_down = paper_dyn.drag_vector(q_down, w)[2]
    # Horizontal links see cross-flow 1/2 rho C_n (2R L) |w| w; vertical ones only the
    # axial end-area drag 1/2 rho C_a (pi R^2) |w| w.
    radii = np.array([0.10, 0.08, 0.07])
    cross_flow = 0.5 * 1025 * 1.1 * np.sum(2 * radii * 1.0)
    axial = 0.5 * 1025 * 0.1 * np.sum(np.pi * radii**2)
    assert d_flat - d_down == pytest.approx(cross_flow - axial, rel=1e-3)


def test_inverse_forward_roundtrip(paper_robot, paper_dyn):
    rng = np.random.default_rng(6)
    for _ in range(10):
        q, w = random_state(paper_robot, rng)
        a = rng.normal(size=9)
        tau = paper_dyn.inverse_dynamics(q, w, a)
        np.testing.assert_allclose(paper_dyn.forward_dynamics(q, w, tau), a, atol=TOL["inverse"])
        np.testing.assert_allclose(
            tau, paper_dyn.mass_matrix(q) @ a + paper_dyn.bias(q, w), atol=1e-8
        )


def test_bias_decomposition(paper_robot, paper_dyn):
    rng = np.random.default_rng(7)
    q, w = random_state(paper_robot, rng)
    np.testing.assert_allclose(
        paper_dyn.bias(q, w),
        paper_dyn.coriolis(q, w) + paper_dyn.drag_vector(q, w) + paper_dyn.restoring(q),
        atol=1e-9,
    )


def test_batched_calls_match_single(paper_robot, paper_dyn):
    rng = np.random.default_rng(8)
    Q = np.array([random_state(paper_robot, rng)[0] for _ in range(5)])
    W = rng.normal(size=(5, 9))
    Mb = paper_dyn.mass_matrix(Q)
    bb = paper_dyn.bias(Q, W)
    for k in range(5):
        np.testing.assert_allclose(Mb[k], paper_dyn.mass_matrix(Q[k]), atol=1e-12)
        np.testing.assert_allclose(bb[k], paper_dyn.bias(Q[k], W[k]), atol=1e-12)


def test_ee_jacobian_vs_finite_differences(paper_robot, paper_dyn):
    rng = np.random.default_rng(9)
    for _ in range(5):
        q, w = random_state(paper_robot, rng)
        J = paper_dyn.ee_jacobian(q)
        h = 1e-6
        Jfd = np.column_stack(
            [
                (paper_dyn.ee_position(q + h * e) - paper_dyn.ee_position(q - h * e)) / (2 * h)
                for e in np.eye(9)
            ]
        )
        np.testing.assert_allclose(J, Jfd, atol=TOL["fd_jacobian"])
        # ee velocity = J B w
        np.testing.assert_allclose(
            paper_dyn.ee_velocity(q, w), J @ paper_dyn.qdot(q, w), atol=1e-10
        )


def test_velocity_transform_vs_finite_differences(paper_robot, paper_dyn):
    """Integrate body rates over a small step and compare with B w for the Euler angles."""
    import casadi as ca

    from models.spatial import rpy_matrix

    rng = np.random.default_rng(10)
    q, w = random_state(paper_robot, rng)
    R = np.asarray(ca.DM(rpy_matrix(*q[3:6])))
    h = 1e-6
    omega = w[3:6]
    S = np.array([[0, -omega[2], omega[1]], [omega[2], 0, -omega[0]], [-omega[1], omega[0], 0]])
    R_next = R @ (np.eye(3) + h * S)  # body-frame angular velocity
    Theta_next = q[3:6] + h * paper_dyn.qdot(q, w)[3:6]
    R_pred = np.asarray(ca.DM(rpy_matrix(*Theta_next)))
    assert np.abs(R_pred - R_next).max() < 1e-10
    np.testing.assert_allclose(paper_dyn.qdot(q, w)[:3], R @ w[:3], atol=1e-12)


def _pinocchio_state(q):
    pin = pytest.importorskip("pinocchio")
    R = pin.rpy.rpyToMatrix(*q[3:6])
    quat = pin.Quaternion(R).coeffs()  # x, y, z, w
    return np.concatenate([q[:3], quat, q[6:]])


@pytest.mark.slow
def test_rigid_body_part_matches_pinocchio(paper_robot):
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromXML(paper_robot.to_urdf(), pin.JointModelFreeFlyer())
    data = model.createData()
    model.gravity.linear[:] = [0.0, 0.0, 0.0]
    dyn = models.Dynamics(paper_robot, added_mass=False, drag=False, restoring=False)
    rng = np.random.default_rng(11)
    for _ in range(20):
        q, w = random_state(paper_robot, rng)
        a = rng.normal(size=9)
        qp = _pinocchio_state(q)
        tau_pin = pin.rnea(model, data, qp, w, a)
        np.testing.assert_allclose(dyn.inverse_dynamics(q, w, a), tau_pin, atol=TOL["pinocchio"])
        M_pin = pin.crba(model, data, qp)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(dyn.mass_matrix(q), M_pin, atol=TOL["pinocchio"])
        # End-effector position through the URDF's fixed end-effector frame.
        pin.framesForwardKinematics(model, data, qp)
        fid = model.getFrameId("end_effector")
        np.testing.assert_allclose(dyn.ee_position(q), data.oMf[fid].translation, atol=1e-10)


def test_gravity_matches_pinocchio_without_buoyancy(paper_robot):
    """G(q) with zero displaced volumes equals Pinocchio's generalised gravity (g = +z NED)."""
    pin = pytest.importorskip("pinocchio")
    from dataclasses import replace

    veh = replace(paper_robot.vehicle, volume=0.0)
    joints = tuple(replace(j, link=replace(j.link, volume=0.0)) for j in paper_robot.joints)
    heavy = replace(paper_robot, vehicle=veh, joints=joints, _derived={})
    model = pin.buildModelFromXML(heavy.to_urdf(), pin.JointModelFreeFlyer())
    model.gravity.linear[:] = [0.0, 0.0, 9.81]
    data = model.createData()
    dyn = models.Dynamics(heavy, added_mass=False, drag=False, restoring=True)
    rng = np.random.default_rng(12)
    for _ in range(10):
        q, _ = random_state(heavy, rng)
        g_pin = pin.computeGeneralizedGravity(model, data, _pinocchio_state(q))
        np.testing.assert_allclose(dyn.restoring(q), g_pin, atol=TOL["pinocchio"])


@pytest.mark.slow
def test_added_mass_enters_mass_matrix(paper_robot):
    with_am = models.Dynamics(paper_robot).mass_matrix(paper_robot.home_q)
    without = models.Dynamics(paper_robot, added_mass=False).mass_matrix(paper_robot.home_q)
    diff = with_am - without
    # Vehicle surge: k1 m_f of the 2:1 spheroid (k1 = 0.2098) on 1073.4 kg of water,
    # plus the links' normal added mass (links are pitched: partly along x).
    assert diff[0, 0] > 0.2 * 1073
    assert np.linalg.eigvalsh(diff).min() > -1e-9


def test_functions_are_named(paper_dyn):
    for name, fn in paper_dyn.functions.items():
        assert fn.name() == name


def test_numpy_methods_validate_inputs(paper_dyn):
    with pytest.raises(models.InvalidRequestError, match=r"shape \(9,\)"):
        paper_dyn.mass_matrix(np.zeros(3))
    with pytest.raises(models.InvalidRequestError, match="NaN"):
        paper_dyn.bias(np.full(9, np.nan), np.zeros(9))


@pytest.mark.slow
def test_shared_dynamics_is_one_object_per_description(paper_robot):
    """``planner.plan`` without ``dynamics`` re-uses one build per robot description (any
    number changed, limits included, is another description); the cache is bounded."""
    from models.dynamics_cache import _SHARED_SIZE, _shared, shared_dynamics

    first = shared_dynamics(paper_robot)
    assert shared_dynamics(paper_robot) is first
    limits = {paper_robot.actuator_names[0]: [-10.0, 10.0]}
    other = shared_dynamics(paper_robot.with_actuator_limits(limits))
    assert other is not first
    for k in range(_SHARED_SIZE + 2):
        shared_dynamics(
            paper_robot.with_actuator_limits({paper_robot.actuator_names[0]: [-1.0 - k, 1.0]})
        )
    assert len(_shared) == _SHARED_SIZE

"""The dynamics in an ocean current against physics: Galilean invariance, station keeping
against the robot file's own coefficients, and the energy balance in the water's frame."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import random_state
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

import models
from models.currents import CurrentProfile

TOL_CURRENT = {
    "rounding": 1e-9,  # N, N m: a force that must vanish (numbers of order 1e3)
    "station": 1e-9,  # relative: station-keeping wrench vs the robot file's coefficients
    "trajectory": 1e-7,  # m, rad, m/s: Galilean trajectories, RK45 at rtol 1e-11
    "energy": 1e-7,  # relative: energy balance in the water's frame, same integrator
}


def _R(q: np.ndarray) -> np.ndarray:
    """Body -> NED (ZYX Euler), computed independently of the dynamics."""
    return Rotation.from_euler("ZYX", [q[5], q[4], q[3]]).as_matrix()


def _drift(robot: models.Robot, q: np.ndarray, v_c: np.ndarray) -> np.ndarray:
    """Quasi-velocities of the robot drifting with the water: body at ``R^T v_c``, arm still."""
    w = np.zeros(robot.n_dof)
    w[:3] = _R(q).T @ v_c
    return w


def _without_arm_hydrodynamics(robot: models.Robot, keep: int | None = None) -> models.Robot:
    """The robot with every link's drag and added mass switched off (but link ``keep``'s),
    and, when a link is kept, the vehicle's damping and added mass off too."""
    joints = []
    for i, j in enumerate(robot.joints):
        off = i != keep
        link = replace(
            j.link,
            normal_drag_coefficient=0.0 if off else j.link.normal_drag_coefficient,
            axial_drag_coefficient=0.0 if off else j.link.axial_drag_coefficient,
            added_mass_coefficient=0.0 if off else j.link.added_mass_coefficient,
        )
        joints.append(replace(j, link=link))
    vehicle = robot.vehicle
    if keep is not None:
        vehicle = replace(
            vehicle,
            added_mass=np.zeros((6, 6)),
            linear_damping=np.zeros((6, 6)),
            quadratic_damping=np.zeros(6),
        )
    return replace(robot, vehicle=vehicle, joints=tuple(joints), _derived={})


@pytest.mark.parametrize("name", ["paper-uvms", "odin"])
def test_drifting_with_the_current_feels_no_drag_and_no_added_mass_force(name):
    """Galilean check: at zero velocity relative to the water nothing hydrodynamic acts."""
    robot = models.load_robot(name)
    dyn = models.Dynamics(robot)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, _ = random_state(robot, rng)
        v_c = rng.uniform(-1.0, 1.0, 3)
        w = _drift(robot, q, v_c)
        zero = np.zeros(robot.n_dof)
        np.testing.assert_allclose(dyn.relative_velocity(q, w, v_c), zero, atol=1e-15)
        drag = dyn.drag_vector(q, w, current=v_c)
        assert np.abs(drag).max() < TOL_CURRENT["rounding"]
        # tau = G: no drag, no added-mass force, and no rigid-body force at constant velocity
        tau = dyn.inverse_dynamics(q, w, zero, current=v_c)
        assert np.abs(tau - dyn.restoring(q)).max() < TOL_CURRENT["rounding"]
        # while the same motion in still water is dragged
        assert np.abs(dyn.drag_vector(q, w)).max() > 1.0


def _flight(dyn, q0, w0, current, T=2.0):
    """(t, states) of a forward-dynamics flight with a time-varying joint torque and thrust."""
    n = dyn.n_dof
    rng = np.random.default_rng(7)
    amp, freq = rng.uniform(-40.0, 40.0, n), rng.uniform(0.5, 2.0, n)

    def tau(t):
        return amp * np.sin(freq * t)

    def rhs(t, x):
        q, w = x[:n], x[n:]
        kw = {} if current is None else {"current": current}
        return np.concatenate([dyn.qdot(q, w), dyn.forward_dynamics(q, w, tau(t), **kw)])

    t = np.linspace(0.0, T, 21)
    sol = solve_ivp(rhs, (0, T), np.r_[q0, w0], t_eval=t, rtol=1e-11, atol=1e-12)
    assert sol.success
    return sol.t, sol.y.T, tau


@pytest.mark.slow
def test_a_constant_current_carries_the_whole_motion_along():
    """Galilean invariance of the full model (rotating vehicle, moving arm, gravity and
    buoyancy): the flight in a current is the still-water flight carried by ``v_c t``."""
    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    n = robot.n_dof
    rng = np.random.default_rng(3)
    q0, w0 = random_state(robot, rng, scale=0.3)
    v_c = np.array([0.3, -0.4, 0.1])
    t, still, _ = _flight(dyn, q0, w0, None)
    w0_c = w0 + _drift(robot, q0, v_c)
    _, moving, _ = _flight(dyn, q0, w0_c, v_c)
    for k in range(len(t)):
        q_s, w_s = still[k, :n], still[k, n:]
        q_c, w_c = moving[k, :n], moving[k, n:]
        shifted = q_s.copy()
        shifted[:3] += v_c * t[k]
        assert np.abs(q_c - shifted).max() < TOL_CURRENT["trajectory"], t[k]
        assert np.abs(w_c - (w_s + _drift(robot, q_c, v_c))).max() < TOL_CURRENT["trajectory"]
    # and the current did change the flight in the ground's frame (it is not a no-op)
    assert np.abs(moving[-1, :3] - still[-1, :3]).max() > 0.1


@pytest.mark.slow
def test_energy_balance_in_the_water_frame():
    """``d/dt (1/2 w_r^T M w_r) = w_r^T (tau - G - D(w_r) w_r)`` with ``w_r`` relative to
    the water: the kinetic energy seen from the water changes by the work of the torques,
    the restoring forces and the (dissipative) drag only."""
    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    n = robot.n_dof
    rng = np.random.default_rng(5)
    q0, w0 = random_state(robot, rng, scale=0.3)
    v_c = np.array([0.0, 0.3, 0.0])
    t, X, tau = _flight(dyn, q0, w0, v_c)
    q, w = X[:, :n], X[:, n:]
    w_r = dyn.relative_velocity(q, w, v_c)
    T_r = np.array([0.5 * wr @ dyn.mass_matrix(qq) @ wr for qq, wr in zip(q, w_r)])

    # the power integrated along the same flight (same integrator, power as an extra state)
    def rhs(s, x):
        qs, ws = x[:n], x[n : 2 * n]
        wr = dyn.relative_velocity(qs, ws, v_c)
        P = wr @ (tau(s) - dyn.restoring(qs) - dyn.drag_vector(qs, ws, current=v_c))
        return np.concatenate(
            [dyn.qdot(qs, ws), dyn.forward_dynamics(qs, ws, tau(s), current=v_c), [P]]
        )

    sol = solve_ivp(rhs, (0, t[-1]), np.r_[q0, w0, 0.0], t_eval=t, rtol=1e-11, atol=1e-12)
    work = sol.y[-1]
    dissipated = work[-1] - (T_r[-1] - T_r[0])
    scale = max(abs(T_r[-1] - T_r[0]), np.abs(work).max())
    np.testing.assert_allclose(T_r - T_r[0], work, atol=TOL_CURRENT["energy"] * scale)
    # the same balance with the absolute velocity does not hold: the frame matters
    T_abs = np.array([dyn.kinetic_energy(qq, ww) for qq, ww in zip(q, w)])
    assert abs((T_abs[-1] - T_abs[0]) - work[-1]) > 1e-3 * scale
    assert abs(dissipated) < TOL_CURRENT["energy"] * scale


def _analytic_station_keeping(robot: models.Robot, q: np.ndarray, v_c: np.ndarray) -> np.ndarray:
    """The vehicle's wrench to hold station, from the robot file's numbers alone: minus the
    damping force at the relative velocity ``-v_c^b``, plus the Munk moment
    ``v_r x (A_11 v_r)`` of the added mass."""
    veh = robot.vehicle
    c_b = _R(q).T @ v_c
    v_r = np.r_[-c_b, 0.0, 0.0, 0.0]
    damping = np.asarray(veh.linear_damping) @ v_r + np.asarray(veh.quadratic_damping) * (
        np.abs(v_r) * v_r
    )
    A = np.asarray(veh.added_mass)
    p = A @ v_r
    munk = np.r_[np.zeros(3), np.cross(v_r[:3], p[:3])]
    return damping + munk


@pytest.mark.parametrize(
    ("v_c", "yaw", "along_an_axis"),
    [
        ([0.0, 0.3, 0.0], 0.0, True),  # cross current (sway)
        ([0.5, 0.0, 0.0], 0.0, True),  # head current (surge)
        ([0.3 / np.sqrt(2), 0.3 / np.sqrt(2), 0.1], 0.4, False),  # oblique
    ],
)
def test_station_keeping_needs_the_files_damping_at_minus_the_current(
    paper_robot, v_c, yaw, along_an_axis
):
    """Vehicle alone (the arm's hydrodynamics switched off): holding station in ``v_c``
    needs ``D(-v_c^b)`` plus the Munk moment (zero along a principal axis)."""
    v_c = np.asarray(v_c)
    robot = _without_arm_hydrodynamics(paper_robot)
    dyn = models.Dynamics(robot, restoring=False, drag_smoothing=1e-12)
    q = np.array(robot.home_q, dtype=float)
    q[5] = yaw
    tau = dyn.bias(q, np.zeros(robot.n_dof), current=v_c)
    want = _analytic_station_keeping(robot, q, v_c)
    np.testing.assert_allclose(tau[:6], want, rtol=TOL_CURRENT["station"], atol=1e-12)
    if along_an_axis:
        assert np.abs(want[3:]).max() < 1e-12  # no Munk moment along a principal axis
    else:
        assert abs(want[5]) > 1.0  # the yaw moment that turns the hull broadside
    # the cross current of the scenarios: about 74 N of sway on paper-uvms
    if v_c[1] == 0.3 and along_an_axis:
        assert tau[1] == pytest.approx(-(100.0 * 0.3 + 482.9 * 0.09), rel=1e-3)


def _link_frames(robot: models.Robot, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(R_body_i, p_body_i): every link frame in the vehicle frame, computed here."""
    R, p = np.eye(3), np.zeros(3)
    out = []
    for i, j in enumerate(robot.joints):
        axis = np.asarray(j.axis, dtype=float)
        R_joint = j.R_parent_to_joint @ Rotation.from_rotvec(axis * q[6 + i]).as_matrix()
        p = p + R @ np.asarray(j.origin_xyz)
        R = R @ R_joint
        out.append((R, p))
    return out


@pytest.mark.slow
def test_station_keeping_link_by_link(paper_robot):
    """Each link alone in the current (vehicle's hydrodynamics off): the generalised force
    to hold station is the link's strip drag in a uniform flow, ``1/2 rho C_n 2R L |v_n|
    v_n`` at mid-length plus the axial term, and the Munk moment of its added mass,
    carried to the vehicle and the joints."""
    v_c = np.array([0.1, 0.3, -0.15])
    rho = paper_robot.water_density
    q = np.array(paper_robot.home_q, dtype=float)
    q[3:6] = [0.05, -0.1, 0.7]
    R_nb = _R(q)
    for k, joint in enumerate(paper_robot.joints):
        robot = _without_arm_hydrodynamics(paper_robot, keep=k)
        dyn = models.Dynamics(robot, restoring=False, drag_smoothing=1e-12)
        tau = dyn.bias(q, np.zeros(robot.n_dof), current=v_c)
        R_bk, p_bk = _link_frames(robot, q)[k]
        lk = joint.link
        v_r = -(R_nb @ R_bk).T @ v_c  # the water seen from the link, in link axes
        v_n = np.r_[0.0, v_r[1], v_r[2]]
        F = -0.5 * rho * lk.normal_drag_coefficient * 2 * lk.radius * lk.length
        F = F * np.linalg.norm(v_n) * v_n
        F[0] -= 0.5 * rho * lk.axial_drag_coefficient * np.pi * lk.radius**2 * abs(v_r[0]) * v_r[0]
        M = np.cross([0.5 * lk.length, 0.0, 0.0], np.r_[0.0, F[1], F[2]])  # about the joint
        # the Munk moment of the link's normal added mass m' L (per unit length C_m rho pi R^2)
        m_link = lk.added_mass_coefficient * rho * np.pi * lk.radius**2 * lk.length
        M = M - np.cross(v_r, m_link * np.r_[0.0, v_r[1], v_r[2]])
        F_b, M_b = R_bk @ F, R_bk @ M + np.cross(p_bk, R_bk @ F)
        want = np.zeros(robot.n_dof)
        want[:3], want[3:6] = -F_b, -M_b
        for i in range(k + 1):  # joints at or before link k carry its moment
            R_bi, p_bi = _link_frames(robot, q)[i]
            axis_b = R_bi @ np.asarray(robot.joints[i].axis)
            want[6 + i] = -axis_b @ (M_b - np.cross(p_bi, F_b))
        np.testing.assert_allclose(tau, want, rtol=1e-9, atol=1e-9)
        assert np.abs(want).max() > 0.1


def test_still_water_functions_are_the_current_ones_at_zero(paper_robot, paper_dyn):
    """The numbers of the still-water Functions and of the current ones at ``v_c = 0``
    are identical, bit for bit (the current's terms vanish identically)."""
    rng = np.random.default_rng(11)
    q = np.vstack([random_state(paper_robot, rng)[0] for _ in range(6)])
    w = rng.normal(size=q.shape)
    a = rng.normal(size=q.shape)
    zero = np.zeros(3)
    for name, args in (
        ("inverse_dynamics", (q, w, a)),
        ("bias", (q, w)),
        ("coriolis", (q, w)),
        ("drag_vector", (q, w)),
        ("forward_dynamics", (q, w, a)),
    ):
        still = getattr(paper_dyn, name)(*args)
        assert np.array_equal(still, getattr(paper_dyn, name)(*args, current=zero)), name
        moved = getattr(paper_dyn, name)(*args, current=np.array([0.0, 0.3, 0.0]))
        assert not np.allclose(still, moved), name


def test_current_profile_is_piecewise_linear_and_checked():
    prof = CurrentProfile.of([0.0, 10.0], [[0.0, 0.0, 0.0], [0.0, 0.4, 0.0]])
    np.testing.assert_allclose(prof.at(np.array([-1.0, 5.0, 20.0]))[:, 1], [0.0, 0.2, 0.4])
    assert CurrentProfile.constant(None).is_still
    with pytest.raises(models.InvalidRequestError, match="speed"):
        CurrentProfile.constant([6.0, 0.0, 0.0])
    with pytest.raises(models.InvalidRequestError, match="increasing"):
        CurrentProfile.of([1.0, 1.0], np.zeros((2, 3)))

"""Plant and controller CasADi Functions for :func:`planner.simulate`.

Plant state ``x = [q (6+n), w (6+n), s (n_s)]`` with ``s`` the thruster states (propeller
speeds for the Healey model, delivered thrusts for the first-order lag, none for the ideal
thruster). Inputs held over one control period: the commanded actuator forces ``F_cmd``
(p,) and the health mask per plant step (p, n_sub).

Continuous right-hand side::

    F_c   = mask * clip(F_cmd, F_min, F_max)                 (p,)
    u_a   = E_t^T nu                                        (p_t,) axial inflow [m/s]
    F_t   = mask_t * thruster_output(s, F_c,t, u_a)          (p_t,) delivered thrust [N]
    tau   = E [F_t; F_c,j]                                   (6+n,)
    w'    = M(q)^-1 (tau - bias(q, w))                       plant (perturbed) model
    q'    = B(q) w
    s'    = thruster_rhs(s, F_c,t, u_a)

``u_a = d_i . (nu_1 + nu_2 x r_i) = (E_t^T nu)_i`` is the thruster's velocity along its own
thrust direction (the inflow convention of :mod:`models.thrusters.healey`).
One plant period is ``n_sub`` RK4 steps unrolled in one Function (``plant_period``).
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from models.thrusters import ThrusterParams, make_thruster_model

__all__ = ["build_controller", "build_plant", "build_saturation_terms", "perturbed_robot"]

#: Efficiency of the joint motors' drives (P_elec = |tau qdot| / efficiency) [-].
JOINT_MOTOR_EFFICIENCY = 0.8


def _scale(rng: np.random.Generator, e: float) -> float:
    return float(rng.uniform(1.0 - e, 1.0 + e))


def perturbed_robot(robot: Robot, model_error: float, seed: int) -> Robot:
    """A copy of ``robot`` with inertial and hydrodynamic parameters scaled by seeded
    factors drawn uniformly in ``[1 - e, 1 + e]``, ``e = model_error``.

    Scaled (one factor each): vehicle mass (and displaced volume by the same factor, so the
    trim -- net buoyancy relative to weight -- is kept), rigid-body inertia, added-mass
    matrix, linear damping matrix, quadratic damping vector; per link: mass (volume with
    it), inertia, added-mass, normal and axial drag coefficients. Centres of gravity and
    buoyancy, geometry and thruster placement are kept. ``model_error = 0`` returns
    ``robot`` itself.
    """
    if model_error == 0.0:
        return robot
    rng = np.random.default_rng(seed)
    e = float(model_error)
    v = robot.vehicle
    k_m = _scale(rng, e)
    vehicle = replace(
        v,
        mass=v.mass * k_m,
        volume=v.volume * k_m,
        inertia_cg=np.asarray(v.inertia_cg) * _scale(rng, e),
        added_mass=np.asarray(v.added_mass) * _scale(rng, e),
        linear_damping=np.asarray(v.linear_damping) * _scale(rng, e),
        quadratic_damping=np.asarray(v.quadratic_damping) * _scale(rng, e),
    )
    joints = []
    for j in robot.joints:
        lk = j.link
        k_l = _scale(rng, e)
        link = replace(
            lk,
            mass=lk.mass * k_l,
            volume=lk.volume * k_l,
            inertia_cg=np.asarray(lk.inertia_cg) * _scale(rng, e),
            added_mass_coefficient=lk.added_mass_coefficient * _scale(rng, e),
            normal_drag_coefficient=lk.normal_drag_coefficient * _scale(rng, e),
            axial_drag_coefficient=lk.axial_drag_coefficient * _scale(rng, e),
        )
        joints.append(replace(j, link=link))
    return replace(robot, vehicle=vehicle, joints=tuple(joints), _derived={})


def _rk4(f, x, u, m, h):
    k1 = f(x, u, m)
    k2 = f(x + 0.5 * h * k1, u, m)
    k3 = f(x + 0.5 * h * k2, u, m)
    k4 = f(x + h * k3, u, m)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def build_plant(
    robot: Robot,
    dyn: Dynamics,
    thrusters: str,
    dt: float,
    n_sub: int,
) -> dict:
    """Build the plant Functions.

    Returns a dict with ``plant_rhs`` ``(x, F_cmd, mask) -> x_dot``, ``plant_period``
    ``(x, F_cmd, mask (p, n_sub)) -> x_next`` (``n_sub`` RK4 steps of ``dt`` [s]),
    ``plant_outputs`` ``(x, F_cmd, mask) -> (F_del (p), i_m (p_t), V_m (p_t),
    P_elec (p), drag (6+n), ee (3), w_dot (6+n))``, the thruster model and ``n_states``.
    """
    nd, pt, p = robot.n_dof, robot.n_thrusters, robot.n_actuators
    params = [ThrusterParams.preset(t.model) for t in robot.thrusters]
    model = make_thruster_model(thrusters, params, pt)
    ns = model.n_states
    E = ca.DM(np.asarray(robot.allocation_matrix))
    Et = ca.DM(np.asarray(robot.thruster_matrix))  # (6, p_t)
    lim = np.asarray(robot.actuator_limits)
    lo, hi = ca.DM(lim[:, 0]), ca.DM(lim[:, 1])
    f = dyn.functions

    x = ca.SX.sym("x", 2 * nd + ns)
    F_cmd = ca.SX.sym("F_cmd", p)
    mask = ca.SX.sym("mask", p)
    q, w, s = x[:nd], x[nd : 2 * nd], x[2 * nd :]
    Fc = mask * ca.fmin(ca.fmax(F_cmd, lo), hi)
    u_a = ca.mtimes(Et.T, w[:6])
    F_thr, P_thr = model.thrust_power(s, Fc[:pt], u_a)
    F_thr = mask[:pt] * F_thr
    F_del = ca.vertcat(F_thr, Fc[pt:])
    tau = ca.mtimes(E, F_del)
    M = f["mass_matrix"](q)
    w_dot = ca.solve(M, tau - f["bias"](q, w))
    q_dot = f["qdot"](q, w)
    s_dot = model.rhs(s, Fc[:pt], u_a) if ns else ca.SX(0, 1)
    x_dot = ca.vertcat(q_dot, w_dot, s_dot)
    rhs = ca.Function("plant_rhs", [x, F_cmd, mask], [x_dot], ["x", "F_cmd", "mask"], ["x_dot"])

    X = ca.SX.sym("x", 2 * nd + ns)
    U = ca.SX.sym("F_cmd", p)
    Mk = ca.SX.sym("mask", p, n_sub)
    xk = X
    for i in range(n_sub):
        xk = _rk4(rhs, xk, U, Mk[:, i], dt)
    period = ca.Function("plant_period", [X, U, Mk], [xk], ["x", "F_cmd", "mask"], ["x_next"])

    # Outputs: delivered forces, motor current/voltage (Healey), electrical power.
    qd_joint = w[6:]
    P_joint = ca.fabs(Fc[pt:] * qd_joint) / JOINT_MOTOR_EFFICIENCY
    if thrusters == "healey":
        _, i_m, V_m, _ = model.outputs(s, Fc[:pt], u_a)
    else:
        i_m = ca.SX.nan(pt, 1)
        V_m = ca.SX.nan(pt, 1)
    P = ca.vertcat(P_thr, P_joint)
    outputs = ca.Function(
        "plant_outputs",
        [x, F_cmd, mask],
        [F_del, i_m, V_m, P, f["drag_vector"](q, w), f["ee_position"](q), w_dot],
        ["x", "F_cmd", "mask"],
        ["F_del", "i_m", "V_m", "P_elec", "drag", "ee", "w_dot"],
    )
    return {
        "plant_rhs": rhs,
        "plant_period": period,
        "plant_outputs": outputs,
        "model": model,
        "n_states": ns,
    }


def build_controller(dyn: Dynamics) -> ca.Function:
    """Computed torque in quasi-velocity space on the nominal model.

    ``controller(q, w, q_d, w_d, w_dot_d, k_p, k_d, k_i, z) -> (tau, e_w)``::

        e_q  = q_d - q            (Euler angles wrapped to (-pi, pi])
        e_w  = B(q)^-1 e_q        (configuration error in w coordinates)
        tau  = M(q) (w_dot_d + k_d (w_d - w) + k_p e_w + k_i z) + bias(q, w)

    with ``z`` the integral of ``e_w`` [m s, rad s] kept by the caller.
    """
    nd = dyn.n_dof
    f = dyn.functions
    q, w, qd, wd, ad = (ca.SX.sym(n, nd) for n in ("q", "w", "q_d", "w_d", "w_dot_d"))
    kp, kd, ki, z = (ca.SX.sym(n, nd) for n in ("k_p", "k_d", "k_i", "z"))
    e = qd - q
    ang = e[3:6]
    e = ca.vertcat(e[:3], ca.atan2(ca.sin(ang), ca.cos(ang)), e[6:])
    B = f["velocity_transform"](q)
    J1 = B[:3, :3]
    J2 = B[3:6, 3:6]
    e_w = ca.vertcat(ca.mtimes(J1.T, e[:3]), ca.solve(J2, e[3:6]), e[6:])
    a = ad + kd * (wd - w) + kp * e_w + ki * z
    tau = ca.mtimes(f["mass_matrix"](q), a) + f["bias"](q, w)
    return ca.Function(
        "computed_torque",
        [q, w, qd, wd, ad, kp, kd, ki, z],
        [tau, e_w],
        ["q", "w", "q_d", "w_d", "w_dot_d", "k_p", "k_d", "k_i", "z"],
        ["tau", "e_w"],
    )


def build_saturation_terms(dyn: Dynamics, E: np.ndarray) -> ca.Function:
    """The terms of the paper's dynamic-state-feedback law (eqs. 27, 30) on the nominal model.

    ``saturation_terms(q, w, F) -> (eta, lam, gamma, q_dot)``::

        w'     = M(q)^-1 (E F - bias(q, w))                     (eq. 25)
        q''    = B(q) w' + B'(q, q') w  = eta F + lam          (eq. 27)
        eta    = d q'' / d F = B M^-1 E                         (6+n, p)
        lam    = B' w - B M^-1 bias                              (6+n,)
        gamma  = eta' F + lam'  = (d q''/d(q, w)) . (q', w')     (6+n,)  at fixed F (eq. 30)
        q'     = B(q) w

    ``gamma`` is the time derivative of ``q''`` along the motion with the actuator forces
    held, i.e. ``q''' = eta F' + gamma``. It is computed exactly with CasADi's forward-mode
    directional derivative (``jtimes``) on the nominal model, not by finite differences.
    """
    nd = dyn.n_dof
    p = E.shape[1]
    f = dyn.functions
    q, w = ca.SX.sym("q", nd), ca.SX.sym("w", nd)
    F = ca.SX.sym("F", p)
    tau = ca.mtimes(ca.DM(np.asarray(E)), F)
    w_dot = ca.solve(f["mass_matrix"](q), tau - f["bias"](q, w))
    q_dot = f["qdot"](q, w)
    qdd = f["qddot"](q, w, w_dot)
    eta = ca.jacobian(qdd, F)
    lam = ca.substitute(qdd, F, ca.DM.zeros(p))
    gamma = ca.jtimes(qdd, ca.vertcat(q, w), ca.vertcat(q_dot, w_dot))
    return ca.Function(
        "saturation_terms",
        [q, w, F],
        [eta, lam, gamma, q_dot],
        ["q", "w", "F"],
        ["eta", "lam", "gamma", "q_dot"],
    )

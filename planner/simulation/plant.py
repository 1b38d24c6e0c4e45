"""The simulated plant: a perturbed copy of the robot, its thrusters, faults and saturation.

Plant state ``x = [q (6+n), w (6+n), s (n_s)]`` with ``s`` the thruster states (propeller
speeds for the Healey model, delivered thrusts for the first-order lag, none for the ideal
thruster). Inputs held over one control period: the commanded actuator forces ``F_cmd``
(p,) and the health mask per plant step (p, n_sub).

Continuous right-hand side::

    F_c   = mask * clip(F_cmd, F_min, F_max)                 (p,)
    u_a   = E_t^T nu                                        (p_t,) axial inflow [m/s]
    F_t   = mask_t * thruster_output(s, F_c,t, u_a)          (p_t,) delivered thrust [N]
                  (Healey: the drive limits its speed so that F_t stays in the limits)
    tau   = E [F_t; F_c,j]                                   (6+n,)
    w'    = M(q)^-1 (tau - bias(q, w))                       plant (perturbed) model
    q'    = B(q) w
    s'    = thruster_rhs(s, F_c,t, u_a)

``u_a = d_i . (nu_1 + nu_2 x r_i) = (E_t^T nu)_i`` is the thruster's velocity along its own
thrust direction (the inflow convention of :mod:`models.thrusters.healey`).
One plant period is ``n_sub`` RK4 steps unrolled in one Function (``plant_period``).

In an ocean current (``build_plant(..., current=True)``: the Functions ``plant_*_in_current``
take the current ``v_c`` (3,) NED [m/s] as their last input, held over the period) the
dynamics are those in the current (:mod:`models.currents`) and the thrusters' inflow is
the velocity relative to the water, ``u_a = E_t^T nu_r``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from models.thrusters import (
    THRUSTER_MODEL_KINDS,
    ThrusterModel,
    ThrusterParams,
    make_thruster_model,
)

__all__ = ["JOINT_MOTOR_EFFICIENCY", "THRUSTER_MODELS", "Plant", "build_plant", "perturbed_robot"]

#: Thruster models between commanded and delivered thrust: the kinds of
#: :func:`models.thrusters.make_thruster_model` (the one list).
THRUSTER_MODELS = THRUSTER_MODEL_KINDS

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


@dataclass(frozen=True)
class Plant:
    """The plant's CasADi Functions and its thruster model.

    Attributes
    ----------
    rhs : casadi.Function
        ``plant_rhs(x, F_cmd, mask) -> x_dot``.
    period : casadi.Function
        ``plant_period(x, F_cmd, mask (p, n_sub)) -> x_next``: ``n_sub`` RK4 steps of
        ``dt`` [s] with the commands held and one mask column per step.
    outputs : casadi.Function
        ``plant_outputs(x, F_cmd, mask) -> (F_del (p), i_m (p_t), V_m (p_t), P_elec (p),
        drag (6+n), ee (3), w_dot (6+n))``: delivered forces [N, N m], motor current [A]
        and voltage [V] (NaN but for Healey), electrical power [W], drag ``D(q, w) w``
        [N, N m], end-effector position [m], quasi-acceleration.
    thruster_model
        The model between commanded and delivered thrust.
    n_states : int
        Number of thruster states ``n_s``.
    """

    rhs: ca.Function
    period: ca.Function
    outputs: ca.Function
    thruster_model: ThrusterModel
    n_states: int

    @property
    def functions(self) -> dict[str, ca.Function]:
        """``plant_rhs``, ``plant_period``, ``plant_outputs`` by their Function names (with
        ``_in_current`` for a plant in a current)."""
        return {f.name(): f for f in (self.rhs, self.period, self.outputs)}


def build_plant(
    robot: Robot,
    dyn: Dynamics,
    thrusters: str,
    dt: float,
    n_sub: int,
    current: bool = False,
) -> Plant:
    """Build the plant of ``robot`` (its model ``dyn``) with the ``thrusters`` model, one
    period being ``n_sub`` RK4 steps of ``dt`` [s] (``current``: in an ocean current, an
    input of every Function; see the module docstring)."""
    nd, pt, p = robot.n_dof, robot.n_thrusters, robot.n_actuators
    lim = np.asarray(robot.actuator_limits)
    # The actuator limits are the physical ones: the Healey drive limits its speed to them.
    params = [
        replace(ThrusterParams.preset(t.model), thrust_limits=(float(lo), float(hi)))
        for t, (lo, hi) in zip(robot.thrusters, lim[:pt])
    ]
    model = make_thruster_model(thrusters, params, pt)
    ns = model.n_states
    E = ca.DM(np.asarray(robot.allocation_matrix))
    Et = ca.DM(np.asarray(robot.thruster_matrix))  # (6, p_t)
    lo, hi = ca.DM(lim[:, 0]), ca.DM(lim[:, 1])
    f = dyn.functions

    x = ca.SX.sym("x", 2 * nd + ns)
    F_cmd = ca.SX.sym("F_cmd", p)
    mask = ca.SX.sym("mask", p)
    v_c = ca.SX.sym("v_c", 3)
    extra, extra_names = ([v_c], ["v_c"]) if current else ([], [])
    sfx = "_in_current" if current else ""
    q, w, s = x[:nd], x[nd : 2 * nd], x[2 * nd :]
    Fc = mask * ca.fmin(ca.fmax(F_cmd, lo), hi)
    w_flow = f["relative_velocity"](q, w, v_c) if current else w
    u_a = ca.mtimes(Et.T, w_flow[:6])
    F_thr, P_thr = model.thrust_power(s, Fc[:pt], u_a)
    F_thr = mask[:pt] * F_thr
    F_del = ca.vertcat(F_thr, Fc[pt:])
    tau = ca.mtimes(E, F_del)
    M = f["mass_matrix"](q)
    bias = f["bias_in_current"](q, w, v_c) if current else f["bias"](q, w)
    w_dot = ca.solve(M, tau - bias)
    q_dot = f["qdot"](q, w)
    s_dot = model.rhs(s, Fc[:pt], u_a) if ns else ca.SX(0, 1)
    x_dot = ca.vertcat(q_dot, w_dot, s_dot)
    names = ["x", "F_cmd", "mask", *extra_names]
    rhs = ca.Function(f"plant_rhs{sfx}", [x, F_cmd, mask, *extra], [x_dot], names, ["x_dot"])

    X = ca.SX.sym("x", 2 * nd + ns)
    U = ca.SX.sym("F_cmd", p)
    Mk = ca.SX.sym("mask", p, n_sub)
    xk = X
    for i in range(n_sub):
        xk = _rk4(lambda a, b, c: rhs(a, b, c, *extra), xk, U, Mk[:, i], dt)
    period = ca.Function(f"plant_period{sfx}", [X, U, Mk, *extra], [xk], names, ["x_next"])

    # Outputs: delivered forces, motor current/voltage (Healey), electrical power.
    qd_joint = w[6:]
    P_joint = ca.fabs(Fc[pt:] * qd_joint) / JOINT_MOTOR_EFFICIENCY
    if thrusters == "healey":
        _, i_m, V_m, _ = model.outputs(s, Fc[:pt], u_a)
    else:
        i_m = ca.SX.nan(pt, 1)
        V_m = ca.SX.nan(pt, 1)
    P = ca.vertcat(P_thr, P_joint)
    drag = f["drag_vector_in_current"](q, w, v_c) if current else f["drag_vector"](q, w)
    outputs = ca.Function(
        f"plant_outputs{sfx}",
        [x, F_cmd, mask, *extra],
        [F_del, i_m, V_m, P, drag, f["ee_position"](q), w_dot],
        names,
        ["F_del", "i_m", "V_m", "P_elec", "drag", "ee", "w_dot"],
    )
    return Plant(rhs=rhs, period=period, outputs=outputs, thruster_model=model, n_states=ns)

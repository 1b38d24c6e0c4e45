"""Shared pieces of the thruster tests: the tolerance table, independent reference
formulas, the design calculator the presets were made with, and analysis helpers
(rise time, RK4 stability step, exact first-order response) that only the tests use."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from models.thrusters import FirstOrderThruster, HealeyThruster, ThrusterParams

PRESETS = ("tecnadyne-2010", "odin-27n")

# Tolerances in one place (what each bounds, and the value measured when written).
TOL = {
    # |F_act - F_cmd| / F_max over -F_max..F_max at u = 0 (measured 2.1e-4, both presets)
    "steady_abs": 3e-4,
    # |F_act - F_cmd| / |F_cmd| for 1 % <= |F_cmd| / F_max <= 1 (measured 2.1e-4)
    "steady_rel": 3e-4,
    # 63 % rise time band [s] for steps of 1 % .. 100 % of F_max (measured 0.095 .. 0.142)
    "rise_band": (0.08, 0.3),
    # first-order time constant vs measured full-step rise time (measured 0.100 / 0.104 s)
    "time_constant_rel": 0.1,
    # RK4: ratio of successive differences when halving dt (theory 16; measured 15-18.5)
    "rk4_ratio": (12.0, 20.0),
    # energy balance, relative (trapezoid quadrature on a 0.5 ms grid)
    "energy_rel": 2e-3,
    # one healey_step call [s] (measured ~22 us for n = 1, ~41 us for n = 8)
    "step_time": 1e-3,
    # speed limit: steady delivered thrust over the limit, relative (measured 3.4e-6,
    # odin-27n limited to 40 % of its rating at 1 m/s of adverse inflow; the limit speed's
    # iteration error)
    "limit_over": 1e-5,
    # speed limit: steady thrust short of the limit when the command is beyond it, at
    # u_a <= 0, relative (measured 7.8e-4 at u_a = 0, both presets)
    "limit_reach": 2e-3,
    # speed limit: thrust changed well inside the limits, relative (measured 8e-7)
    "limit_inside": 5e-6,
}


# ---------------------------------------------------------------------------------------
# Independent reference formulas
# ---------------------------------------------------------------------------------------
def reference_speed_closed_form(p: ThrusterParams, F: np.ndarray) -> np.ndarray:
    """Eq. 44 without smoothing."""
    return np.sign(F) * np.sqrt(np.abs(F) / p.alpha2)


def blade_reference(p: ThrusterParams, Omega: np.ndarray, u: np.ndarray):
    """Eqs. 48-49 written with atan2, as in Healey et al. (independent of the module)."""
    a = 0.7 * p.radius * Omega
    V2 = a**2 + u**2
    theta = np.arctan2(u, a)
    alpha = p.pitch - theta
    L = 0.5 * p.rho * p.duct_area * V2 * p.C_L * np.sin(2 * alpha)
    D = 0.5 * p.rho * p.duct_area * V2 * p.C_D * (1 - np.cos(2 * alpha))
    T = L * np.cos(theta) - D * np.sin(theta)
    Q = 0.7 * p.radius * (L * np.sin(theta) + D * np.cos(theta))
    return T, Q, np.sqrt(V2)


# ---------------------------------------------------------------------------------------
# The design calculator of the presets
# ---------------------------------------------------------------------------------------
#: The design figures of each preset (the reasoning is in the preset files' comments).
DESIGNS = {
    "tecnadyne-2010": dict(
        diameter=0.204,
        max_thrust=580.0,
        max_speed=160.0,
        alpha1=0.0204,
        inertia=2.7e-3,
        max_voltage=300.0,
        time_constant=0.1,
    ),
    "odin-27n": dict(
        diameter=0.10,
        max_thrust=27.0,
        max_speed=150.0,
        alpha1=0.010,
        inertia=6.3e-5,
        max_voltage=24.0,
        time_constant=0.1,
    ),
}


def from_design(
    name: str,
    *,
    diameter: float,
    max_thrust: float,
    max_speed: float,
    alpha1: float,
    inertia: float,
    max_voltage: float,
    pitch_ratio: float = 1.0,
    rho: float = 1025.0,
    emf_fraction: float = 0.75,
    voltage_fraction: float = 0.9,
    friction_fraction: float = 0.05,
    current_margin: float = 1.5,
    small_signal_time_constant: float = 0.1,
    fluid_length: float | None = None,
    time_constant: float = 0.1,
    notes: str = "",
) -> ThrusterParams:
    """Build consistent parameters from a few design figures (how the presets were made).

    Parameters
    ----------
    diameter
        Propeller diameter ``2 r`` [m]; the duct area is the disc ``pi r^2``.
    max_thrust, max_speed
        Rated thrust [N] at the rated speed [rad/s]: ``alpha_2 = F_max / Omega_max^2``;
        the efficiency ``eta`` is then solved from ``alpha_2 = rho A r^2 eta^2 tan^2 gamma``.
    alpha1
        Torque per thrust [m]; for a propeller with thrust and torque coefficients
        ``K_T``, ``K_Q`` at bollard pull, ``alpha_1 = D K_Q / K_T``.
    inertia
        Mechanical inertia [kg m^2]: rotor, propeller and the blades' added inertia.
        The water column entrained through the duct is added to it (below).
    fluid_length
        Effective length ``L_f`` [m] of the water column accelerated with the propeller
        (default ``2 D``). In steady state the column moves at
        ``u_p = eta r tan(gamma) Omega`` (from ``T = rho A u_p^2 = alpha_2 Omega^2``);
        its kinetic energy ``1/2 rho A L_f u_p^2`` is lumped into the shaft inertia as
        ``rho A L_f (eta r tan gamma)^2``: the quasi-steady version of the fluid
        momentum state of Healey et al., who fit that length to measurements.
    max_voltage
        Supply voltage [V].
    pitch_ratio
        ``P / D``; the mean pitch angle is taken at 0.7 r:
        ``tan gamma = P / (2 pi 0.7 r)``.
    rho
        Water density [kg/m^3] (sea water).
    emf_fraction
        Back emf at the rated speed as a fraction of ``max_voltage``: sets
        ``K_emf = emf_fraction V_max / Omega_max``, and ``K_t = K_emf`` (SI units, ideal
        permanent-magnet motor).
    voltage_fraction
        Steady voltage at the rated point as a fraction of ``max_voltage``: sets
        ``R_m`` from ``V = R_m i + K_emf Omega``.
    friction_fraction
        Friction torque at the rated speed as a fraction of the propeller torque.
    current_margin
        ``max_current`` = margin x steady current at the rated point.
    small_signal_time_constant
        ``I / K_fb`` [s]: the speed loop's time constant near zero speed.
    time_constant
        First-order equivalent time constant [s].
    """
    r = 0.5 * diameter
    area = math.pi * r**2
    pitch = math.atan(pitch_ratio * diameter / (2.0 * math.pi * 0.7 * r))
    alpha2 = max_thrust / max_speed**2
    eta = math.sqrt(alpha2 / (rho * area * r**2 * math.tan(pitch) ** 2))
    L_f = 2.0 * diameter if fluid_length is None else fluid_length
    inertia = inertia + rho * area * L_f * (eta * r * math.tan(pitch)) ** 2
    q_max = alpha1 * max_thrust
    friction = friction_fraction * q_max / max_speed
    k_emf = emf_fraction * max_voltage / max_speed
    i_rated = (q_max + friction * max_speed) / k_emf
    resistance = (voltage_fraction - emf_fraction) * max_voltage / i_rated
    return ThrusterParams(
        name=name,
        rho=rho,
        radius=r,
        duct_area=area,
        efficiency=eta,
        pitch=pitch,
        alpha1=alpha1,
        torque_constant=k_emf,
        friction=friction,
        feedback_gain=inertia / small_signal_time_constant,
        inertia=inertia,
        resistance=resistance,
        emf_constant=k_emf,
        max_current=current_margin * i_rated,
        max_voltage=max_voltage,
        max_thrust=max_thrust,
        time_constant=time_constant,
        notes=notes,
    )


# ---------------------------------------------------------------------------------------
# Analysis helpers
# ---------------------------------------------------------------------------------------
def _vec(value: Any, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()


def rise_time(
    m: HealeyThruster,
    F_cmd: Any,
    *,
    level: float = 1.0 - math.exp(-1.0),
    dt: float = 1e-3,
    t_max: float = 3.0,
    u_a: Any = 0.0,
) -> np.ndarray:
    """Time [s] for the thrust to reach ``level`` of its steady value, from rest.

    The thrust is sampled every ``dt`` along an RK4 simulation of a step command and
    the crossing is interpolated linearly. Returns ``(n,)``; ``nan`` where the level is
    not reached within ``t_max``.
    """
    F = _vec(F_cmd, m.n)
    u = _vec(u_a, m.n)
    target = level * m.steady_state(F, u).thrust  # (n,)
    N = math.ceil(t_max / dt)
    U = np.tile(u, (N + 1, 1))
    x, _, _ = m.simulate(np.tile(F, (N, 1)), dt, u_a=U[:-1])
    thrust = np.asarray(m.thrust_power.map(N + 1)(x.T, np.tile(F, (N + 1, 1)).T, U.T)[0])
    thrust = thrust.T  # (N+1, n)
    t = dt * np.arange(N + 1)
    out = np.full(m.n, np.nan)
    for j in range(m.n):
        if target[j] == 0.0:
            continue
        y = thrust[:, j] / target[j]  # reaches 1 at the level crossing
        idx = np.flatnonzero(y >= 1.0)
        if idx.size and idx[0] > 0:
            k = idx[0]
            out[j] = t[k - 1] + (1.0 - y[k - 1]) / (y[k] - y[k - 1]) * dt
    return out


def max_stable_dt(m: HealeyThruster) -> float:
    """A step [s] below the RK4 stability limit ``2.78 / |lambda|``, ``lambda`` the
    steepest ``d Omega_dot / d Omega`` over ``|Omega| <= 1.2 Omega_max``, ``|F| <= F_max``.
    """
    jac = m.functions["healey_rhs_domega"]
    worst = 0.0
    for s in np.linspace(-1.2, 1.2, 25):
        for fr in np.linspace(-1.0, 1.0, 9):
            Om = np.array([s * p.max_speed for p in m.params])
            F = np.array([fr * p.max_thrust for p in m.params])
            d = np.asarray(jac(Om, F, np.zeros(m.n)), dtype=float).ravel()
            worst = max(worst, float(np.max(np.abs(d))))
    return 2.78 / worst


def exact_solution(m: FirstOrderThruster, F0: Any, F_cmd: Any, t: Any) -> np.ndarray:
    """``F(t) = F_cmd + (F0 - F_cmd) exp(-t / T)`` [N] for a constant command;
    ``t`` scalar -> ``(n,)``, ``t`` of shape ``(N,)`` -> ``(N, n)``."""
    F0 = _vec(F0, m.n)
    F_cmd = _vec(F_cmd, m.n)
    t = np.asarray(t, dtype=float)
    decay = np.exp(-t[..., None] / m.time_constant)
    return F_cmd + (F0 - F_cmd) * decay

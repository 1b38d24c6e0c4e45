"""The equations of the Healey et al. (1995) thruster model as CasADi expressions.

:class:`~models.thrusters.healey.HealeyThruster` turns them into its Functions (state,
outputs, RK4 step) and numpy methods; here is the physics, for ``n`` thrusters at once
(every parameter an (n,) column).

Healey model (paper eqs. 44-49, corrected)
------------------------------------------
Per thruster, with the propeller speed ``Omega`` [rad/s] as the only state, the commanded
thrust ``F`` [N] and the ambient axial inflow ``u`` [m/s] as inputs:

.. math::

    \\alpha_2 &= \\rho A r^2 \\eta^2 \\tan^2\\gamma                      \\\\
    \\Omega_r &= \\alpha_2^{-1/2}\\,\\mathrm{sign}(F)\\,|F|^{1/2}          \\quad (44)\\\\
    i_{cmd}   &= K_t^{-1}\\,[\\alpha_1 F + K_f \\Omega_r
                 + K_{fb} (\\Omega_r - \\Omega)]                           \\quad (45')\\\\
    i_m       &= \\mathrm{clip}(i_{cmd},\\, i_{lo}(\\Omega),\\, i_{hi}(\\Omega))   \\\\
    I \\dot\\Omega &= K_t i_m - K_f \\Omega - Q                          \\quad (46)\\\\
    V_m       &= R_m i_m + K_{emf} \\Omega                               \\quad (47)\\\\
    Q         &= 0.7 r\\,(L \\sin\\theta + D \\cos\\theta)                 \\quad (48)\\\\
    F_{act}   &= L \\cos\\theta - D \\sin\\theta                          \\quad (49)

with the blade-element inflow of Healey et al.: tangential speed ``a = 0.7 r Omega`` and
axial speed ``u``, ``V^2 = a^2 + u^2``, inflow angle ``theta = atan2(u, a)``, angle of
attack ``alpha = gamma - theta`` and the four-quadrant sinusoidal coefficients

.. math::

    L = \\tfrac12 \\rho A V^2 C_{L}\\sin 2\\alpha, \\qquad
    D = \\tfrac12 \\rho A V^2 C_{D}(1 - \\cos 2\\alpha).

The same inflow angle ``beta = atan2(Va, 0.7 omega r)`` and ``V_0.7^2 = Va^2 +
(0.7 omega r)^2`` are used by public four-quadrant propeller codes (e.g. NTNU-MCS
MarPowSim, ``getPropellerTQ.m``). ``L V^2 sin 2 alpha`` and ``V^2 (1 - cos 2 alpha)`` are
polynomials in ``(a, u)`` (double-angle identities), so no ``atan2`` is evaluated and the
model is smooth everywhere except at ``V = 0``, see *Smoothing*.

Corrections to the OCR'd equations (documented deviations)
----------------------------------------------------------
* Eq. (45) reads ``i_m = K_t^-1 alpha_1 F_td + K_f^-1 K_fb (Omega - Omega_r)``. With that
  sign, a propeller slower than its reference gets *less* current and the speed loop is
  unstable (positive feedback); ``K_f^-1 K_fb Omega`` is also not a current. We use
  ``K_t^-1 K_fb (Omega_r - Omega)`` with ``K_fb`` a torque-per-speed gain [N m s/rad].
* We add the friction feed-forward ``K_f Omega_r`` (switch: ``friction_feedforward``).
  With it, and blade coefficients consistent with ``alpha_1`` and ``alpha_2`` (see
  :meth:`~models.thrusters.ThrusterParams.consistent_blade_coefficients`, the default),
  ``Omega = Omega_r`` is exactly the equilibrium at ``u = 0`` and the delivered thrust
  equals the command (up to the smoothing below). Without it the equilibrium speed is
  low by about ``K_f Omega_r / (K_fb + K_f + 2 alpha_1 alpha_2 Omega_r)``.
* Eq. (46) reads ``I^-1 [K_t - i_m - ...]``: the OCR dropped the product ``K_t i_m``.
* Eq. (48) reads ``0.7 r L sin(theta) + D cos(theta)``: the lever ``0.7 r`` multiplies
  both terms (the torque of the blade force about the shaft).
* The drive limits the current to ``+-max_current`` and to what the supply voltage allows,
  ``(+-max_voltage - K_emf Omega) / R_m``. The paper gives no limit; a real drive has one.

Smoothing (for the simulator's and the NLP's derivatives)
---------------------------------------------------------
* ``|F|^{1/2} sign(F)`` in (44) becomes ``F (F^2 + eps_F^2)^{-1/4}``: odd, C-infinity,
  slope ``(alpha_2 eps_F)^{-1/2}`` at 0, relative error ``eps_F^2 / (4 F^2)``.
* ``cos(theta) = a / V`` and ``sin(theta) = u / V`` use ``V_s = sqrt(a^2 + u^2 + eps_v^2)``:
  at ``u = 0`` thrust is ``alpha_2 Omega^3 (0.7 r)/V_s`` instead of ``alpha_2 Omega|Omega|``,
  relative error ``eps_v^2 / (2 a^2)``.
* ``clip(x, lo, hi) = x - ramp(x - hi) + ramp(lo - x)`` with the soft ramp
  ``ramp(z) = (z + sqrt(z^2 + eps_i^2)) / 2`` (error ``eps_i^2 / (4 |z|)`` away from the
  limit, exactly odd), and ``min``/``max`` of two limits by
  ``(a + b -+ sqrt((a - b)^2 + eps_i^2)) / 2``.
The defaults (``eps_F = 1e-4 max_thrust``, ``eps_v = 1e-3 * 0.7 r Omega_max``,
``eps_i = 0.02 max_current``) keep the steady-state thrust error (at ``u = 0``) below
3e-4 of the command for ``1 % <= |F| / F_max <= 1`` and below 3e-4 ``F_max`` for all
``|F| <= F_max`` (measured in the tests: 2.1e-4 for both presets). Below about
``eps_F`` the delivered thrust falls to ``~F^2 / eps_F`` (a dead band of 0.06 N for the
580 N thruster).

Drive limits: commands beyond ``max_thrust`` saturate where the current or voltage limit
binds; for the presets the voltage limit binds first, near 1.2 ``max_thrust``.

Speed limit (``ThrusterParams.thrust_limits``, the simulator sets the robot's limits):
the drive saturates the **propeller speed** at ``Omega_hi(u) > 0`` (``Omega_lo(u) < 0``),
where the blade delivers exactly the limit at the present inflow, ``F_act(Omega_hi, u) =
hi`` (2 chord steps from the root of its expansion to second order in ``u``). A
governor caps the current at what holds the speed plus a pull back to the limit,
``i_m' = softmin(i_m, [K_f Omega + Q + K_g (Omega_hi(u) - Omega)] / K_t)``, ``K_g = I /
(0.05 T_c)`` (20 times faster than the thrust loop; the soft minimum, of width ``0.1
eps_i``, errs low). In steady state ``F_act <= hi`` exactly; while the inflow changes the
speed lags ``Omega_hi(u(t))`` by ``0.05 T_c``, so ``F_act`` can pass ``hi`` by about
``0.05 T_c |dF_act/du| |du/dt|`` (0.1 % of 400 N at 1 m/s^2 of the vehicle accelerating
against the thrust). RK4 stays stable up to a step of ~0.014 s with the limit (~0.06 s
without). Why the speed and not the voltage: the overshoot comes from the inflow at
unchanged speed. A thruster moving against its own thrust gives more thrust at the same
speed (tecnadyne-2010 at the speed of 400 N: +2.1 % at ``u_a = -0.1`` m/s, +11 % at -0.5
m/s) while its voltage barely moves (218.2 V at ``u_a = 0``, 216.8 V at -0.5 m/s), so a
voltage cap set for the limit never binds, nor does a fixed speed cap ``sqrt(hi /
alpha_2)`` (the commanded speed is already under it); only a speed limit that knows the
advance speed (the vehicle's velocity, as a DVL gives it) keeps ``F_act <= hi``. Without
``thrust_limits`` (default) the model is the paper's.

References
----------
Healey, Rock, Cody, Miles, Brown (1995), "Toward an improved understanding of thruster
dynamics for underwater vehicles", IEEE J. Oceanic Eng. 20(4), 354-361.
Podder & Sarkar, "Unified dynamics-based motion planning ..." (the seed paper), sec. 7.2.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from models.thrusters.params import ThrusterParams

__all__ = ["HealeyTerms"]

#: Iterations for the limit speed ``Omega_hi(u)`` from the root of its expansion to second
#: order in ``u`` (exact residual, the expansion's slope): relative thrust error after
#: them at 30-100 % of ``max_thrust``: 7e-6 for tecnadyne-2010 at ``|u_a| <= 2`` m/s,
#: 2e-5 for odin-27n at ``|u_a| <= 1`` m/s (a third step costs 15 % more plant time).
_LIMIT_STEPS = 2
#: Time constant of the speed limiter as a fraction of the thruster's ``time_constant``.
_GOVERNOR_FRACTION = 0.05
#: Width of the speed limiter's soft minimum as a fraction of ``eps_i`` (its error, up to
#: half the width, costs 0.05 % of the limit thrust at ``u = 0``).
_GOVERNOR_SMOOTHING = 0.1


#: The parameters every expression reads, one (n,) column each.
_KEYS = (
    "rho",
    "radius",
    "duct_area",
    "pitch",
    "alpha1",
    "alpha2",
    "torque_constant",
    "friction",
    "feedback_gain",
    "inertia",
    "resistance",
    "emf_constant",
    "max_current",
    "max_voltage",
    "C_L",
    "C_D",
    "eps_F",
    "eps_v",
    "eps_i",
    "time_constant",
)


# Smooth primitives (CasADi), see *Smoothing* above.
def _soft_ramp(z: Any, eps: Any) -> Any:
    """``max(z, 0)`` smoothed: ``(z + sqrt(z^2 + eps^2)) / 2``."""
    return 0.5 * (z + ca.sqrt(z**2 + eps**2))


def _soft_min(a: Any, b: Any, eps: Any) -> Any:
    return 0.5 * (a + b - ca.sqrt((a - b) ** 2 + eps**2))


def _soft_max(a: Any, b: Any, eps: Any) -> Any:
    return 0.5 * (a + b + ca.sqrt((a - b) ** 2 + eps**2))


def _soft_clip(x: Any, lo: Any, hi: Any, eps: Any) -> Any:
    """``clip(x, lo, hi)`` smoothed; odd: ``-clip(-x, -hi, -lo) = clip(x, lo, hi)``."""
    return x - _soft_ramp(x - hi, eps) + _soft_ramp(lo - x, eps)


class HealeyTerms:
    """The model's expressions (module docstring) for the thrusters ``params``.

    Attributes
    ----------
    c : dict of casadi.DM
        Every parameter of :data:`_KEYS` as an (n,) column, and ``"ff"`` (1 where the
        friction feed-forward is on).
    """

    def __init__(self, params: Sequence[ThrusterParams]) -> None:
        self.params = tuple(params)
        c = {key: self._column(key) for key in _KEYS}
        c["ff"] = ca.DM([1.0 if p.friction_feedforward else 0.0 for p in self.params])
        self.c = c

    def _column(self, key: str) -> ca.DM:
        return ca.DM(np.array([float(getattr(p, key)) for p in self.params]))

    def reference_speed(self, F: Any) -> Any:
        """Eq. 44, smoothed: ``Omega_r = F / sqrt(alpha_2 sqrt(F^2 + eps_F^2))``."""
        c = self.c
        return F / ca.sqrt(c["alpha2"] * ca.sqrt(F**2 + c["eps_F"] ** 2))

    def current(
        self, Omega: Any, F: Any, Omega_r: Any, governor: tuple[Any, Any] | None = None
    ) -> Any:
        """Eq. 45 (corrected) and the drive's current and voltage limits; ``governor``:
        the speed limiter's ``(i_lo, i_hi)`` [A] (see :meth:`speed_limit_bounds`)."""
        c = self.c
        torque_cmd = (
            c["alpha1"] * F
            + c["ff"] * c["friction"] * Omega_r
            + c["feedback_gain"] * (Omega_r - Omega)
        )
        i_cmd = torque_cmd / c["torque_constant"]
        eps = c["eps_i"]
        emf = c["emf_constant"] * Omega
        i_hi = _soft_min(c["max_current"], (c["max_voltage"] - emf) / c["resistance"], eps)
        i_lo = _soft_max(-c["max_current"], (-c["max_voltage"] - emf) / c["resistance"], eps)
        i_m = _soft_clip(i_cmd, i_lo, i_hi, eps)
        if governor is not None:
            on_lo, on_hi = self.governed_sides()
            gov_lo, gov_hi = governor
            eg = _GOVERNOR_SMOOTHING * eps
            i_m = on_hi * _soft_min(i_m, gov_hi, eg) + (1.0 - on_hi) * i_m
            i_m = on_lo * _soft_max(i_m, gov_lo, eg) + (1.0 - on_lo) * i_m
        return i_m

    def governed_sides(self) -> tuple[ca.DM, ca.DM]:
        """0/1 per thruster: is the speed limited on the negative / positive side?"""
        lims = [p.thrust_limits for p in self.params]
        on_lo = [1.0 if lim is not None and lim[0] < 0.0 else 0.0 for lim in lims]
        on_hi = [1.0 if lim is not None and lim[1] > 0.0 else 0.0 for lim in lims]
        return ca.DM(on_lo), ca.DM(on_hi)

    def speed_limit_bounds(self, Omega: Any, u: Any, Q: Any) -> tuple[Any, Any] | None:
        """The speed limiter's current bounds ``(i_lo, i_hi)`` [A] (module docstring,
        *Speed limit*), or ``None`` when no thruster has ``thrust_limits``."""
        lims = [p.thrust_limits for p in self.params]
        if all(lim is None for lim in lims):
            return None
        c = self.c
        # A side without a limit gets a harmless target (max_thrust) and weight 0.
        F_max = [p.max_thrust for p in self.params]
        sides = (
            [lim[0] if lim and lim[0] < 0.0 else -f for lim, f in zip(lims, F_max)],
            [lim[1] if lim and lim[1] > 0.0 else f for lim, f in zip(lims, F_max)],
        )
        hold = c["friction"] * Omega + Q  # torque that holds the present speed   [N m]
        K_g = c["inertia"] / (_GOVERNOR_FRACTION * c["time_constant"])  # [N m s/rad]
        # F_act = A a^2 - B a u - C u^2 + O(u^3 / a), a = 0.7 r Omega (expanding 1 / V)
        r07 = 0.7 * c["radius"]
        q = 0.5 * c["rho"] * c["duct_area"]
        s2g, c2g = ca.sin(2.0 * c["pitch"]), ca.cos(2.0 * c["pitch"])
        A = q * c["C_L"] * s2g
        B = q * (2.0 * c["C_L"] * c2g + c["C_D"] * (1.0 - c2g))
        C = q * s2g * (1.5 * c["C_L"] - 2.0 * c["C_D"])
        bounds = []
        for side in sides:
            F_lim = ca.DM(side)
            sg = ca.sign(F_lim)  # F_act is odd in (Omega, u): solve for |F_lim| at sg u
            us, F_abs = sg * u, sg * F_lim
            a = (B * us + ca.sqrt(B**2 * us**2 + 4.0 * A * (C * us**2 + F_abs))) / (2.0 * A)
            for _ in range(_LIMIT_STEPS):  # the exact residual, the expansion's slope
                T_k = sg * self.blade(sg * a / r07, u)[0]
                a = a - (T_k - F_abs) / (2.0 * A * a - B * us)
            bounds.append((hold + K_g * (sg * a / r07 - Omega)) / c["torque_constant"])
        return bounds[0], bounds[1]

    def blade(self, Omega: Any, u: Any) -> tuple[Any, Any]:
        """Eqs. 48-49 with the four-quadrant sinusoidal lift and drag (module docstring)."""
        c = self.c
        r07 = 0.7 * c["radius"]
        a = r07 * Omega  # tangential speed of the blade section at 0.7 r   [m/s]
        V2 = a**2 + u**2
        V_s = ca.sqrt(V2 + c["eps_v"] ** 2)
        s2g = ca.sin(2.0 * c["pitch"])
        c2g = ca.cos(2.0 * c["pitch"])
        q = 0.5 * c["rho"] * c["duct_area"]
        # V^2 sin(2 alpha) and V^2 (1 - cos(2 alpha)), alpha = gamma - theta, theta = atan2(u, a)
        V2_sin2a = s2g * (a**2 - u**2) - c2g * 2.0 * a * u
        V2_1mcos2a = V2 - (c2g * (a**2 - u**2) + s2g * 2.0 * a * u)
        L = q * c["C_L"] * V2_sin2a
        D = q * c["C_D"] * V2_1mcos2a
        T = (L * a - D * u) / V_s  # L cos(theta) - D sin(theta)
        Q = r07 * (L * u + D * a) / V_s  # 0.7 r (L sin(theta) + D cos(theta))
        return T, Q

"""Ocean currents: the water's motion seen from a body, and the terms it adds to the dynamics.

The current is irrotational and uniform: the water translates with ``v_c`` (NED, m/s) and
does not rotate. The equations of motion follow the relative-velocity formulation of
Fossen (*Handbook of Marine Craft Hydrodynamics and Motion Control*, 2011, ch. 8 "ocean
currents" and ch. 10; 2nd ed. 2021, ch. 10; and Fossen, MCMC 2012, "How to incorporate
wind, waves and ocean currents in the marine craft equations of motion"), applied to every
body of the chain:

.. math::
    M_{RB}\\dot\\nu + C_{RB}(\\nu)\\nu
    + M_A\\dot\\nu_r + C_A(\\nu_r)\\nu_r + D(\\nu_r)\\nu_r + g(\\eta) = \\tau,
    \\qquad \\nu_r = \\nu - \\nu_c,\\quad
    \\nu_c = \\begin{bmatrix} R^\\top v_c \\\\ 0 \\end{bmatrix}

* rigid-body terms in the absolute velocity ``nu``;
* hydrodynamic terms (added-mass inertia, added-mass Coriolis and Munk moment, the
  vehicle's damping, each link's strip drag) in the velocity ``nu_r`` of the body
  *relative to the water*, each body at its own relative velocity;
* restoring forces unchanged.

**The constant-current derivative in the body frame.** ``v_c`` is constant in NED, but
its body-frame coordinates ``v_c^b = R^T v_c`` turn with the body:
``d/dt (R^T v_c) = (R S(omega))^T v_c = -S(omega) v_c^b``, so

.. math::
    \\dot\\nu_c = \\begin{bmatrix} -S(\\omega)\\, v_c^b \\\\ 0 \\end{bmatrix},
    \\qquad \\dot\\nu_r = \\dot\\nu + \\begin{bmatrix} \\omega \\times v_c^b \\\\ 0
    \\end{bmatrix}

(Fossen's irrotational constant current). With ``nu_dot`` the body's own acceleration, the
added-mass inertia of the water is ``M_A nu_dot_r = M_A nu_dot - M_A nu_dot_c``: the
second part depends on the state only and goes into the bias terms.

In the spatial (6-D, ``[linear; angular]``) algebra of :mod:`models.spatial`, a body with
velocity ``v`` and water velocity ``d = [v_c^b; 0]`` in its coordinates feels, besides its
still-water added-mass force ``I_A a + v x* I_A v``, the current's terms

.. math::
    I_A (a_r - a) + v_r \\times^* I_A v_r - v \\times^* I_A v
    = I_A \\begin{bmatrix} \\omega \\times v_c^b \\\\ 0 \\end{bmatrix}
      - v \\times^* (I_A d) - d \\times^* (I_A v_r),
    \\qquad v_r = v - d

(:func:`added_mass_current_terms`). They are written as an addition to the still-water
terms that vanishes identically at ``v_c = 0``, so a zero current reproduces the
still-water numbers bit for bit.

A current that varies in time is treated as quasi-steady (Fossen's assumption for slowly
varying currents): the dynamics take ``v_c(t)`` at each instant, and the terms in
``dv_c/dt`` (the Froude-Krylov force ``rho V dv_c/dt`` and ``M_A R^T dv_c/dt``) are left
out; :class:`CurrentProfile` is a piecewise-linear ``v_c(t)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.errors import InvalidRequestError
from models.interpolation import interp_columns
from models.spatial import cross_force

__all__ = [
    "MAX_CURRENT_SPEED",
    "CurrentProfile",
    "added_mass_current_terms",
    "water_velocity",
]

#: Largest current speed accepted anywhere [m/s] (the fastest tidal races run at ~5 m/s).
MAX_CURRENT_SPEED = 5.0


def water_velocity(R_body_to_ned, v_c_ned):
    """``d = [R^T v_c; 0]``: the water's spatial velocity in a body's coordinates (6,)."""
    return ca.vertcat(ca.mtimes(R_body_to_ned.T, v_c_ned), ca.SX.zeros(3))


def added_mass_current_terms(I_A: np.ndarray, v, d):
    """What a current adds to a body's added-mass force (6,), see the module docstring.

    Parameters
    ----------
    I_A
        (6, 6) added-mass matrix about the body frame's origin [kg, kg m, kg m^2].
    v
        (6,) the body's spatial velocity ``[v_lin; omega]`` in its coordinates [m/s, rad/s].
    d
        (6,) the water's velocity in the same coordinates, :func:`water_velocity`.
    """
    IA = ca.DM(I_A)
    omega, d_lin = v[3:6], d[0:3]
    v_r = v - d
    return (
        ca.mtimes(IA, ca.vertcat(ca.cross(omega, d_lin), ca.SX.zeros(3)))
        - cross_force(v, ca.mtimes(IA, d))
        - cross_force(d, ca.mtimes(IA, v_r))
    )


@dataclass(frozen=True)
class CurrentProfile:
    """A current ``v_c(t)`` (NED, m/s), piecewise linear between its knots, held constant
    before the first and after the last. Make one with :meth:`of` or :meth:`constant`.

    Attributes
    ----------
    times
        (k,) increasing knot times [s] (one knot: a constant current), read-only.
    values
        (k, 3) the current at the knots, NED [m/s], each at most
        :data:`MAX_CURRENT_SPEED`, read-only.
    """

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t, v = self.times, self.values
        if not (isinstance(t, np.ndarray) and isinstance(v, np.ndarray)):
            raise TypeError("CurrentProfile: use CurrentProfile.of(times, values)")
        if t.ndim != 1 or v.shape != (len(t), 3) or len(t) == 0:
            raise InvalidRequestError(
                f"current: needs as many knot times as (3,) values, got {list(t.shape)} and "
                f"{list(v.shape)}",
                field="current",
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))) or np.any(np.diff(t) <= 0):
            raise InvalidRequestError(
                "current: knot times must be finite and increasing, values finite",
                field="current",
            )
        speed = float(np.linalg.norm(v, axis=1).max())
        if speed > MAX_CURRENT_SPEED:
            raise InvalidRequestError(
                f"current: speed {speed:.4g} m/s is outside [0, {MAX_CURRENT_SPEED:g}] m/s",
                field="current",
            )

    @classmethod
    def of(cls, times: object, values: object) -> CurrentProfile:
        """The profile through ``values`` (k, 3) [m/s] at ``times`` (k,) [s]."""
        t = np.array(np.atleast_1d(np.asarray(times, dtype=float)))
        v = np.array(np.asarray(values, dtype=float).reshape(-1, 3))
        t.setflags(write=False)
        v.setflags(write=False)
        return cls(t, v)

    @classmethod
    def constant(cls, v_c: object = None) -> CurrentProfile:
        """The constant current ``v_c`` (3,) (NED, m/s; None: still water)."""
        return cls.of([0.0], np.zeros(3) if v_c is None else v_c)

    @property
    def is_still(self) -> bool:
        """True when the water is at rest at every time."""
        return not np.any(self.values)

    def at(self, t: np.ndarray | float) -> np.ndarray:
        """``v_c(t)`` [m/s]: (len(t), 3), or (3,) for a scalar ``t`` [s]."""
        tt = np.asarray(t, dtype=float)
        out = interp_columns(self.times, self.values, tt.ravel())
        return out[0] if tt.ndim == 0 else out

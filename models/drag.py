"""Drag of the bodies as CasADi expressions: the vehicle's damping and each link's strips.

Both take the body's spatial velocity ``v = [v_lin; omega]`` in its own coordinates
(relative to the water when there is a current, :mod:`models.currents`) and return the
drag wrench ``[F; M]`` about the body frame's origin [N, N m]. ``|x|`` is smoothed to
``sqrt(x^2 + eps^2)`` (``eps`` [m/s], the dynamics' ``drag_smoothing``), which keeps
the drag dissipative and differentiable at rest.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from models.robot import Link, Vehicle

__all__ = ["GAUSS_POINTS", "link_drag", "vehicle_drag"]

#: Gauss-Legendre points along a link for its strip drag.
GAUSS_POINTS = 5


def _sabs(x, eps: float):
    return ca.sqrt(x * x + eps**2)


def vehicle_drag(vehicle: Vehicle, v, eps: float):
    """``-(D_l v + D_q |v| v)`` (6,): the robot file's linear damping matrix and quadratic
    damping vector [N s/m, N s^2/m^2 and the moment units]."""
    Dl = ca.DM(np.asarray(vehicle.linear_damping))
    Dq = ca.DM(np.asarray(vehicle.quadratic_damping))
    return -(ca.mtimes(Dl, v) + Dq * _sabs(v, eps) * v)


def link_drag(link: Link, rho: float, v, eps: float):
    """Strip-theory drag on a cylinder along its frame's x axis, from 0 to its length (6,).

    Normal drag ``-1/2 rho C_n 2R |v_n| v_n`` per unit length at every strip (``v_n`` the
    strip's velocity normal to the axis), integrated with :data:`GAUSS_POINTS`
    Gauss-Legendre points; axial drag ``-1/2 rho C_a pi R^2 |v_x| v_x`` on the end area.
    ``rho`` is the water density [kg/m^3].
    """
    L, R = link.length, link.radius
    xg, wg = np.polynomial.legendre.leggauss(GAUSS_POINTS)
    s_pts, s_w = 0.5 * L * (xg + 1.0), 0.5 * L * wg
    vl, w = v[0:3], v[3:6]
    F = ca.SX.zeros(3)
    Mo = ca.SX.zeros(3)
    k_n = 0.5 * rho * link.normal_drag_coefficient * 2.0 * R
    for s, ws in zip(s_pts, s_w):
        r = ca.DM([s, 0.0, 0.0])
        vp = vl + ca.cross(w, r)
        vn = ca.vertcat(0, vp[1], vp[2])
        speed = ca.sqrt(vp[1] ** 2 + vp[2] ** 2 + eps**2)
        dF = -k_n * speed * vn * ws
        F = F + dF
        Mo = Mo + ca.cross(r, dF)
    k_a = 0.5 * rho * link.axial_drag_coefficient * np.pi * R**2
    F = F + ca.vertcat(-k_a * _sabs(vl[0], eps) * vl[0], 0, 0)
    return ca.vertcat(F, Mo)

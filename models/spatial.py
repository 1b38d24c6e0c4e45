"""Spatial (6-D) algebra in the ``[linear; angular]`` ordering, for CasADi SX and numpy.

Motion vectors ``v = [v_lin; omega]``, force vectors ``f = [F; M]``, both in the
coordinates of one frame, about its origin (Fossen's ordering; Pinocchio's too).

.. math::
    v \\times m = \\begin{bmatrix} S(\\omega) & S(v) \\\\ 0 & S(\\omega) \\end{bmatrix} m,
    \\qquad
    v \\times^* f = \\begin{bmatrix} S(\\omega) & 0 \\\\ S(v) & S(\\omega) \\end{bmatrix} f

A child frame placed at ``p`` (parent coordinates) with rotation ``R`` (child axes in
parent coordinates) transforms motion parent -> child by
``X = [[R^T, -R^T S(p)], [0, R^T]]`` and force child -> parent by ``X^T``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = [
    "Rx",
    "Ry",
    "Rz",
    "axis_rotation",
    "cross_force",
    "cross_motion",
    "euler_rates_matrix",
    "force_to_parent",
    "motion_to_child",
    "rpy_matrix",
    "skew",
    "spatial_inertia",
    "wrap_angle",
]


def skew(v):
    """``S(v)`` with ``S(v) x = v x x`` (3x3, SX)."""
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def Rx(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def Ry(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def Rz(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rpy_matrix(roll, pitch, yaw):
    """ZYX Euler / fixed-axis RPY: ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (body -> NED)."""
    return ca.mtimes([Rz(yaw), Ry(pitch), Rx(roll)])


def axis_rotation(axis, angle):
    """Rodrigues: rotation by ``angle`` about the unit vector ``axis`` (numbers)."""
    a = ca.DM(axis) if not isinstance(axis, ca.SX | ca.MX) else axis
    K = skew(a)
    return ca.SX.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * ca.mtimes(K, K)


def cross_motion(v, m):
    """``v x m`` for motion vectors."""
    vl, w = v[0:3], v[3:6]
    ml, mw = m[0:3], m[3:6]
    return ca.vertcat(ca.cross(w, ml) + ca.cross(vl, mw), ca.cross(w, mw))


def cross_force(v, f):
    """``v x* f`` for a motion ``v`` and force ``f``."""
    vl, w = v[0:3], v[3:6]
    fl, fm = f[0:3], f[3:6]
    return ca.vertcat(ca.cross(w, fl), ca.cross(vl, fl) + ca.cross(w, fm))


def motion_to_child(R, p, m):
    """Transform motion ``m`` (parent coordinates) to the child frame ``(R, p)``."""
    ml, mw = m[0:3], m[3:6]
    Rt = R.T
    return ca.vertcat(ca.mtimes(Rt, ml - ca.cross(p, mw)), ca.mtimes(Rt, mw))


def force_to_parent(R, p, f):
    """Transform force ``f`` (child coordinates) to the parent frame."""
    Fp = ca.mtimes(R, f[0:3])
    return ca.vertcat(Fp, ca.cross(p, Fp) + ca.mtimes(R, f[3:6]))


def spatial_inertia(mass: float, r_cg: np.ndarray, inertia_cg: np.ndarray) -> np.ndarray:
    """6x6 rigid-body inertia about the frame origin, ``[linear; angular]`` ordering.

    ``[[m I, -m S(c)], [m S(c), I_c - m S(c) S(c)]]`` with ``c`` the centre of gravity.
    """
    c = np.asarray(r_cg, dtype=float)
    S = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
    I6 = np.zeros((6, 6))
    I6[:3, :3] = mass * np.eye(3)
    I6[:3, 3:] = -mass * S
    I6[3:, :3] = mass * S
    I6[3:, 3:] = np.asarray(inertia_cg) - mass * S @ S
    return I6


def euler_rates_matrix(phi, theta):
    """``J_2(Theta)``: body angular velocity -> ZYX Euler angle rates (paper eq. 4)."""
    sp, cp, tt, ct = ca.sin(phi), ca.cos(phi), ca.tan(theta), ca.cos(theta)
    return ca.vertcat(
        ca.horzcat(1, sp * tt, cp * tt),
        ca.horzcat(0, cp, -sp),
        ca.horzcat(0, sp / ct, cp / ct),
    )


def wrap_angle(angle):
    """``angle`` [rad] (numbers or arrays, numpy) wrapped into ``[-pi, pi]``: the same
    direction, the representative nearest 0 (a step of yaw from 3.1 to -3.1 is 0.08 rad,
    not -6.2)."""
    return np.angle(np.exp(1j * np.asarray(angle, dtype=float)))

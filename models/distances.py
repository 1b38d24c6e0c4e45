"""Distances between points and convex bodies, as CasADi SX expressions (smooth where the
NLP needs it); :mod:`models.geometry` assembles them into a robot's clearances.

* point to ellipsoid ``x^T A^-2 x = 1``: the exact distance outside (the root ``t`` of
  ``sum (a_i p_i / (t + a_i^2))^2 = 1`` by Newton from ``t_0 = max(|A p| - max(a)^2, 0)``,
  below the root, from where it converges monotonically because that function is convex
  and decreasing; Eberly, "Distance from a
  point to an ellipse, an ellipsoid, or a hyperellipsoid", 2013), and inside the lower
  bound ``(|A^-1 x| - 1) min(a)`` of the (negative) signed distance;
* point to segment: the clamped projection;
* convex body to box: the separating-axis gap along the box's face normals, combined by a
  smooth maximum shifted down by its largest error (``log(6) / beta``), so it never
  exceeds the true distance (it equals the exact distance when the closest feature of the
  box is a face);
* body support functions for the seabed: ellipsoid ``c . n + |A R^T n|``, box
  ``c . n + sum h_i |R^T n|_i``, capsule ``max(ends . n) + r``.
"""

from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

__all__ = [
    "EPS",
    "ellipsoid_distance",
    "ellipsoid_distance_bound",
    "norm_columns",
    "repeat_columns",
    "segment_distance",
    "softmax_lower",
]

#: Newton steps of the point-ellipsoid distance from the bracketing start below (8 reach
#: 1e-14 m on the presets' hulls, 12 reach 1e-6 m on a 2 x 1 x 0.3 m one; see the tests).
_NEWTON_STEPS = 12
#: Sharpness [1/m] of the smooth maximum over a box's face normals.
_BETA = 100.0
#: Floor [m] that keeps norms differentiable at 0.
EPS = 1e-12


# ----------------------------------------------------------------------- distances (SX)
# Every function takes points as the columns of a (3, K) matrix and returns (1, K): one
# expression per block of points, not per point, keeps the symbolic graphs small.


def repeat_columns(v: Any, K: int) -> Any:
    """A (3,) vector (numbers or SX) repeated into K columns."""
    col = ca.DM(np.asarray(v, dtype=float)) if isinstance(v, np.ndarray | list | tuple) else v
    return ca.repmat(col, 1, K)


def norm_columns(V: Any) -> Any:
    """Column norms of V (a smooth version: zero gradient at 0 is avoided by a 1e-12 m
    floor)."""
    return ca.sqrt(ca.sum1(V * V) + EPS**2) - EPS


def ellipsoid_distance(P: Any, a: np.ndarray) -> Any:
    """Signed distance [m] of the points ``P`` (3, K) (hull frame, centred) to the
    ellipsoid of semi-axes ``a``: exact outside, a lower bound of the depth inside."""
    a = np.asarray(a, dtype=float)
    K = P.shape[1]
    A, A2 = repeat_columns(a, K), repeat_columns(a**2, K)
    AP = A * P
    f = ca.sqrt(ca.sum1((P / A) ** 2) + EPS**2)
    # Newton on sum (a_i p_i / (t + a_i^2))^2 = 1 from t0 = |A p| - max(a)^2 (<= the root,
    # so the iteration increases monotonically to it)
    t = ca.fmax(ca.sqrt(ca.sum1(AP * AP)) - float(a.max() ** 2), 0)
    for _ in range(_NEWTON_STEPS):
        T = ca.repmat(t, 3, 1) + A2
        U = AP / T
        F = ca.sum1(U * U) - 1
        dF = -2 * ca.sum1(U * U / T)
        t = ca.fmax(t - F / dF, 0)
    Y = A2 * P / (ca.repmat(t, 3, 1) + A2)
    return ca.if_else(f >= 1, norm_columns(P - Y), (f - 1) * float(a.min()))


def ellipsoid_distance_bound(P: Any, a: np.ndarray) -> Any:
    """A lower bound [m] of the distance of the points ``P`` (3, K) to the ellipsoid ``a``
    (negative inside).

    With ``f(x) = |A^-1 x|`` (convex, ``f = 1`` on the surface), convexity gives
    ``1 = f(y) >= f(p) + grad f(p) . (y - p)`` for every surface point ``y``, so
    ``|p - y| >= (f(p) - 1) / |grad f(p)| = f (f - 1) / |A^-2 p|``. It is exact on the
    principal axes and to first order near the surface (within 14 % far away on the
    presets' hulls), and costs a few operations: the NLP's rows use it, the reports the
    exact :func:`ellipsoid_distance`.
    """
    a = np.asarray(a, dtype=float)
    K = P.shape[1]
    f = ca.sqrt(ca.sum1((P / repeat_columns(a, K)) ** 2) + EPS**2)
    g = ca.sqrt(ca.sum1((P / repeat_columns(a**2, K)) ** 2) + EPS**2)
    return f * (f - 1) / g


def segment_distance(P: Any, a: Any, b: Any) -> Any:
    """Distances [m] of the points ``P`` (3, K) to the segment ``a``-``b``."""
    K = P.shape[1]
    ab = b - a
    Pa = P - repeat_columns(a, K)
    s = ca.fmin(ca.fmax(ca.mtimes(ab.T, Pa) / (ca.sumsqr(ab) + EPS), 0), 1)
    return norm_columns(Pa - ca.mtimes(ab, s))


def softmax_lower(values: list[Any]) -> Any:
    """A smooth maximum that never exceeds the true maximum (LSE minus its error bound)."""
    x = ca.vertcat(*values)
    m = ca.mmax(x)
    return m + ca.log(ca.sum1(ca.exp(_BETA * (x - m)))) / _BETA - math.log(len(values)) / _BETA

"""Surfaces of bodies for drawings, in NED numbers [m] (numpy; no matplotlib here).

Grids ``(X, Y, Z)`` for :meth:`mpl_toolkits.mplot3d.Axes3D.plot_surface` (ellipsoids,
capsules, cylinders) and quadrilateral faces for boxes: what the drawings show of the
hull, the links (:mod:`planner.drawing.pose`) and the obstacle shapes
(:mod:`models.environment.shapes`, each its own ``surface``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_faces", "capsule_mesh", "cylinder_mesh", "ellipsoid_mesh", "yaw_matrix"]


def yaw_matrix(yaw: float) -> np.ndarray:
    """Rotation about NED z by ``yaw`` [rad]."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _frame(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors orthogonal to the unit ``axis`` and to each other."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(axis, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def ellipsoid_mesh(
    center: np.ndarray, R: np.ndarray, semi_axes: np.ndarray, n: int = 16
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X, Y, Z)`` grids (n, n) of the ellipsoid ``center + R diag(semi_axes) s``, ``s``
    on the unit sphere (NED [m])."""
    u = np.linspace(0.0, 2.0 * np.pi, n)
    v = np.linspace(0.0, np.pi, n)
    s = np.stack(
        [
            np.outer(np.cos(u), np.sin(v)),
            np.outer(np.sin(u), np.sin(v)),
            np.outer(np.ones(n), np.cos(v)),
        ],
        axis=-1,
    )  # (n, n, 3)
    P = np.asarray(center, dtype=float) + (s * np.asarray(semi_axes, dtype=float)) @ np.asarray(R).T
    return P[..., 0], P[..., 1], P[..., 2]


def capsule_mesh(
    a: np.ndarray, b: np.ndarray, radius: float, n: int = 12
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X, Y, Z)`` grids of the capsule (segment ``a``-``b`` inflated by ``radius``):
    a hemisphere at each end joined by the cylinder, one (n, 2 m) grid."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    axis = d / length if length > 1e-12 else np.array([1.0, 0.0, 0.0])
    e1, e2 = _frame(axis)
    m = max(n // 2, 3)
    theta = np.concatenate([np.linspace(0.0, np.pi / 2, m), np.linspace(np.pi / 2, np.pi, m)])
    offset = np.concatenate([np.zeros(m), np.full(m, length)])  # along the axis from a
    phi = np.linspace(0.0, 2.0 * np.pi, n)
    axial = offset - radius * np.cos(theta)  # (2m,)
    radial = radius * np.sin(theta)
    P = (
        a
        + axial[None, :, None] * axis
        + (radial[None, :, None] * np.cos(phi)[:, None, None]) * e1
        + (radial[None, :, None] * np.sin(phi)[:, None, None]) * e2
    )  # (n, 2m, 3)
    return P[..., 0], P[..., 1], P[..., 2]


def box_faces(center: np.ndarray, R: np.ndarray, half_extents: np.ndarray) -> np.ndarray:
    """(6, 4, 3) corner points of the six faces of the box ``center + R diag(h) c``,
    ``c`` in ``{-1, 1}^3`` (NED [m])."""
    h = np.asarray(half_extents, dtype=float)
    faces = []
    for axis in range(3):
        i, j = [k for k in range(3) if k != axis]
        for sign in (-1.0, 1.0):
            quad = []
            for si, sj in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                c = np.zeros(3)
                c[axis], c[i], c[j] = sign, si, sj
                quad.append(c * h)
            faces.append(quad)
    corners = np.array(faces)  # (6, 4, 3) in the box frame
    return np.asarray(center, dtype=float) + corners @ np.asarray(R).T


def cylinder_mesh(
    a: np.ndarray, b: np.ndarray, radius: float, n: int = 12, caps: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(X, Y, Z)`` grids of the cylinder of axis ``a``-``b`` and ``radius``: its side and,
    with ``caps``, its two flat ends, one (n, 4) grid ((n, 2) without the ends)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    axis = d / length if length > 1e-12 else np.array([1.0, 0.0, 0.0])
    e1, e2 = _frame(axis)
    if caps:
        axial = np.array([0.0, 0.0, length, length])
        radial = np.array([0.0, radius, radius, 0.0])
    else:
        axial, radial = np.array([0.0, length]), np.array([radius, radius])
    phi = np.linspace(0.0, 2.0 * np.pi, n)
    P = (
        a
        + axial[None, :, None] * axis
        + (radial[None, :, None] * np.cos(phi)[:, None, None]) * e1
        + (radial[None, :, None] * np.sin(phi)[:, None, None]) * e2
    )  # (n, 4 or 2, 3)
    return P[..., 0], P[..., 1], P[..., 2]

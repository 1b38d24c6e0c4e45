"""The robot's collision bodies as CasADi expressions: the hull and the link capsules.

* **Hull**: the ``[vehicle.collision]`` body of the robot file (``type = "ellipsoid"``
  with ``semi_axes``, ``"box"`` with ``half_extents``, ``"capsule"`` with ``length`` and
  ``radius`` along body x; ``center`` [m] in the body frame), by default the
  ``[vehicle.shape]`` ellipsoid (:func:`hull_shape`). Without either, the hull is not
  checked.
* **Links**: link ``i`` is the capsule of radius ``r_i`` around the segment from its joint
  (frame origin) to ``L_i`` along the link frame's +x axis
  (:meth:`models.kinematics.KinematicChain.link_axes`).

Both are :class:`models.environment.shapes.base.Body`: what an obstacle shape computes its
distances against (:class:`HullBody`, :class:`LinkBody`), in the coordinates of the frame
they are placed in (NED, or the body frame for the robot against itself).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from models.distances import (
    EPS,
    ellipsoid_distance,
    ellipsoid_distance_bound,
    norm_columns,
    repeat_columns,
    segment_distance,
)
from models.robot import HullShape, Robot

__all__ = ["HullBody", "HullShape", "LinkBody", "along", "hull_reach", "hull_shape"]


def hull_shape(robot: Robot) -> HullShape:
    """The robot's hull collision body (``robot.vehicle.collision``, else its ellipsoid)."""
    col = getattr(robot.vehicle, "collision", None)
    if col is not None:
        return col
    if robot.vehicle.semi_axes is not None:
        return HullShape("ellipsoid", np.asarray(robot.vehicle.semi_axes, dtype=float), np.zeros(3))
    return HullShape("none", np.zeros(3), np.zeros(3))


def hull_reach(hull: HullShape) -> float:
    """The largest distance [m] of a point of the hull from its centre (0: no hull)."""
    size = np.asarray(hull.size, dtype=float)
    if hull.kind == "ellipsoid":
        return float(size.max())
    if hull.kind == "capsule":  # [half_length, radius, radius]
        return float(size[0] + size[1])
    if hull.kind == "box":
        return float(np.linalg.norm(size))
    return 0.0


def along(a: Any, b: Any, s: np.ndarray) -> Any:
    """The points ``a + s_k (b - a)`` (3, K) of the segment ``a``-``b`` at ``s`` (K,)."""
    return ca.repmat(a, 1, len(s)) + ca.mtimes(b - a, ca.DM(s).T)


class HullBody:
    """The hull placed at ``(R_nb, p_nb)`` (body axes and origin in the frame's
    coordinates): exact point distances, or (not ``exact``) the conservative bound of
    :func:`models.distances.ellipsoid_distance_bound` for an ellipsoid; ``samples`` (K,)
    in ``[0, 1]`` along a segment for :meth:`segment_distance`."""

    name = "hull"

    def __init__(
        self, hull: HullShape, R_nb: Any, p_nb: Any, exact: bool, samples: np.ndarray
    ) -> None:
        self.hull, self.R_nb, self.p_nb = hull, R_nb, p_nb
        self.exact, self.samples = exact, samples
        self.reach = hull_reach(hull)

    @property
    def center(self) -> Any:
        """The hull's centre (3,)."""
        return self.p_nb + ca.mtimes(self.R_nb, ca.DM(self.hull.center))

    def distance(self, X: Any) -> Any:
        """Signed distances (1, K) [m] of the points ``X`` (3, K) to the hull (a lower
        bound if not ``exact``)."""
        h, K = self.hull, X.shape[1]
        R_nb, p_nb = self.R_nb, self.p_nb
        X = ca.mtimes(R_nb.T, X - repeat_columns(p_nb, K)) - repeat_columns(h.center, K)
        if h.kind == "ellipsoid":
            return (
                ellipsoid_distance(X, h.size) if self.exact else ellipsoid_distance_bound(X, h.size)
            )
        if h.kind == "capsule":
            half, r = float(h.size[0]), float(h.size[1])
            return segment_distance(X, ca.DM([-half, 0, 0]), ca.DM([half, 0, 0])) - r
        # box: exact signed distance (outside: norm of the excess; inside: largest excess)
        E = ca.fabs(X) - repeat_columns(h.size, K)
        inside = ca.fmin(ca.fmax(ca.fmax(E[0, :], E[1, :]), E[2, :]), 0)
        return norm_columns(ca.fmax(E, 0)) + inside

    def segment_distance(self, a: Any, b: Any) -> Any:
        """The hull's distances (1, K) to the samples of the segment ``a``-``b``."""
        return self.distance(along(a, b, self.samples))

    def support(self, n: Any) -> Any:
        """``max_{x in hull} n . x`` for a unit vector ``n``."""
        h, R_nb = self.hull, self.R_nb
        c = self.p_nb + ca.mtimes(R_nb, ca.DM(h.center))
        nb = ca.mtimes(R_nb.T, n)
        if h.kind == "ellipsoid":
            return ca.dot(c, n) + ca.sqrt(ca.sumsqr(ca.DM(h.size) * nb) + EPS**2) - EPS
        if h.kind == "capsule":
            half, r = float(h.size[0]), float(h.size[1])
            return ca.dot(c, n) + half * ca.fabs(nb[0]) + r
        return ca.dot(c, n) + ca.dot(ca.DM(h.size), ca.fabs(nb))

    def lowest(self, u: Any) -> Any:
        """``min_{x in hull} u . x``."""
        return -self.support(-u)

    def core(self) -> None:
        """None: the hull is not a capsule body for the shapes (it is any convex body)."""
        return None

    def curvature_radius(self) -> float:
        """Smallest radius of curvature of the hull surface [m] (0 for a box's edges)."""
        h = self.hull
        if h.kind == "ellipsoid":
            a = np.sort(np.asarray(h.size, dtype=float))
            return float(a[0] ** 2 / a[2])
        if h.kind == "capsule":
            return float(h.size[1])
        return 0.0


class LinkBody:
    """Link ``name``'s capsule: radius ``radius`` [m] about the segment ``a``-``b`` of
    ``length`` [m], sampled at ``samples`` (K,) in ``[0, 1]`` along it; ``exact``: the
    model's mode (its distances are exact either way)."""

    def __init__(
        self,
        name: str,
        a: Any,
        b: Any,
        radius: float,
        length: float,
        samples: np.ndarray,
        exact: bool = True,
    ) -> None:
        self.name, self.a, self.b, self.radius, self.samples = name, a, b, radius, samples
        self.reach, self.exact = 0.5 * float(length) + float(radius), exact
        self.spacing = float(length) * float(np.max(np.diff(samples), initial=0.0))

    @property
    def center(self) -> Any:
        """The axis' midpoint (3,)."""
        return 0.5 * (self.a + self.b)

    def distance(self, X: Any) -> Any:
        """Exact signed distances (1, K) [m] of the points ``X`` (3, K) to the capsule."""
        return segment_distance(X, self.a, self.b) - self.radius

    def segment_distance(self, a: Any, b: Any) -> Any:
        """Distances (1, K) of the capsule's axis samples to the segment ``a``-``b``,
        less its radius."""
        return segment_distance(along(self.a, self.b, self.samples), a, b) - self.radius

    def lowest(self, u: Any) -> Any:
        """``min u . x`` over the capsule: its lower end along ``u`` less its radius."""
        return ca.fmin(ca.dot(self.a, u), ca.dot(self.b, u)) - self.radius

    def core(self) -> tuple[Any, float, float]:
        """The axis samples (3, K), the radius and the largest spacing [m] of the
        samples."""
        return along(self.a, self.b, self.samples), self.radius, self.spacing

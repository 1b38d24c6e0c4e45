"""A cylinder: a pile, a riser, a jacket leg, a mooring line at close range.

``{"cylinder": {"point": [x, y, z], "axis": [ax, ay, az], "radius": r, "length": L}}``
(NED [m]): the points within ``radius`` of the axis through ``point`` along ``axis``
(normalised here; default ``[0, 0, 1]``, vertical). With ``length`` the cylinder is
finite, with flat ends: it runs from ``point`` (the centre of one end face) ``length``
along ``axis``; without it, it is infinite both ways (a riser or a pile through the whole
water column). A vertical pile of 0.6 m radius at 12 m north, 3 m east, standing on a
seabed at 30 m and rising 20 m: ``{"point": [12, 3, 30], "axis": [0, 0, -1], "radius":
0.6, "length": 20}`` (NED z is down, so up is ``-z``); a riser through the water:
``{"point": [12, 3, 0], "radius": 0.3}``.

Distances (``c`` the axis centre, ``u`` the unit axis, ``h = L / 2``; a point ``x`` at
``t = u . (x - c)`` along the axis and ``rho = |x - c - t u|`` from it):

* a point (the samples along a link's axis, less the link's radius): the exact signed
  distance, ``rho - R`` for the infinite cylinder and, for the finite one with
  ``d_r = rho - R``, ``d_z = |t| - h``, ``|(max(d_r, 0), max(d_z, 0))| + min(max(d_r,
  d_z), 0)`` (outside: to the side, an end or the rim; inside: to the nearest face). The
  NLP's rows keep ``s^2 / (8 R)`` more (``s`` the samples' spacing): between two samples
  the distance to the side dips by at most that (its level sets curve by at most
  ``1 / R``), so the clearance holds between them (beside the cylinder; across a finite
  one's rim the fine samples of the plan check see what is left);
* the hull (any convex body, through its support function): a separating plane, never
  above the true distance (for a unit ``n``, ``min_hull n . x - max_cylinder n . x``,
  where the finite cylinder reaches ``n . c + h |n . u| + R |n - (n . u) u|`` along
  ``n``). For the infinite cylinder ``n`` is the direction from the axis to the hull's
  centre (perpendicular to ``u``), for the finite one the direction from the cylinder's
  point nearest the centre to the centre (to the side, beyond an end, or across the
  rim). Exact when the hull's nearest point lies on that line (the hull broadside or
  end-on to it); otherwise low. The reports (``Body.exact``) take the larger of that and
  the hull's exact distance to the axis sampled where it can be nearest (within the
  hull's reach of its centre's projection, at the model's fine samples, less the radius:
  the distance to a capsule about the axis, which holds the finite cylinder). A hull
  whose centre is inside the cylinder gets the centre's (negative) distance less the
  hull's reach.

  Measured on paper-uvms' hull at 200 random poses beside random cylinders (radius 0.1
  to 1 m, clear by up to 3 m; ``tests/models/test_cylinder_shape.py``), how far below the
  brute-force distance: the NLP's rows by 1.0 cm (median; worst 8 cm) beside an infinite
  cylinder, 1.3 cm (12 cm) beside a finite one, 2.7 cm (14 cm) beyond its ends or rim;
  the reports by nothing beside a cylinder (within 0.3 mm, the axis' sampling) and by
  1.2 cm (6 cm) beyond the ends or rim of a finite one.

The slot holds ``[c (3), u (3), R, h, finite]`` (``finite`` 1 or 0; ``h = 0`` when 0).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field, model_validator

from models.declared import HERE, Float, custom_error
from models.distances import EPS, norm_columns, repeat_columns
from models.environment.shapes.base import Body, Direction, ObstacleShape, Position, Size
from models.meshes import cylinder_mesh

__all__ = ["CylinderObstacle", "cylinder_point_distance"]

#: Most length [m] of a finite cylinder (twice the largest NED coordinate).
MAX_LENGTH = 2e5


def cylinder_point_distance(X: Any, c: Any, u: Any, R: Any, h: Any, finite: Any) -> Any:
    """Signed distances (1, K) [m] of the points ``X`` (3, K) to the cylinder of axis
    centre ``c`` (3,), unit axis ``u`` (3,), radius ``R`` and half-length ``h``, finite
    where ``finite > 0.5`` (else infinite; module docstring): exact, CasADi SX."""
    K = X.shape[1]
    D = X - repeat_columns(c, K)
    t = ca.mtimes(u.T, D)  # (1, K) along the axis
    rho = norm_columns(D - ca.mtimes(u, t))  # (1, K) from the axis
    d_r = rho - R
    d_z = ca.fabs(t) - h
    outside = norm_columns(ca.vertcat(ca.fmax(d_r, 0), ca.fmax(d_z, 0)))
    bounded = outside + ca.fmin(ca.fmax(d_r, d_z), 0)
    return ca.if_else(finite > 0.5, bounded, d_r)


class CylinderObstacle(ObstacleShape):
    """A cylinder of ``radius`` [m] about the axis through ``point`` along ``axis`` (NED),
    ``length`` [m] long from ``point`` on, or infinite without ``length``."""

    kind: ClassVar[str] = "cylinder"
    order: ClassVar[int] = 3
    max_count: ClassVar[int] = 4
    default_slots: ClassVar[int] = 2
    n_params: ClassVar[int] = 9

    point: Annotated[
        Position, Field(description="a point of the axis; with length, where it starts [m]")
    ]
    axis: Direction = Field(default=[0.0, 0.0, 1.0])
    radius: Size
    length: Annotated[
        Float, Field(gt=0.0, le=MAX_LENGTH, description="[m] (none: infinite both ways)")
    ] = None

    @model_validator(mode="after")
    def _axis(self) -> CylinderObstacle:
        if float(np.linalg.norm(self.axis)) < 1e-9:
            raise custom_error(f"{HERE}.axis must be non-zero", ".axis")
        return self

    @property
    def unit_axis(self) -> np.ndarray:
        """``u`` (3,): the axis, normalised."""
        u = np.asarray(self.axis, dtype=float)
        return u / np.linalg.norm(u)

    def ends(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The centres of the end faces (NED [m]) of a finite cylinder, else None."""
        if self.length is None:
            return None
        a = np.asarray(self.point, dtype=float)
        return a, a + float(self.length) * self.unit_axis

    def encode(self) -> list[float]:
        """``[c (3), u (3), R, h, finite]``: the axis centre, the unit axis, the radius,
        the half-length and 1 (finite) or ``c = point``, ``h = 0`` and 0 (infinite)."""
        u = self.unit_axis
        ends = self.ends()
        if ends is None:
            return [*self.point, *u, self.radius, 0.0, 0.0]
        c = 0.5 * (ends[0] + ends[1])
        return [*c, *u, self.radius, 0.5 * float(self.length), 1.0]

    @classmethod
    def gaps(cls, p: Any, bodies: Sequence[Body]) -> list[Any]:
        """Links: the exact distance of their axis samples less their radius; the hull:
        the bounds of the module docstring."""
        c, u, R, h, finite = p[0:3], p[3:6], p[6], p[7], p[8]
        out = []
        for body in bodies:
            core = body.core()
            if core is None:
                out.append(_hull_gap(body, c, u, R, h, finite))
            else:
                P, r, spacing = core
                d = cylinder_point_distance(P, c, u, R, h, finite) - r
                # the NLP's rows: less the most the distance can dip between two samples
                # beside the cylinder (its curvature there is at most 1 / R)
                out.append(d if body.exact else d - spacing**2 / (8.0 * R))
        return out

    def extent(self) -> tuple[np.ndarray, float] | None:
        ends = self.ends()
        if ends is None:
            return None
        return 0.5 * (ends[0] + ends[1]), float(np.hypot(0.5 * self.length, self.radius))

    def surface(self, lo: np.ndarray, hi: np.ndarray, n: int = 16) -> dict[str, Any]:
        ends = self.ends()
        if ends is not None:
            return {"grid": cylinder_mesh(*ends, self.radius, n)}
        piece = _clip_line(np.asarray(self.point, dtype=float), self.unit_axis, lo, hi)
        if piece is None:
            return {}
        return {"grid": cylinder_mesh(*piece, self.radius, n, caps=False)}


def _separation(body: Body, y: Any, c: Any, u: Any, R: Any, h: Any) -> Any:
    """The separating-plane gap between ``body`` and the finite cylinder along the unit
    ``n`` from the cylinder's point nearest ``y`` to ``y``: along ``n`` the cylinder
    reaches ``c . n + h |n . u| + R |n - (n . u) u|``."""
    v = y - c
    t = ca.dot(u, v)
    v_perp = v - u * t
    rho = ca.sqrt(ca.sumsqr(v_perp) + EPS**2)
    w = y - (c + u * ca.fmin(ca.fmax(t, -h), h) + v_perp * (ca.fmin(rho, R) / rho))
    n = w / ca.sqrt(ca.sumsqr(w) + EPS**2)
    nu = ca.dot(n, u)
    reach = ca.dot(n, c) + h * ca.sqrt(nu**2 + EPS**2) + R * ca.sqrt(ca.sumsqr(n - u * nu) + EPS**2)
    return body.lowest(n) - reach


def _hull_gap(body: Body, c: Any, u: Any, R: Any, h: Any, finite: Any) -> Any:
    """The hull's gap to the cylinder (module docstring): the separating plane, and in
    the reports (``body.exact``) the axis sampled about the hull too."""
    x = body.center
    v = x - c
    t = ca.dot(u, v)
    v_perp = v - u * t
    rho = ca.sqrt(ca.sumsqr(v_perp) + EPS**2)
    n_r = v_perp / rho  # from the axis to the centre, perpendicular to it
    radial = body.lowest(n_r) - ca.dot(n_r, c) - R
    # finite: from the cylinder's point nearest the centre to the centre
    gap = ca.if_else(finite > 0.5, _separation(body, x, c, u, R, h), radial)
    if body.exact:  # the axis about the hull: |t - t_c| <= the hull's reach, at its samples
        s = t + body.reach * (2.0 * ca.DM(body.samples).T - 1.0)  # (1, K)
        s = ca.if_else(finite > 0.5, ca.fmin(ca.fmax(s, -h), h), s)
        sampled = body.distance(repeat_columns(c, s.shape[1]) + ca.mtimes(u, s)) - R
        gap = ca.fmax(sampled, gap)
    # a centre inside the cylinder: the hull is within its reach of the centre
    centre = cylinder_point_distance(x, c, u, R, h, finite)
    return ca.if_else(centre > 0, gap, centre - body.reach)


def _clip_line(
    p: np.ndarray, u: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """The piece of the line ``p + s u`` inside the box ``lo``-``hi`` (slabs), or None."""
    s_lo, s_hi = -np.inf, np.inf
    for i in range(3):
        if abs(u[i]) < 1e-12:
            if not lo[i] <= p[i] <= hi[i]:
                return None
            continue
        s1, s2 = sorted(((lo[i] - p[i]) / u[i], (hi[i] - p[i]) / u[i]))
        s_lo, s_hi = max(s_lo, s1), min(s_hi, s2)
    if s_lo >= s_hi:
        return None
    return p + s_lo * u, p + s_hi * u

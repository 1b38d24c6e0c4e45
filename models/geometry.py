"""Collision geometry of a UVMS: the hull, the link capsules, and what they must stay clear of.

Bodies
------
* **Hull**: the ``[vehicle.collision]`` body of the robot file (``type = "ellipsoid"``
  with ``semi_axes``, ``"box"`` with ``half_extents``, ``"capsule"`` with ``length`` and
  ``radius`` along body x; ``center`` [m] in the body frame), by default the
  ``[vehicle.shape]`` ellipsoid. Without either, the hull is not checked.
* **Links**: link ``i`` is the capsule of radius ``r_i`` around the segment from its joint
  (frame origin) to ``L_i`` along the link frame's +x axis.

Clearances (``clearance(q, env) >= 0`` is clear; every entry is a signed distance [m]
minus what must be kept, so one vector serves the NLP's rows, the metrics and the
``check`` query):

* every link against the hull, at ``samples`` points along its axis (the first link's
  points within ``2 r_1 + MOUNT_ALLOWANCE`` of its mount, which sits on the hull,
  excepted);
* non-adjacent links against each other;
* the seabed plane ``n . x <= d`` (NED, ``n`` unit, "below" is ``n . x > d``): the hull's
  support along ``n`` and both ends of every link;
* obstacles: spheres, capsules (segment + radius) and boxes (centre, half extents,
  yaw about NED z), each against the hull and every link.

The environment travels as one numeric vector ``env`` (:class:`EnvironmentLayout`), so a
new obstacle position never rebuilds a Function; unused slots are inactive (their rows
read a large positive value).

The hull and link-against-link entries are computed in the body frame, where they are
functions of the joint angles alone (the same numbers as in NED, but the NLP's Jacobian
and Hessian rows then hold no structural entries for the vehicle pose: a smaller KKT
factorisation).

Distances: :mod:`models.distances` (exact outside an ellipsoid, conservative bounds).
Samples along a segment check the clearance at those points; between two samples
``s`` apart the true distance can be lower by at most ``s / 2`` (the distance is
1-Lipschitz); ``clearance_report`` uses many more samples than the NLP.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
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
    softmax_lower,
)
from models.errors import InvalidRequestError
from models.kinematics import KinematicChain
from models.robot import HullShape, Robot
from models.spatial import rpy_matrix

__all__ = [
    "DEFAULT_CLEARANCE",
    "DEFAULT_SLOTS",
    "REPORT_BLOCK",
    "CollisionModel",
    "EnvironmentLayout",
    "HullShape",
    "hull_shape",
    "is_environment_pair",
]

#: Value of an inactive row [m] (large, but of the order of the workspace).
_INACTIVE = 100.0

#: Length [m] of the first link next to its mount that is not checked against the hull, on
#: top of twice the link's radius (the mount sits on the hull surface).
MOUNT_ALLOWANCE = 0.2
#: Clearance [m] kept when an environment gives none.
DEFAULT_CLEARANCE = 0.05
#: Samples per evaluation of :meth:`CollisionModel.report` (~0.05 ms each on paper-uvms:
#: a deadline check between blocks every ~0.1 s).
REPORT_BLOCK = 2048
#: Default obstacle slots (spheres, capsules, boxes) of an environment vector.
DEFAULT_SLOTS = {"spheres": 4, "capsules": 2, "boxes": 2}


#: The second body of a pair's label when it is the seabed or an obstacle (the labels
#: :meth:`CollisionModel._rows` writes: ``"<body> / seabed"``, ``"<body> / sphere <k>"``).
_ENVIRONMENT_BODY = re.compile(r"(seabed|(sphere|capsule|box) \d+)")


def is_environment_pair(pair: str) -> bool:
    """Whether the pair label ``pair`` (:attr:`CollisionModel.names`) is a body against the
    seabed or an obstacle, not the robot against itself."""
    return _ENVIRONMENT_BODY.fullmatch(pair.rsplit(" / ", 1)[-1]) is not None


def hull_shape(robot: Robot) -> HullShape:
    """The robot's hull collision body (``robot.vehicle.collision``, else its ellipsoid)."""
    col = getattr(robot.vehicle, "collision", None)
    if col is not None:
        return col
    if robot.vehicle.semi_axes is not None:
        return HullShape("ellipsoid", np.asarray(robot.vehicle.semi_axes, dtype=float), np.zeros(3))
    return HullShape("none", np.zeros(3), np.zeros(3))


@dataclass(frozen=True)
class EnvironmentLayout:
    """Where each number of an environment lives in the vector ``env``.

    ``env = [clearance, seabed (active, n(3), d), spheres S x (active, c(3), R),
    capsules C x (active, a(3), b(3), R), boxes B x (active, c(3), h(3), yaw)]``
    (NED, metres, radians).
    """

    spheres: int = DEFAULT_SLOTS["spheres"]
    capsules: int = DEFAULT_SLOTS["capsules"]
    boxes: int = DEFAULT_SLOTS["boxes"]

    SPHERE: int = 5
    CAPSULE: int = 8
    BOX: int = 8

    @property
    def size(self) -> int:
        return (
            1
            + 5
            + self.SPHERE * self.spheres
            + self.CAPSULE * self.capsules
            + (self.BOX * self.boxes)
        )

    def offsets(self) -> dict[str, int]:
        o = 6
        out = {"clearance": 0, "seabed": 1, "spheres": o}
        o += self.SPHERE * self.spheres
        out["capsules"] = o
        o += self.CAPSULE * self.capsules
        out["boxes"] = o
        return out

    def encode(self, environment: Mapping[str, Any] | None, default_clearance: float) -> np.ndarray:
        """The vector of an environment dict (see :class:`planner.requests.Environment`
        for the form): ``{"clearance", "seabed": {"depth"} | {"point", "normal"},
        "obstacles": [{"sphere": {...}} | {"capsule": {...}} | {"box": {...}}]}``.

        Raises
        ------
        InvalidRequestError
            More obstacles of a kind than this layout has slots (``environment.obstacles``).
        """
        env = dict(environment or {})
        v = np.zeros(self.size)
        off = self.offsets()
        clearance = env.get("clearance")
        v[0] = default_clearance if clearance is None else float(clearance)
        seabed = env.get("seabed")
        if seabed:
            if "depth" in seabed:
                n, d = np.array([0.0, 0.0, 1.0]), float(seabed["depth"])
            else:
                n = np.asarray(seabed["normal"], dtype=float)
                n = n / np.linalg.norm(n)
                d = float(n @ np.asarray(seabed["point"], dtype=float))
            v[1:6] = [1.0, *n, d]
        counts = {"sphere": 0, "capsule": 0, "box": 0}
        slots = {"sphere": self.spheres, "capsule": self.capsules, "box": self.boxes}
        for i, item in enumerate(env.get("obstacles") or ()):
            ((kind, body),) = item.items()
            k = counts[kind]
            if k >= slots[kind]:
                raise InvalidRequestError(
                    f"environment.obstacles[{i}]: more than {slots[kind]} {kind} obstacles; "
                    f"this planner holds at most {slots[kind]}",
                    field=f"environment.obstacles[{i}]",
                )
            counts[kind] += 1
            if kind == "sphere":
                o = off["spheres"] + self.SPHERE * k
                v[o : o + 5] = [1.0, *body["center"], body["radius"]]
            elif kind == "capsule":
                o = off["capsules"] + self.CAPSULE * k
                v[o : o + 8] = [1.0, *body["a"], *body["b"], body["radius"]]
            else:
                o = off["boxes"] + self.BOX * k
                yaw = float(body.get("yaw", 0.0))
                v[o : o + 8] = [1.0, *body["center"], *body["half_extents"], yaw]
        return v


class CollisionModel:
    """Clearances of one robot in an environment, as CasADi Functions.

    Parameters
    ----------
    robot
        The robot.
    samples
        Points per link axis for the link checks (the NLP's rows; ``clearance_report``
        uses ``fine_samples``).
    layout
        Obstacle slots of the environment vector.
    fine_samples
        Points per link for the reports and checks of finished plans.
    exact
        Exact point-to-ellipsoid distances in ``clearance``; else (what the NLP uses) the
        cheap conservative bound of :func:`ellipsoid_distance_bound`, with the largest dip
        of the distance between two samples subtracted. Either way one entry per sample
        (a smooth minimum per pair, tried, made a cold re-plan fail as locally
        infeasible). ``clearance_fine`` is always exact, per sample.
    seabed
        Build the seabed rows (without them a seabed in the environment is ignored).

    Attributes
    ----------
    names : list of str
        One label per clearance entry, e.g. ``"J1 link / hull"``, ``"hull / seabed"``,
        ``"J3 link / sphere 0"``.
    functions : dict of casadi.Function
        ``clearance(q, env) -> (n_clear,)`` and ``clearance_fine(q, env)``.
    """

    def __init__(
        self,
        robot: Robot,
        samples: int = 5,
        layout: EnvironmentLayout | None = None,
        fine_samples: int = 41,
        exact: bool = True,
        seabed: bool = True,
    ) -> None:
        self.robot = robot
        self.hull = hull_shape(robot)
        self.chain = KinematicChain(robot)
        self.layout = layout or EnvironmentLayout()
        self.seabed = seabed
        q = ca.SX.sym("q", robot.n_dof)
        env = ca.SX.sym("env", self.layout.size)
        rows, names = self._rows(q, env, samples, exact, seabed)
        fine, fine_names = self._rows(q, env, fine_samples, True, seabed)
        self.names = names
        self.fine_names = fine_names
        self.functions = {
            "clearance": ca.Function("clearance", [q, env], [rows], ["q", "env"], ["d"]),
            "clearance_fine": ca.Function("clearance_fine", [q, env], [fine], ["q", "env"], ["d"]),
        }

    # ------------------------------------------------------------------ kinematics
    def _frames(self, q: Any, body: bool = False) -> tuple[Any, Any, list[tuple[Any, Any]]]:
        """``(R_ned_body, p_ned_body, [(a, b) NED ends of every link axis])``; with
        ``body`` the link ends in the body frame (``R = I``, ``p = 0``: functions of the
        joint angles alone)."""
        base = (ca.DM.eye(3), ca.DM.zeros(3, 1)) if body else None
        frames = self.chain.frames(q, base)
        R_nb, p_nb = frames.bodies[0]
        return R_nb, p_nb, self.chain.link_axes(frames)

    # ------------------------------------------------------------------ hull
    def _hull_points(self, X_ned: Any, R_nb: Any, p_nb: Any, exact: bool) -> Any:
        """Signed distances (1, K) [m] of NED points (3, K) to the hull (a lower bound if
        not ``exact``)."""
        h, K = self.hull, X_ned.shape[1]
        X = ca.mtimes(R_nb.T, X_ned - repeat_columns(p_nb, K)) - repeat_columns(h.center, K)
        if h.kind == "ellipsoid":
            return ellipsoid_distance(X, h.size) if exact else ellipsoid_distance_bound(X, h.size)
        if h.kind == "capsule":
            half, r = float(h.size[0]), float(h.size[1])
            return segment_distance(X, ca.DM([-half, 0, 0]), ca.DM([half, 0, 0])) - r
        # box: exact signed distance (outside: norm of the excess; inside: largest excess)
        E = ca.fabs(X) - repeat_columns(h.size, K)
        inside = ca.fmin(ca.fmax(ca.fmax(E[0, :], E[1, :]), E[2, :]), 0)
        return norm_columns(ca.fmax(E, 0)) + inside

    def _hull_curvature_radius(self) -> float:
        """Smallest radius of curvature of the hull surface [m] (0 for a box's edges)."""
        h = self.hull
        if h.kind == "ellipsoid":
            a = np.sort(np.asarray(h.size, dtype=float))
            return float(a[0] ** 2 / a[2])
        if h.kind == "capsule":
            return float(h.size[1])
        return 0.0

    def _hull_support(self, n: Any, R_nb: Any, p_nb: Any) -> Any:
        """``max_{x in hull} n . x`` for a NED unit vector ``n``."""
        h = self.hull
        c = p_nb + ca.mtimes(R_nb, ca.DM(h.center))
        nb = ca.mtimes(R_nb.T, n)
        if h.kind == "ellipsoid":
            return ca.dot(c, n) + ca.sqrt(ca.sumsqr(ca.DM(h.size) * nb) + EPS**2) - EPS
        if h.kind == "capsule":
            half, r = float(h.size[0]), float(h.size[1])
            return ca.dot(c, n) + half * ca.fabs(nb[0]) + r
        return ca.dot(c, n) + ca.dot(ca.DM(h.size), ca.fabs(nb))

    # ------------------------------------------------------------------ rows
    def _rows(
        self, q: Any, env: Any, samples: int, exact: bool, seabed: bool
    ) -> tuple[Any, list[str]]:
        """All clearance entries as one column (n,) and their labels."""
        robot, lay = self.robot, self.layout
        off = lay.offsets()
        R_nb, p_nb, links = self._frames(q)
        # the hull and the links against each other in the body frame: distances do not
        # depend on the frame, and there they depend on the joint angles alone (in NED the
        # vehicle pose enters symbolically, which fills the NLP's Jacobian and Hessian
        # with structural non-zeros: 9 columns per row instead of at most n)
        I3, O3, body_links = self._frames(q, body=True)
        clearance = env[0]
        radii = [j.link.radius for j in robot.joints]
        names_j = [f"{j.name} link" for j in robot.joints]
        blocks: list[Any] = []  # each (1, K)
        names: list[str] = []
        s_all = np.linspace(0.0, 1.0, samples)
        hull = self.hull.kind != "none"

        def add(block: Any, name: str) -> None:
            blocks.append(block)
            names.extend([name] * block.shape[1])

        def along(a: Any, b: Any, s: np.ndarray) -> Any:
            return ca.repmat(a, 1, len(s)) + ca.mtimes(b - a, ca.DM(s).T)

        # Between two samples ``h`` apart the distance along a segment can dip below the
        # samples' by at most ``h^2 / (8 rho)``, ``rho`` the smallest radius of curvature of
        # what it passes (the distance to a convex body has curvature <= 1 / rho there): the
        # NLP's rows (not exact) keep that margin too, so the clearance holds between them.
        rho_hull = self._hull_curvature_radius()

        def dip(h: float, rho: float) -> float:
            return 0.0 if exact else h * h / (8.0 * rho) if rho > 0 else 0.5 * h

        # links against the hull
        if hull:
            for i, (a, b) in enumerate(body_links):
                length = robot.joints[i].link.length
                s0 = 0.0
                if i == 0:  # the part next to the mount, which sits on the hull
                    s0 = min((2.0 * radii[0] + MOUNT_ALLOWANCE) / length, 1.0)
                s = np.linspace(s0, 1.0, samples)
                d = self._hull_points(along(a, b, s), I3, O3, exact)
                margin = dip((1.0 - s0) * length / (samples - 1), rho_hull)
                add(d - radii[i] - clearance - margin, f"{names_j[i]} / hull")
        # non-adjacent links
        for i in range(len(body_links)):
            for j in range(i + 2, len(body_links)):
                d = segment_distance(along(*body_links[i], s_all), *body_links[j])
                h = robot.joints[i].link.length / (samples - 1)
                margin = dip(h, radii[i] + radii[j])
                add(d - radii[i] - radii[j] - clearance - margin, f"{names_j[i]} / {names_j[j]}")
        # seabed: n . x <= d for every body
        if seabed:
            o = off["seabed"]
            on, n, depth = env[o], env[o + 1 : o + 4], env[o + 4]
            bodies = [("hull", self._hull_support(n, R_nb, p_nb))] if hull else []
            for i, (a, b) in enumerate(links):
                ends = ca.horzcat(ca.dot(a, n), ca.dot(b, n)) + radii[i]
                bodies.append((names_j[i], ends))
            for name, support in bodies:
                add(
                    ca.if_else(on > 0.5, depth - support - clearance, _INACTIVE), f"{name} / seabed"
                )
        # obstacles
        for k in range(lay.spheres):
            o = off["spheres"] + lay.SPHERE * k
            on, c, R = env[o], env[o + 1 : o + 4], env[o + 4]
            if hull:
                gap = self._hull_points(c, R_nb, p_nb, exact) - R - clearance
                add(ca.if_else(on > 0.5, gap, _INACTIVE), f"hull / sphere {k}")
            for i, (a, b) in enumerate(links):
                gap = segment_distance(c, a, b) - radii[i] - R - clearance
                add(ca.if_else(on > 0.5, gap, _INACTIVE), f"{names_j[i]} / sphere {k}")
        for k in range(lay.capsules):
            o = off["capsules"] + lay.CAPSULE * k
            on, ca_, cb, R = env[o], env[o + 1 : o + 4], env[o + 4 : o + 7], env[o + 7]
            if hull:
                gap = self._hull_points(along(ca_, cb, s_all), R_nb, p_nb, exact) - R
                add(ca.if_else(on > 0.5, gap - clearance, _INACTIVE), f"hull / capsule {k}")
            for i, (a, b) in enumerate(links):
                gap = segment_distance(along(a, b, s_all), ca_, cb) - radii[i] - R
                add(ca.if_else(on > 0.5, gap - clearance, _INACTIVE), f"{names_j[i]} / capsule {k}")
        for k in range(lay.boxes):
            o = off["boxes"] + lay.BOX * k
            on, c, hh, yaw = env[o], env[o + 1 : o + 4], env[o + 4 : o + 7], env[o + 7]
            Rb = rpy_matrix(0, 0, yaw)
            normals = [sg * Rb[:, i] for i in range(3) for sg in (1, -1)]
            extents = [hh[i] for i in range(3) for _ in (1, -1)]
            bodies = []
            if hull:
                bodies.append(("hull", lambda u: -self._hull_support(-u, R_nb, p_nb)))
            for i, (a, b) in enumerate(links):
                bodies.append(
                    (
                        names_j[i],
                        lambda u, a=a, b=b, r=radii[i]: ca.fmin(ca.dot(a, u), ca.dot(b, u)) - r,
                    )
                )
            for name, lowest in bodies:
                # gap along u: the body's lowest extent along u minus the box's highest
                gaps = [lowest(u) - ca.dot(c, u) - e for u, e in zip(normals, extents)]
                gap = softmax_lower(gaps) - clearance
                add(ca.if_else(on > 0.5, gap, _INACTIVE), f"{name} / box {k}")
        column = ca.vertcat(*[ca.vec(b) for b in blocks]) if blocks else ca.SX(0, 1)
        return column, names

    # ------------------------------------------------------------------ numpy surface
    @property
    def n_rows(self) -> int:
        """Number of clearance entries of the NLP's function."""
        return len(self.names)

    def clearance(self, q: np.ndarray, env: np.ndarray, fine: bool = True) -> np.ndarray:
        """Clearances [m] at ``q`` (6+n,) or (K, 6+n) -> (n_rows,) or (K, n_rows)."""
        fn = self.functions["clearance_fine" if fine else "clearance"]
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            return np.asarray(fn(q, env)).ravel()
        return np.asarray(
            fn.map(q.shape[0])(q.T, np.repeat(np.asarray(env)[:, None], q.shape[0], 1))
        ).T

    def pair_clearances(
        self, q: np.ndarray, env: np.ndarray, between_blocks: Callable[[], None] | None = None
    ) -> dict[str, np.ndarray]:
        """Per checked pair, its smallest clearance [m] (fine samples) at each of the
        configurations ``q`` (K, 6+n): ``{pair: (K,)}``; inactive pairs read
        ``_INACTIVE``. Evaluated in blocks of :data:`REPORT_BLOCK`, ``between_blocks()``
        called before each."""
        q = np.asarray(q, dtype=float)
        parts = []
        for start in range(0, q.shape[0], REPORT_BLOCK):
            if between_blocks is not None:
                between_blocks()
            parts.append(self.clearance(q[start : start + REPORT_BLOCK], env, fine=True))
        d = np.vstack(parts) if parts else np.zeros((0, len(self.fine_names)))  # (K, rows)
        lowest: dict[str, np.ndarray] = {}
        for j, name in enumerate(self.fine_names):
            lowest[name] = np.minimum(lowest[name], d[:, j]) if name in lowest else d[:, j]
        return lowest

    def report(
        self,
        t: np.ndarray,
        q: np.ndarray,
        env: np.ndarray,
        between_blocks: Callable[[], None] | None = None,
        below: float | None = None,
        lowest: dict[str, np.ndarray] | None = None,
    ) -> list[dict[str, Any]]:
        """Per checked pair (fine samples): ``{"pair", "min_clearance" [m], "time" [s]}``
        of its smallest clearance over the trajectory, worst first; with ``below`` [m],
        a pair whose clearance drops below it also has ``"below_from"`` and
        ``"below_until"`` [s], the first and last sample times where it does.

        The samples are evaluated in blocks of :data:`REPORT_BLOCK`; ``between_blocks()``
        is called before each (a deadline check: it may raise). ``lowest``: the
        :meth:`pair_clearances` of ``q`` when already computed."""
        if lowest is None:
            lowest = self.pair_clearances(q, env, between_blocks)
        out: dict[str, dict[str, Any]] = {}
        for name, values in lowest.items():
            k = int(np.argmin(values))
            out[name] = {"pair": name, "min_clearance": float(values[k]), "time": float(t[k])}
            if below is not None and values[k] < below:
                hit = np.flatnonzero(values < below)
                out[name]["below_from"] = float(t[hit[0]])
                out[name]["below_until"] = float(t[hit[-1]])
        rows = [r for r in out.values() if r["min_clearance"] < _INACTIVE / 2]
        return sorted(rows, key=lambda r: r["min_clearance"])

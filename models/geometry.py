"""Collision geometry of a UVMS: its clearances to itself and to what it must stay clear of.

The bodies are the hull and the link capsules (:mod:`models.bodies`), placed by the
kinematic chain (:mod:`models.kinematics`). Clearances (``clearance(q, env) >= 0`` is
clear; every entry is a signed distance [m] minus what must be kept, so one vector serves
the NLP's rows, the metrics and the ``check`` query):

* every link against the hull, at ``samples`` points along its axis (the first link's
  points within ``2 r_1 + MOUNT_ALLOWANCE`` of its mount, which sits on the hull,
  excepted);
* non-adjacent links against each other;
* the seabed plane ``n . x <= d`` (NED, ``n`` unit, "below" is ``n . x > d``): the hull's
  support along ``n`` and both ends of every link;
* obstacles: every shape of the catalogue (:mod:`models.environment.shapes`: spheres,
  capsules, boxes, cylinders), each against the hull and every link, by its own
  distances.

The environment travels as one numeric vector ``env``
(:class:`~models.environment.EnvironmentLayout`), so a new obstacle position never
rebuilds a Function; unused slots are inactive (their rows read a large positive value).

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
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from models.bodies import HullBody, HullShape, LinkBody, along, hull_shape
from models.distances import segment_distance
from models.environment import DEFAULT_CLEARANCE, SHAPES, EnvironmentLayout
from models.kinematics import KinematicChain
from models.robot import Robot

__all__ = [
    "DEFAULT_CLEARANCE",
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
#: Samples per evaluation of :meth:`CollisionModel.report` (~0.05 ms each on paper-uvms:
#: a deadline check between blocks every ~0.1 s).
REPORT_BLOCK = 2048


#: The second body of a pair's label when it is the seabed or an obstacle (the labels
#: :meth:`CollisionModel._rows` writes: ``"<body> / seabed"``, ``"<body> / sphere <k>"``).
_ENVIRONMENT_BODY = re.compile(rf"(seabed|({'|'.join(SHAPES)}) \d+)")


def is_environment_pair(pair: str) -> bool:
    """Whether the pair label ``pair`` (:attr:`CollisionModel.names`) is a body against the
    seabed or an obstacle, not the robot against itself."""
    return _ENVIRONMENT_BODY.fullmatch(pair.rsplit(" / ", 1)[-1]) is not None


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
        Obstacle slots of the environment vector (default
        :meth:`EnvironmentLayout.default`).
    fine_samples
        Points per link for the reports and checks of finished plans.
    exact
        Exact point-to-ellipsoid distances in ``clearance``; else (what the NLP uses) the
        cheap conservative bound of :func:`~models.distances.ellipsoid_distance_bound`,
        with the largest dip of the distance between two samples subtracted. Either way
        one entry per sample (a smooth minimum per pair, tried, made a cold re-plan fail
        as locally infeasible). ``clearance_fine`` is always exact, per sample.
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
        self.layout = layout or EnvironmentLayout.default()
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

    def _frames(self, q: Any, body: bool = False) -> tuple[Any, Any, list[tuple[Any, Any]]]:
        """``(R_ned_body, p_ned_body, [(a, b) NED ends of every link axis])``; with
        ``body`` the link ends in the body frame (``R = I``, ``p = 0``: functions of the
        joint angles alone)."""
        base = (ca.DM.eye(3), ca.DM.zeros(3, 1)) if body else None
        frames = self.chain.frames(q, base)
        R_nb, p_nb = frames.bodies[0]
        return R_nb, p_nb, self.chain.link_axes(frames)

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
        hull_ned = HullBody(self.hull, R_nb, p_nb, exact, s_all)
        hull_body = HullBody(self.hull, I3, O3, exact, s_all)

        def add(block: Any, name: str) -> None:
            blocks.append(block)
            names.extend([name] * block.shape[1])

        # Between two samples ``h`` apart the distance along a segment can dip below the
        # samples' by at most ``h^2 / (8 rho)``, ``rho`` the smallest radius of curvature of
        # what it passes (the distance to a convex body has curvature <= 1 / rho there): the
        # NLP's rows (not exact) keep that margin too, so the clearance holds between them.
        rho_hull = hull_body.curvature_radius()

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
                d = hull_body.distance(along(a, b, s))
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
            supports = [("hull", hull_ned.support(n))] if hull else []
            for i, (a, b) in enumerate(links):
                ends = ca.horzcat(ca.dot(a, n), ca.dot(b, n)) + radii[i]
                supports.append((names_j[i], ends))
            for name, support in supports:
                add(
                    ca.if_else(on > 0.5, depth - support - clearance, _INACTIVE), f"{name} / seabed"
                )
        # obstacles: every slot of every shape, against the hull and every link
        bodies = [hull_ned] if hull else []
        for i, (a, b) in enumerate(links):
            length = robot.joints[i].link.length
            bodies.append(LinkBody(names_j[i], a, b, radii[i], length, s_all, exact))
        for kind, count in lay.slots:
            shape, o = SHAPES[kind], off[kind]
            for k in range(count):
                on, p = env[o], env[o + 1 : o + 1 + shape.n_params]
                o += 1 + shape.n_params
                for body, gap in zip(bodies, shape.gaps(p, bodies)):
                    add(
                        ca.if_else(on > 0.5, gap - clearance, _INACTIVE),
                        f"{body.name} / {kind} {k}",
                    )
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

"""What a drawing of the UVMS needs at one instant, in NED numbers (no matplotlib here).

:class:`PoseModel` gives, for a configuration ``q``, the vehicle's rotation and position,
every link as the capsule the collision model checks (radius ``r_i`` around the segment
from its joint to ``L_i`` along the link frame's +x axis, as in :mod:`models.geometry`),
the end-effector and the thrusters (position and unit direction in NED). The mesh
helpers turn bodies into surfaces: ellipsoids, capsules and boxes as ``(X, Y, Z)`` grids
or quadrilateral faces, all in NED [m].
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.kinematics import KinematicChain
from models.robot import HullShape, Robot

__all__ = [
    "Pose",
    "PoseModel",
    "box_faces",
    "capsule_mesh",
    "ellipsoid_mesh",
    "hull_surface",
    "yaw_matrix",
]


@dataclass(frozen=True)
class Pose:
    """The UVMS at one configuration, NED [m].

    Attributes
    ----------
    R_nb : (3, 3)
        Body-to-NED rotation of the vehicle.
    p_nb : (3,)
        Vehicle origin.
    links : (n, 2, 3)
        Start (joint) and end of every link's capsule axis.
    radii : (n,)
        Link capsule radii [m].
    ee : (3,)
        End-effector position.
    thruster_positions, thruster_directions : (p_t, 3)
        Thruster positions and unit thrust directions.
    """

    R_nb: np.ndarray
    p_nb: np.ndarray
    links: np.ndarray
    radii: np.ndarray
    ee: np.ndarray
    thruster_positions: np.ndarray
    thruster_directions: np.ndarray

    def points(self) -> np.ndarray:
        """(m, 3) points that bound the drawing of the arm: link ends and the end-effector."""
        return np.vstack([self.links.reshape(-1, 3), self.ee[None, :], self.p_nb[None, :]])


class PoseModel:
    """Forward kinematics of one robot for drawings: ``model(q) -> Pose``.

    One CasADi Function ``drawing_pose(q) -> (R_nb (3x3), link ends (3 x 2n), p_ee (3))``
    built from the robot's joints (origin, fixed rotation, axis, link length) and its
    end-effector offset.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        q = ca.SX.sym("q", robot.n_dof)
        chain = KinematicChain(robot)
        frames = chain.frames(q)
        R_nb = frames.bodies[0][0]
        ends = [end for axis in chain.link_axes(frames) for end in axis]
        p_ee = chain.end_effector(frames)
        link_ends = ca.horzcat(*ends) if ends else ca.SX(3, 0)
        self.function = ca.Function(
            "drawing_pose", [q], [R_nb, link_ends, p_ee], ["q"], ["R_nb", "link_ends", "p_ee"]
        )
        self._radii = np.array([j.link.radius for j in robot.joints], dtype=float)
        self._thr_pos = np.array([t.position for t in robot.thrusters], dtype=float).reshape(-1, 3)
        self._thr_dir = np.array([t.direction for t in robot.thrusters], dtype=float).reshape(-1, 3)

    def __call__(self, q: np.ndarray) -> Pose:
        """The :class:`Pose` at ``q`` (6+n,)."""
        q = np.asarray(q, dtype=float)
        R_nb, ends, p_ee = (np.asarray(v, dtype=float) for v in self.function(q))
        n = self._radii.size
        links = ends.T.reshape(n, 2, 3) if n else np.zeros((0, 2, 3))
        p_nb = q[0:3].copy()
        return Pose(
            R_nb=R_nb,
            p_nb=p_nb,
            links=links,
            radii=self._radii,
            ee=p_ee.ravel(),
            thruster_positions=p_nb + self._thr_pos @ R_nb.T,
            thruster_directions=self._thr_dir @ R_nb.T,
        )


# ----------------------------------------------------------------------------- meshes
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


def hull_surface(hull: HullShape, pose: Pose, n: int = 16) -> dict:
    """The hull of ``pose`` for drawing: ``{"grid": (X, Y, Z)}`` (ellipsoid, capsule),
    ``{"faces": (6, 4, 3)}`` (box), or ``{}`` (no hull)."""
    center = pose.p_nb + pose.R_nb @ np.asarray(hull.center, dtype=float)
    if hull.kind == "ellipsoid":
        return {"grid": ellipsoid_mesh(center, pose.R_nb, hull.size, n)}
    if hull.kind == "capsule":
        half, r = float(hull.size[0]), float(hull.size[1])
        x = pose.R_nb[:, 0] * half
        return {"grid": capsule_mesh(center - x, center + x, r, n)}
    if hull.kind == "box":
        return {"faces": box_faces(center, pose.R_nb, hull.size)}
    return {}

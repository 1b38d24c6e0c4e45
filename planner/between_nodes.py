"""A plan between its nodes: where its cubic Hermite path is checked for collisions.

A plan is a sequence of nodes ``(t_k, q_k, w_k)``; an executive that follows it moves
between them along a smooth path, which the plan check must see too (a link can pass
through a thin obstacle, a tether, between two nodes that are both clear). The path is
the cubic Hermite interpolant of the coordinates with their rates ``q' = B(q) w``
(:func:`planner.metrics.hermite_points`), sampled on every interval so that no body
point moves more than :data:`BETWEEN_STEP` between two samples (by the bound of
:func:`motion_bound`). The clearance is 1-Lipschitz in a point's position, so between two
samples a body can be at most half of that deeper than the samples show.
"""

from __future__ import annotations

import numpy as np

from models.geometry import hull_shape
from models.robot import Robot
from planner.metrics import hermite_points

__all__ = [
    "BETWEEN_MAX_SAMPLES",
    "BETWEEN_STEP",
    "between_samples",
    "motion_bound",
    "reaches",
]

#: Largest motion [m] of any body point between two checked samples: the default
#: clearance, so a body can go at most 2.5 cm deeper than the samples show.
BETWEEN_STEP = 0.1
#: At most this many samples inside one interval (a step that moves the robot by more than
#: ``BETWEEN_MAX_SAMPLES * BETWEEN_STEP`` is sampled more coarsely).
BETWEEN_MAX_SAMPLES = 15


def reaches(robot: Robot) -> tuple[float, np.ndarray]:
    """``(R, r)``: the largest distance [m] of a body point from the vehicle origin, and
    per joint ``j`` that of a point of the chain beyond it from the joint's axis (a
    bound: the sum of the offsets, lengths and radii after it)."""
    joints = robot.joints
    r = np.zeros(len(joints))
    tail = float(np.linalg.norm(robot.ee_offset)) if joints else 0.0
    for j in range(len(joints) - 1, -1, -1):
        tail += joints[j].link.length + joints[j].link.radius
        r[j] = tail
        tail += float(np.linalg.norm(joints[j].origin_xyz))
    hull = hull_shape(robot)
    R_hull = float(np.linalg.norm(hull.center) + np.linalg.norm(hull.size))
    return max(R_hull, tail), r


def motion_bound(robot: Robot, q: np.ndarray) -> np.ndarray:
    """A bound [m] (N,) of how far any body point moves between the nodes ``q`` (N+1, 6+n):
    ``|dp| + (|d roll| + |d pitch| + |d yaw|) R + sum_j |dq_j| r_j`` (the vehicle's
    translation, its rotation, whose angle is at most the sum of the Euler steps, times the
    largest reach ``R``, and each joint's step times the reach beyond it)."""
    R, r = reaches(robot)
    dq = np.abs(np.diff(q, axis=0))
    return (
        np.linalg.norm(np.diff(q[:, :3], axis=0), axis=1)
        + dq[:, 3:6].sum(axis=1) * R
        + dq[:, 6:] @ r
    )


def between_samples(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    q_dot: np.ndarray,
    clearance: np.ndarray | None = None,
    tol: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Times (M,) [s] and coordinates (M, 6+n) of the Hermite path strictly inside the
    intervals: ``S_k - 1`` evenly spaced per interval, ``S_k = ceil(motion / BETWEEN_STEP)``
    between 2 (the midpoint) and ``BETWEEN_MAX_SAMPLES + 1``; in time order.

    With ``clearance`` (N+1,) [m], every pair's smallest clearance at the nodes, only the
    intervals where the motion can reach more than ``tol`` into a clearance are sampled:
    a body point that moves ``d_1`` from node ``k`` and ``d_2`` on to node ``k+1``, with
    ``d_1 + d_2 <=`` :func:`motion_bound`, is at least ``(c_k + c_k+1 - bound) / 2`` clear.
    """
    if len(t) < 2:
        return np.zeros(0), np.zeros((0, q.shape[1]))
    bound = motion_bound(robot, q)
    splits = np.clip(np.ceil(bound / BETWEEN_STEP), 2, BETWEEN_MAX_SAMPLES + 1)
    if clearance is not None:
        reach = 0.5 * (clearance[:-1] + clearance[1:] - bound)
        splits[reach >= -tol] = 1  # nothing to sample there
    h = np.diff(t)
    times, coords = [], []
    for S in np.unique(splits[splits > 1]).astype(int):
        k = np.nonzero(splits == S)[0]
        for j in range(1, S):
            times.append(t[k] + j / S * h[k])
            coords.append(hermite_points(t, q, q_dot, j / S, intervals=k))
    if not times:
        return np.zeros(0), np.zeros((0, q.shape[1]))
    t_all = np.concatenate(times)
    order = np.argsort(t_all, kind="stable")
    return t_all[order], np.concatenate(coords)[order]

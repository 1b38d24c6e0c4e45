"""A plan between its nodes: where its cubic Hermite path is checked for collisions.

A plan is a sequence of nodes ``(t_k, q_k, w_k)``; an executive that follows it moves
between them along a smooth path, which the plan check must see too (a link can pass
through a thin obstacle, a tether, between two nodes that are both clear). The path is
the cubic Hermite interpolant of the coordinates with their rates ``q' = B(q) w``
(:func:`planner.metrics.hermite_points`), sampled on every interval so that no body
point moves more than about :data:`BETWEEN_STEP` between two samples (the bound of
:func:`motion_bound`, shared evenly over the interval). The clearance is 1-Lipschitz
in a point's position, so between two samples a body can be at most half of that deeper
than the samples show.
"""

from __future__ import annotations

import numpy as np

from models.bodies import hull_reach, hull_shape
from models.robot import Robot
from planner.metrics import hermite_points

__all__ = [
    "BETWEEN_MAX_SAMPLES",
    "BETWEEN_STEP",
    "between_samples",
    "motion_bound",
    "path_lengths",
    "reaches",
]

#: Largest motion [m] of any body point between two checked samples (about: the
#: interval's bound shared evenly), so a body can go about 5 cm deeper than the samples
#: show (half of it); the NLP's plans move far less than their bound.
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
    return max(float(np.linalg.norm(hull.center)) + hull_reach(hull), tail), r


#: ``int_0^1 |H'(s)| ds`` of both cubic Hermite basis functions of the node rates
#: (``3s^2 - 4s + 1`` and ``3s^2 - 2s``).
_HERMITE_RATE_LENGTH = 8.0 / 27.0


def path_lengths(t: np.ndarray, q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """A bound (N, 6+n) of how far each coordinate travels along its cubic Hermite path
    on each interval: with ``m = (q_k+1 - q_k) / h``, ``q(s) = q_k + s h m + h (H_10(s)
    (q'_k - m) + H_11(s) (q'_k+1 - m))``, so its path length is at most ``|q_k+1 - q_k| +
    8/27 h (|q'_k - m| + |q'_k+1 - m|)`` (the straight step, plus what rates that
    disagree with it add: a joint that swings out and back between two equal nodes)."""
    h = np.diff(t)[:, None]
    step = np.diff(q, axis=0)
    m = step / h
    return np.abs(step) + _HERMITE_RATE_LENGTH * h * (
        np.abs(q_dot[:-1] - m) + np.abs(q_dot[1:] - m)
    )


def motion_bound(robot: Robot, t: np.ndarray, q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """A bound [m] (N,) of how far any body point travels on each interval of the Hermite
    path through the nodes ``(t, q, q')``: ``L_x + L_y + L_z + (L_roll + L_pitch + L_yaw) R
    + sum_j L_j r_j`` with the coordinates' :func:`path_lengths` ``L`` (the vehicle's
    translation; its rotation, whose angle is at most the sum of the Euler angles' paths,
    times the largest reach ``R``; each joint's path times the reach beyond it)."""
    R, r = reaches(robot)
    L = path_lengths(t, q, q_dot)
    return L[:, :3].sum(axis=1) + L[:, 3:6].sum(axis=1) * R + L[:, 6:] @ r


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
    bound = motion_bound(robot, t, q, q_dot)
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

"""The three end-effector errors of a fair comparison: own plan, geometric path, task.

A method is judged three ways (all [m], closed loop unless the name says ``plan``):

``own_error``
    ``|ee(q) - ee(q_ref)|``: the end-effector against the method's **own plan** (the
    reference configuration the controller tracks, ``Rollout.q_ref``, through the same
    kinematics). How well the plan can be flown: the fair measure of tracking, free of
    what the plan itself asked for.
``path_error``
    The distance from the end-effector to the task's **geometric path** (its raw path,
    ``Task.raw_position``, as a polyline through ``PATH_SAMPLES_PER_S`` samples per
    second and its corners), whatever the timing: the fair measure of where the
    end-effector went.
``task_error``
    ``|ee - task.position(t)|``: against the task's smooth reference at the same time (the
    former ``ee_error``): mixes tracking, path and schedule, so a plan on another clock
    (the conventional baseline's rest-to-rest blends before issue 13) pays for its timing.

Each comes as ``*_rms`` and ``*_max``; :func:`plan_errors` gives the plan's own
``path_error_*`` (the plan's ``ee_error_*`` is its task error).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from models.dynamics import Dynamics
from planner.tasks import Task

__all__ = [
    "PATH_SAMPLES_PER_S",
    "geometric_path",
    "path_distance",
    "plan_errors",
    "rollout_errors",
]

#: Samples of the geometric path per second of task time (plus its waypoints).
PATH_SAMPLES_PER_S = 500


def geometric_path(task: Task) -> np.ndarray:
    """``(M, 3)`` points [m] of the task's raw path: ``PATH_SAMPLES_PER_S`` per second of
    ``[0, duration]`` and the waypoint times (the corners), in time order."""
    n = max(2, int(np.ceil(task.duration * PATH_SAMPLES_PER_S)) + 1)
    t = np.linspace(0.0, task.duration, n)
    if task.waypoints is not None:
        t = np.union1d(t, np.clip(np.asarray(task.waypoints[0], dtype=float), 0, task.duration))
    return task.raw_position(t)


def path_distance(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``points`` ``(K, 3)`` to the polyline through ``path``
    ``(M, 3)`` (M >= 2): the nearest vertex (k-d tree), then the two segments at it.

    Exact for the polyline when its segments are short next to the distances between its
    non-adjacent parts (dense samples of a path that does not fold onto itself).
    """
    pts = np.asarray(points, dtype=float)
    P = np.asarray(path, dtype=float)
    _, i = cKDTree(P).query(pts)
    best = np.linalg.norm(pts - P[i], axis=1)
    for a, b in ((i - 1, i), (i, i + 1)):
        ok = (a >= 0) & (b < len(P))
        a, b = np.clip(a, 0, len(P) - 1), np.clip(b, 0, len(P) - 1)
        seg = P[b] - P[a]
        length2 = np.einsum("ij,ij->i", seg, seg)
        s = np.einsum("ij,ij->i", pts - P[a], seg) / np.where(length2 > 0, length2, 1.0)
        foot = P[a] + np.clip(s, 0.0, 1.0)[:, None] * seg
        d = np.linalg.norm(pts - foot, axis=1)
        best = np.where(ok, np.minimum(best, d), best)
    return best


def _stats(name: str, err: np.ndarray) -> dict[str, float]:
    return {f"{name}_rms": float(np.sqrt(np.nanmean(err**2))), f"{name}_max": float(np.nanmax(err))}


def rollout_errors(
    dyn: Dynamics, task: Task, t: np.ndarray, q_ref: np.ndarray, ee: np.ndarray
) -> dict[str, float]:
    """``own_error_*``, ``path_error_*``, ``task_error_*`` [m] of a closed-loop run.

    Parameters
    ----------
    dyn
        The nominal dynamics (its forward kinematics gives the plan's end-effector).
    task
        The task, anchored where the plan anchored it.
    t, q_ref, ee
        The rollout's times [s] (K,), reference configurations (K, 6+n) and true
        end-effector positions (K, 3) [m] (a run that flies its plan exactly has
        ``ee = ee(q_ref)``: zero own error).
    """
    ee_plan = np.asarray(dyn.ee_position(np.asarray(q_ref)))
    out = _stats("own_error", np.linalg.norm(ee - ee_plan, axis=1))
    out |= _stats("path_error", path_distance(ee, geometric_path(task)))
    out |= _stats("task_error", np.linalg.norm(ee - task.position(t), axis=1))
    return out


def plan_errors(task: Task, ee: np.ndarray) -> dict[str, Any]:
    """``path_error_rms`` / ``_max`` [m] of a plan's end-effector ``ee`` (N+1, 3)."""
    return _stats("path_error", path_distance(ee, geometric_path(task)))

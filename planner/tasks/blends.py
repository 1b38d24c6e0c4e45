"""Conventional planning paths: straight segments with parabolic blends through waypoints.

The path of the conventional method (Craig 1989; Fu 1987): constant-velocity segments
between timed waypoints, joined by constant-acceleration (parabolic) blends. It is C1 with
piecewise-constant acceleration. :func:`parabolic_blend_path` runs from rest to rest
(blends at both ends); :func:`corner_blend_path` keeps the waypoints' own timing, with
blends at the interior waypoints only (the conventional path on a task's clock).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from planner.tasks.checks import bad, numeric_array, positive, valid_points, valid_times
from planner.tasks.curves import PiecewisePolynomial

__all__ = [
    "blend_durations",
    "blend_json",
    "corner_blend_path",
    "default_blend",
    "parabolic_blend_path",
]


def default_blend(t: np.ndarray) -> float:
    """Default blend time [s]: a quarter of the shortest segment of the waypoint times ``t``."""
    return 0.25 * float(np.min(np.diff(t)))


def blend_json(t: np.ndarray, blend_time: Any) -> float | list[float]:
    """The (validated) blend time as JSON: a float, or a list of floats per waypoint."""
    if blend_time is None:
        return default_blend(t)
    if np.ndim(blend_time) == 0:
        return float(blend_time)
    return [float(v) for v in np.asarray(blend_time, dtype=np.float64)]


def blend_durations(blend_time: Any, t: np.ndarray, field: str) -> np.ndarray:
    """The blend duration ``tb`` [s] at each waypoint, ``(n + 1,)``, checked to fit.

    ``blend_time`` is a number, a list of ``n + 1`` numbers (> 0), or None (the default
    :func:`default_blend`); ``t`` are the checked waypoint times [s]; errors name
    ``{field}.blend_time``.
    """
    n = t.shape[0] - 1
    fb = f"{field}.blend_time"
    if blend_time is None:
        tb = np.full(n + 1, default_blend(t))
    elif np.ndim(blend_time) == 0:
        tb = np.full(n + 1, positive(blend_time, fb))
    else:
        arr = numeric_array(blend_time, fb)
        if arr.shape != (n + 1,):
            raise bad(
                f"{fb} must be a number or a list of {n + 1} numbers, got shape {arr.shape}", fb
            )
        tb = np.array([positive(v, f"{fb}[{i}]") for i, v in enumerate(arr)])
    d = np.diff(t)
    # time each segment gives to blends: full blend at the ends, half blend at via points
    occ_start = np.where(np.arange(n) == 0, tb[:-1], 0.5 * tb[:-1])
    occ_end = np.where(np.arange(n) == n - 1, tb[1:], 0.5 * tb[1:])
    over = occ_start + occ_end - d
    if np.any(over > 1e-12 * np.maximum(d, 1.0)):
        j = int(np.argmax(over))
        raise bad(
            f"{fb} = {blend_time!r} s is too long: the blends on segment {j} "
            f"(t = {t[j]} .. {t[j + 1]} s) need {occ_start[j] + occ_end[j]:.6g} s > "
            f"{d[j]:.6g} s; the default is 0.25 * shortest segment = {default_blend(t):.6g} s",
            fb,
        )
    return tb


def parabolic_blend_path(
    times: Any,
    points: Any,
    blend_time: Any = None,
    *,
    field: str = "waypoints",
) -> PiecewisePolynomial:
    """Straight segments with parabolic blends through timed waypoints (Craig 1989; Fu 1987).

    The path starts at ``points[0]`` at rest at ``times[0]`` and ends at ``points[-1]`` at
    rest at ``times[-1]``; it passes near (not through) the interior waypoints.

    Linear segment ``j`` (from waypoint ``j`` to ``j+1``, ``d_j = t_{j+1} - t_j``) has
    velocity ``v_j = (p_{j+1} - p_j) / (d_j - [j = 0] tb_0 / 2 - [j = n-1] tb_n / 2)``.
    Interior blends of duration ``tb_k`` are centred on ``t_k`` with constant acceleration
    ``(v_k - v_{k-1}) / tb_k``; they miss ``p_k`` by ``|v_k - v_{k-1}| tb_k / 8``. The
    start blend spans ``[t_0, t_0 + tb_0]`` (acceleration ``v_0 / tb_0`` from rest), the end
    blend ``[t_n - tb_n, t_n]``. The path is C1 with piecewise-constant acceleration (jerk
    0 inside the pieces, impulses at their joints).

    Parameters
    ----------
    times
        ``(n + 1,)`` waypoint times [s], ``n >= 1``, starting at 0, strictly increasing.
    points
        ``(n + 1, 3)`` waypoints [m].
    blend_time
        Blend duration ``tb`` [s], scalar or ``(n + 1,)`` per waypoint; > 0; the blends on a
        segment must fit in it (``[j=0] tb_0 + tb_{j}/2 ... <= d_j``). Default
        ``0.25 * min_j d_j``.
    field
        Field prefix used in error messages (``"task.waypoints"`` from :func:`load_task`).

    Returns
    -------
    PiecewisePolynomial
        Degree-2 pieces, ``(len(t), 3)`` from ``position/velocity/acceleration/jerk``.
    """
    t = valid_times(times, f"{field}.t")
    p = valid_points(points, f"{field}.p", t.shape[0])
    n = t.shape[0] - 1
    tb = blend_durations(blend_time, t, field)
    eff = np.diff(t)  # segment durations, less half the end blends on the first and last
    eff[0] -= 0.5 * tb[0]
    eff[-1] -= 0.5 * tb[-1]
    v = (p[1:] - p[:-1]) / eff[:, None]  # (n, 3) segment velocities

    def line(j: int, tt: float) -> np.ndarray:  # position of segment j's line at time tt
        ref = t[j] + (0.5 * tb[0] if j == 0 else 0.0)
        return p[j] + v[j] * (tt - ref)

    breaks: list[float] = []
    coeffs: list[np.ndarray] = []

    def add(t0: float, t1: float, c0: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> None:
        if t1 - t0 > 1e-12 * max(1.0, abs(t1)):
            if not breaks:
                breaks.append(t0)
            breaks.append(t1)
            coeffs.append(np.stack([c0, c1, c2]))

    # start blend from rest
    a0 = v[0] / tb[0]
    add(t[0], t[0] + tb[0], p[0], np.zeros(3), 0.5 * a0)
    for j in range(n):
        seg_start = t[j] + (tb[0] if j == 0 else 0.5 * tb[j])
        seg_end = t[j + 1] - (tb[-1] if j == n - 1 else 0.5 * tb[j + 1])
        add(seg_start, seg_end, line(j, seg_start), v[j], np.zeros(3))
        if j < n - 1:  # via blend at waypoint j+1
            k = j + 1
            b0 = t[k] - 0.5 * tb[k]
            acc = (v[k] - v[j]) / tb[k]
            add(b0, t[k] + 0.5 * tb[k], line(j, b0), v[j], 0.5 * acc)
    # end blend to rest
    b0 = t[-1] - tb[-1]
    add(b0, t[-1], line(n - 1, b0), v[-1], -0.5 * v[-1] / tb[-1])
    # tiny rounding at the joints: the breaks must be strictly increasing and end at t[-1]
    breaks[-1] = float(t[-1])
    return PiecewisePolynomial.from_pieces(np.array(breaks), np.array(coeffs))


def corner_blend_path(times: Any, points: Any, blend_time: float) -> PiecewisePolynomial:
    """Straight segments through timed waypoints on their own timing, with parabolic
    blends of ``blend_time`` centred on the interior waypoints (Craig 1989, via points).

    Segment ``j`` is the line through ``p_j`` at ``t_j`` and ``p_{j+1}`` at ``t_{j+1}``
    (velocity ``v_j = (p_{j+1} - p_j) / (t_{j+1} - t_j)``); an interior waypoint ``k`` is
    replaced by a constant-acceleration blend on ``[t_k - tb/2, t_k + tb/2]``, which
    misses ``p_k`` by ``|v_k - v_{k-1}| tb / 8``. There is no blend at the ends: the path
    starts at ``p_0`` with ``v_0`` and ends at ``p_n`` with ``v_{n-1}`` (a clock that starts
    and stops at rest, :class:`~planner.tasks.warp.TimeWarp`, brings it to rest). Away
    from the blends the path *is* the polyline through the waypoints, at their times.

    Parameters
    ----------
    times
        ``(n + 1,)`` waypoint times [s], ``n >= 1``, starting at 0, strictly increasing.
    points
        ``(n + 1, 3)`` waypoints [m].
    blend_time
        ``tb`` [s], > 0, at most every interior segment's duration and twice the first
        and last segment's.

    Returns
    -------
    PiecewisePolynomial
        Degree-2 pieces, ``(len(t), 3)`` from ``position/velocity/acceleration``.
    """
    t = valid_times(times, "waypoints.t")
    p = valid_points(points, "waypoints.p", t.shape[0])
    tb = positive(blend_time, "blend_time")
    n = t.shape[0] - 1
    d = np.diff(t)
    need = np.full(n, tb)
    need[0] -= 0.5 * tb
    need[-1] -= 0.5 * tb
    if np.any(need > d * (1 + 1e-12)):  # n = 1: need = 0, no blend
        j = int(np.argmax(need - d))
        raise bad(
            f"blend_time = {tb:g} s is too long for segment {j} "
            f"(t = {t[j]:g} .. {t[j + 1]:g} s): its blends need {need[j]:.6g} s",
            "blend_time",
        )
    v = (p[1:] - p[:-1]) / d[:, None]  # (n, 3)
    breaks: list[float] = [float(t[0])]
    coeffs: list[np.ndarray] = []

    def add(t1: float, c0: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> None:
        if t1 - breaks[-1] > 1e-12 * max(1.0, abs(t1)):
            breaks.append(t1)
            coeffs.append(np.stack([c0, c1, c2]))

    for j in range(n):
        start = float(t[j]) + (0.5 * tb if j > 0 else 0.0)
        end = float(t[j + 1]) - (0.5 * tb if j < n - 1 else 0.0)
        add(end, p[j] + v[j] * (start - t[j]), v[j], np.zeros(3))
        if j < n - 1:  # via blend at waypoint j + 1
            acc = (v[j + 1] - v[j]) / tb
            add(float(t[j + 1]) + 0.5 * tb, p[j] + v[j] * (end - t[j]), v[j], 0.5 * acc)
    breaks[-1] = float(t[-1])
    return PiecewisePolynomial.from_pieces(np.array(breaks), np.array(coeffs))

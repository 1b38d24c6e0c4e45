"""User tasks: timed waypoints (parabolic blends) and timed samples (a C2 cubic spline).

``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": tb, "dt": dt}}``
    straight segments with parabolic blends
    (:func:`~planner.tasks.blends.parabolic_blend_path`).
``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "natural"|"rest", "dt": dt}}``
    C2 cubic spline through the samples (:func:`cubic_spline_path`).

Times start at 0 and increase strictly. The positions are offsets from the end-effector
start: if ``p[0]`` is not 0 the whole path is shifted by ``-p[0]``. ``dt`` defaults to
``min(0.05, duration / 100)`` s. :mod:`planner.tasks.specs` reads the specs above and calls
:func:`waypoint_task` and :func:`sample_task`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from models._arrays import readonly
from planner.tasks.blends import blend_json, parabolic_blend_path
from planner.tasks.checks import bad, valid_points, valid_times
from planner.tasks.curves import PiecewisePolynomial, polyline
from planner.tasks.task import Task

__all__ = ["check_boundary", "cubic_spline_path", "default_dt", "sample_task", "waypoint_task"]


def default_dt(duration: float) -> float:
    """Suggested time step of a user task: ``min(0.05, duration / 100)`` [s]."""
    return min(0.05, duration / 100.0)


def check_boundary(boundary: Any, field: str) -> None:
    """``boundary`` must be ``"natural"`` or ``"rest"``; errors name ``{field}.boundary``."""
    if boundary not in ("natural", "rest"):  # not the dict: a list here is an error, no TypeError
        raise bad(
            f"{field}.boundary = {boundary!r}; allowed: ['natural', 'rest']", f"{field}.boundary"
        )


def cubic_spline_path(
    times: Any, points: Any, boundary: str = "natural", *, field: str = "samples"
) -> PiecewisePolynomial:
    """C2 cubic spline through samples ``(t_i, p_i)`` [s, m], (numpy only, tridiagonal solve).

    Second derivatives ``M_i`` solve ``h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} =
    6 (delta_i - delta_{i-1})`` with ``delta_i = (p_{i+1} - p_i) / h_i``, closed by
    ``boundary="natural"`` (``M_0 = M_n = 0``) or ``"rest"`` (zero velocity at both ends:
    ``2 h_0 M_0 + h_0 M_1 = 6 delta_0``, ``h_{n-1} M_{n-1} + 2 h_{n-1} M_n = -6 delta_{n-1}``).
    The spline interpolates every sample exactly; its jerk is
    piecewise constant.

    Parameters
    ----------
    times
        ``(n + 1,)`` sample times [s], ``n >= 1``, starting at 0, strictly increasing.
    points
        ``(n + 1, 3)`` samples [m].
    boundary
        ``"natural"`` or ``"rest"``.
    field
        Field prefix used in error messages (``"task.samples"`` from ``load_task``).
    """
    t = valid_times(times, f"{field}.t")
    p = valid_points(points, f"{field}.p", t.shape[0])
    check_boundary(boundary, field)
    n = t.shape[0] - 1
    h = np.diff(t)
    delta = np.diff(p, axis=0) / h[:, None]  # (n, 3)
    # tridiagonal system over M_0..M_n: sub (lower), diag, sup (upper), rhs
    lower = np.zeros(n + 1)
    diag = np.ones(n + 1)
    upper = np.zeros(n + 1)
    rhs = np.zeros((n + 1, 3))
    if n >= 2:
        lower[1:n] = h[:-1]
        diag[1:n] = 2.0 * (h[:-1] + h[1:])
        upper[1:n] = h[1:]
        rhs[1:n] = 6.0 * (delta[1:] - delta[:-1])
    if boundary == "rest":
        diag[0], upper[0], rhs[0] = 2.0 * h[0], h[0], 6.0 * delta[0]
        lower[n], diag[n], rhs[n] = h[-1], 2.0 * h[-1], -6.0 * delta[-1]
    # Thomas algorithm (diagonally dominant)
    cp = np.zeros(n + 1)
    dp = np.zeros((n + 1, 3))
    cp[0] = upper[0] / diag[0]
    dp[0] = rhs[0] / diag[0]
    for i in range(1, n + 1):
        den = diag[i] - lower[i] * cp[i - 1]
        cp[i] = upper[i] / den
        dp[i] = (rhs[i] - lower[i] * dp[i - 1]) / den
    M = np.zeros((n + 1, 3))
    M[n] = dp[n]
    for i in range(n - 1, -1, -1):
        M[i] = dp[i] - cp[i] * M[i + 1]
    c = np.zeros((n, 4, 3))
    c[:, 0] = p[:-1]
    c[:, 1] = delta - h[:, None] * (2.0 * M[:-1] + M[1:]) / 6.0
    c[:, 2] = 0.5 * M[:-1]
    c[:, 3] = (M[1:] - M[:-1]) / (6.0 * h[:, None])
    return PiecewisePolynomial(t, c)


def waypoint_task(
    t: np.ndarray, p: np.ndarray, blend_time: Any = None, dt: float | None = None
) -> Task:
    """Straight segments with parabolic blends through waypoints (checked times and points).

    Parameters
    ----------
    t
        ``(n + 1,)`` waypoint times [s], from 0, strictly increasing.
    p
        ``(n + 1, 3)`` waypoints [m]; the task is their offsets from ``p[0]``.
    blend_time
        [s], scalar or per waypoint; default a quarter of the shortest segment.
    dt
        Suggested time step [s], default :func:`default_dt`.
    """
    p = p - p[0]
    path = parabolic_blend_path(t, p, blend_time, field="task.waypoints")
    duration = float(t[-1])
    dt = default_dt(duration) if dt is None else dt
    tb = blend_json(t, blend_time)
    return Task(
        name="waypoints",
        duration=duration,
        dt=dt,
        reference=path,
        raw=polyline(t, p),
        waypoints=(readonly(t), readonly(p)),
        description=f"{len(t)} waypoints, straight segments with parabolic blends",
        spec={"waypoints": {"t": t.tolist(), "p": p.tolist(), "blend_time": tb, "dt": dt}},
        param_values={"blend_time": tb, "dt": dt},
    )


def sample_task(
    t: np.ndarray, p: np.ndarray, boundary: str = "natural", dt: float | None = None
) -> Task:
    """C2 cubic spline through samples (checked times and points; see :func:`cubic_spline_path`).

    ``p`` ``(n + 1, 3)`` [m] at ``t`` [s]; the task is their offsets from ``p[0]``; ``dt`` [s]
    defaults to :func:`default_dt`.
    """
    p = p - p[0]
    path = cubic_spline_path(t, p, boundary, field="task.samples")
    duration = float(t[-1])
    dt = default_dt(duration) if dt is None else dt
    return Task(
        name="samples",
        duration=duration,
        dt=dt,
        reference=path,
        raw=polyline(t, p),
        description=f"{len(t)} samples, C2 cubic spline ({boundary} ends)",
        spec={"samples": {"t": t.tolist(), "p": p.tolist(), "boundary": boundary, "dt": dt}},
        param_values={"boundary": boundary, "dt": dt},
    )

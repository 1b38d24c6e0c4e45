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
from scipy.interpolate import CubicSpline

from models._arrays import readonly
from planner.tasks.blends import blend_json, parabolic_blend_path
from planner.tasks.checks import bad, valid_points, valid_times
from planner.tasks.curves import PiecewisePolynomial, polyline
from planner.tasks.task import Task

__all__ = ["check_boundary", "cubic_spline_path", "default_dt", "sample_task", "waypoint_task"]

# boundary name -> scipy bc_type: "rest" is the clamped spline with zero end velocity
_BOUNDARIES = {"natural": "natural", "rest": "clamped"}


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
    """C2 cubic spline through samples ``(t_i, p_i)`` [s, m] (scipy's ``CubicSpline``).

    The cubic pieces join with equal position, velocity and acceleration at every sample
    and interpolate every sample exactly; the jerk is piecewise constant. The two end
    conditions close the system: ``boundary="natural"`` gives zero acceleration at both
    ends, ``"rest"`` zero velocity at both ends (scipy's ``bc_type="clamped"``).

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
    return PiecewisePolynomial(CubicSpline(t, p, axis=0, bc_type=_BOUNDARIES[boundary]))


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

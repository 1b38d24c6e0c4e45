"""Figures of merit of a plan (task error, actuator use against limits, drag, smoothness)."""

from __future__ import annotations

import numpy as np

__all__ = ["hermite_midpoints", "hermite_points", "plan_metrics"]


def _trapz(y: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def hermite_points(
    t: np.ndarray,
    x: np.ndarray,
    x_dot: np.ndarray,
    s: float,
    intervals: np.ndarray | None = None,
) -> np.ndarray:
    """Values (N, n) at ``t_k + s h_k`` (``0 <= s <= 1``; on the ``intervals`` (indices
    ``k``) only, when given) of the cubic Hermite interpolant
    of the node values ``x`` (N+1, n) with derivatives ``x_dot`` (N+1, n) at the times
    ``t`` (N+1,), ``h_k = t_{k+1} - t_k``:

    .. math::
        x(s) = (2s^3 - 3s^2 + 1) x_k + (s^3 - 2s^2 + s) h_k \\dot x_k
             + (-2s^3 + 3s^2) x_{k+1} + (s^3 - s^2) h_k \\dot x_{k+1}

    (exact for cubic polynomials).
    """
    k = np.arange(len(t) - 1) if intervals is None else np.asarray(intervals)
    h = (t[k + 1] - t[k])[:, None]
    s2, s3 = s * s, s * s * s
    return (
        (2 * s3 - 3 * s2 + 1) * x[k]
        + (s3 - 2 * s2 + s) * h * x_dot[k]
        + (-2 * s3 + 3 * s2) * x[k + 1]
        + (s3 - s2) * h * x_dot[k + 1]
    )


def hermite_midpoints(t: np.ndarray, x: np.ndarray, x_dot: np.ndarray) -> np.ndarray:
    """:func:`hermite_points` at ``s = 1/2``:

    .. math::
        x_{k+1/2} = \\tfrac12 (x_k + x_{k+1}) + \\tfrac{h_k}8 (\\dot x_k - \\dot x_{k+1}).
    """
    return hermite_points(t, x, x_dot, 0.5)


def plan_metrics(
    t: np.ndarray,
    q: np.ndarray,
    w: np.ndarray,
    w_dot: np.ndarray,
    F: np.ndarray,
    ee: np.ndarray,
    ee_ref: np.ndarray,
    limits: np.ndarray,
    actuator_names: list[str],
    drag: np.ndarray | None = None,
    ee_raw: np.ndarray | None = None,
    limit_tol: float = 1e-6,
    joint_limits: np.ndarray | None = None,
) -> dict:
    """Per-plan metrics (JSON-able floats).

    ``ee_error_max/rms`` [m] against the tracked (smooth) reference, ``raw_error_*``
    against the raw path if given; per actuator ``peak / limit`` (the limit on the side
    of the peak) and time over the limits [s]; ``effort_integral = int |F|^2 dt``
    [N^2 s]; ``drag_norm_integral = int |D(q,w) w| dt`` [N s]; vehicle peak linear and
    angular acceleration [m/s^2, rad/s^2] and peak speed [m/s]; ``joint_limit_excess``
    [rad] (0 when every joint stays inside its limits) and peak |roll|, |pitch| [rad].
    """
    dt = np.diff(t)
    err = np.linalg.norm(ee - ee_ref, axis=1)
    out: dict = {
        "ee_error_max": float(err.max()),
        "ee_error_rms": float(np.sqrt(np.mean(err**2))),
        "ee_error_final": float(err[-1]),
    }
    if ee_raw is not None:
        raw = np.linalg.norm(ee - ee_raw, axis=1)
        out["raw_error_max"] = float(raw.max())
        out["raw_error_rms"] = float(np.sqrt(np.mean(raw**2)))
    lo, hi = limits[:, 0], limits[:, 1]
    peak_pos = np.max(F, axis=0)
    peak_neg = np.min(F, axis=0)
    ratio = np.maximum(
        np.where(hi > 0, peak_pos / np.where(hi > 0, hi, 1.0), 0.0),
        np.where(lo < 0, peak_neg / np.where(lo < 0, lo, -1.0), 0.0),
    )
    over = (F > hi + limit_tol * np.maximum(1.0, np.abs(hi))) | (
        F < lo - limit_tol * np.maximum(1.0, np.abs(lo))
    )
    time_over = (over * dt[:, None]).sum(axis=0)
    out["thrust_peak_ratio"] = {n: float(r) for n, r in zip(actuator_names, ratio)}
    out["thrust_peak_ratio_max"] = float(ratio.max())
    out["time_over_limit"] = {n: float(x) for n, x in zip(actuator_names, time_over)}
    out["time_over_limits"] = float((over.any(axis=1) * dt).sum())
    out["actuators_over_limits"] = [n for n, x in zip(actuator_names, time_over) if x > 0]
    out["effort_integral"] = float(np.sum(np.sum(F**2, axis=1) * dt))
    if drag is not None:
        out["drag_norm_integral"] = _trapz(np.linalg.norm(drag, axis=1), t)
    out["vehicle_peak_acceleration"] = float(np.linalg.norm(w_dot[:, :3], axis=1).max())
    out["vehicle_peak_angular_acceleration"] = float(np.linalg.norm(w_dot[:, 3:6], axis=1).max())
    out["vehicle_peak_speed"] = float(np.linalg.norm(w[:, :3], axis=1).max())
    out["vehicle_acceleration_integral"] = _trapz(np.sum(w_dot[:, :3] ** 2, axis=1), t)
    if q.shape[1] > 6:
        out["joint_peak_rate"] = float(np.abs(w[:, 6:]).max())
        if joint_limits is not None:
            qj = q[:, 6:]
            excess = np.maximum(qj - joint_limits[:, 1], joint_limits[:, 0] - qj)
            out["joint_limit_excess"] = float(max(0.0, excess.max()))  # rad
    out["vehicle_peak_roll_pitch"] = float(np.abs(q[:, 3:5]).max())  # rad
    return out

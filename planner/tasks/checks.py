"""Argument checks shared by the task builders and curves.

Each check returns the value converted (float64 arrays, floats, ints) or raises
:class:`~models.errors.InvalidRequestError` whose ``field`` names the argument, e.g.
``"task.waypoints.t[3]"``, and whose message gives the value and the allowed range.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from models.errors import InvalidRequestError
from planner.requests.common import MAX_POSITION, MAX_TIME, MIN_SPACING

__all__ = [
    "as_times",
    "bad",
    "check_derivative",
    "finite",
    "int_in",
    "numeric_array",
    "positive",
    "valid_points",
    "valid_times",
]


def bad(msg: str, field: str) -> InvalidRequestError:
    """The error for a bad value of ``field`` (to ``raise``)."""
    return InvalidRequestError(msg, field=field)


# ----------------------------------------------------------------- evaluation arguments


def as_times(t: Any, field: str = "t") -> np.ndarray:
    """Scalar or 1-D array of finite times [s] -> 1-D float64 array (a copy)."""
    try:
        arr = np.array(t, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise bad(
            f"{field} must be a number or a 1-D array of numbers [s], got {t!r}", field
        ) from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise bad(f"{field} must be a scalar or a 1-D array [s], got shape {arr.shape}", field)
    if not np.all(np.isfinite(arr)):
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise bad(
            f"{field}[{i}] = {arr[i]} is not finite; times must be finite [s]", f"{field}[{i}]"
        )
    return arr


def check_derivative(derivative: Any, max_order: int | None = 3) -> int:
    """The derivative order ``k`` as an int in ``[0, max_order]`` (no upper bound if None)."""
    if isinstance(derivative, bool) or not isinstance(derivative, (int, np.integer)):
        raise bad(
            f"derivative must be an integer in [0, {max_order}], got {derivative!r}", "derivative"
        )
    d = int(derivative)
    if d < 0 or (max_order is not None and d > max_order):
        raise bad(f"derivative = {d} is out of range; allowed [0, {max_order}]", "derivative")
    return d


# ------------------------------------------------------------------- arrays of numbers


def numeric_array(value: Any, field: str) -> np.ndarray:
    """``value`` as a float64 array; ragged lists and non-numbers are errors."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged lists
        raise bad(f"{field} must be an array of numbers, got {value!r:.80}", field) from exc
    if raw.dtype.kind not in "iuf":
        raise bad(f"{field} must contain only numbers, got dtype {raw.dtype}", field)
    return raw.astype(np.float64)


def valid_times(value: Any, field: str, min_points: int = 2) -> np.ndarray:
    """Task times [s]: 1-D, finite, starting at 0, strictly increasing, at least
    ``MIN_SPACING`` (1 ms) apart and at most ``MAX_TIME`` (one day)."""
    t = numeric_array(value, field)
    if t.ndim != 1:
        raise bad(f"{field} must be a 1-D list of times [s], got shape {t.shape}", field)
    if t.shape[0] < min_points:
        raise bad(f"{field} has {t.shape[0]} points; at least {min_points} are needed", field)
    for i, v in enumerate(t):
        if not math.isfinite(v):
            raise bad(
                f"{field}[{i}] = {v} is not finite; times must be finite [s]", f"{field}[{i}]"
            )
    if abs(t[0]) > 1e-12:
        raise bad(f"{field}[0] = {t[0]} s; a task starts at t = 0 s", f"{field}[0]")
    t[0] = 0.0
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0]) + 1
        raise bad(
            f"{field}[{i}] = {t[i]} s is not after {field}[{i - 1}] = {t[i - 1]} s; "
            "times must increase strictly",
            f"{field}[{i}]",
        )
    if np.any(steps < MIN_SPACING) or t[-1] > MAX_TIME:
        i = int(np.flatnonzero(steps < MIN_SPACING)[0]) + 1 if np.any(steps < MIN_SPACING) else -1
        raise bad(
            f"{field}[{i}] = {t[i]:.4g} s is out of range; times must be at least "
            f"{MIN_SPACING:g} s apart and at most {MAX_TIME:g} s",
            f"{field}[{i % len(t)}]",
        )
    return t


def valid_points(value: Any, field: str, n: int) -> np.ndarray:
    """``n`` finite ``[x, y, z]`` points [m], ``(n, 3)``, each coordinate within
    ``+-MAX_POSITION`` (100 km)."""
    p = numeric_array(value, field)
    if p.ndim != 2 or p.shape[1] != 3:
        raise bad(f"{field} must be a list of [x, y, z] points [m], got shape {p.shape}", field)
    if p.shape[0] != n:
        raise bad(f"{field} has {p.shape[0]} points but t has {n}; they must match", field)
    for i in range(n):
        if not np.all(np.isfinite(p[i])):
            raise bad(f"{field}[{i}] = {p[i].tolist()} is not finite [m]", f"{field}[{i}]")
    far = np.flatnonzero(np.abs(p).max(axis=1) > MAX_POSITION)
    if far.size:
        i = int(far[0])
        raise bad(
            f"{field}[{i}] = {[float(f'{x:.4g}') for x in p[i]]} m is out of range; each "
            f"coordinate must be within +-{MAX_POSITION:g} m",
            f"{field}[{i}]",
        )
    return p


# ----------------------------------------------------------------------------- numbers


def positive(
    value: Any, field: str, *, allow_zero: bool = False, upper: float | None = None
) -> float:
    """A number in ``(0, upper]`` (``[0, upper]`` with ``allow_zero``; no bound if None)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise bad(f"{field} = {value!r} must be a number", field)
    v = float(value)
    lo_ok = v >= 0.0 if allow_zero else v > 0.0
    if not math.isfinite(v) or not lo_ok or (upper is not None and v > upper):
        rng = ("[0" if allow_zero else "(0") + (f", {upper}]" if upper is not None else ", inf)")
        raise bad(f"{field} = {value!r} is out of range; allowed {rng}", field)
    return v


def finite(value: Any, field: str) -> float:
    """A finite number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise bad(f"{field} = {value!r} must be a number", field)
    v = float(value)
    if not math.isfinite(v):
        raise bad(f"{field} = {value!r} must be finite", field)
    return v


def int_in(value: Any, field: str, lo: int, hi: int) -> int:
    """An integer in ``[lo, hi]`` (booleans are not integers here)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise bad(f"{field} = {value!r} must be an integer in [{lo}, {hi}]", field)
    if not lo <= int(value) <= hi:
        raise bad(f"{field} = {value} is out of range; allowed [{lo}, {hi}]", field)
    return int(value)

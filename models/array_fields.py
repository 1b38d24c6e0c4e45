"""Fixed-shape numeric fields of descriptions (robot files): :func:`array`, :func:`limits_pair`.

Field types for declared models (:mod:`models.declared`) whose values are small arrays of
a fixed shape: a vector (3,), a matrix (3, 3) or (6, 6) (or its diagonal, given as a
list), a ``[min, max]`` pair. A value is converted to a float array and checked entry by
entry; an error names the entry (``thrusters[0].position[1]``), its value and the allowed
range, as request arrays do (:mod:`planner.requests.arrays` holds the wire's arrays:
compact base64, sizes checked before decoding).
"""

from __future__ import annotations

import math
import reprlib
from typing import Annotated, Any

import numpy as np
from pydantic import PlainValidator

from models.declared import HERE, custom_error, fmt

__all__ = ["array", "limits_pair", "short_repr"]


def short_repr(value: Any) -> str:
    """A bounded repr of ``value`` for a message (a 10,000-deep list has no repr)."""
    short = reprlib.Repr()
    short.maxlevel, short.maxlist, short.maxstring, short.maxother = 3, 8, 48, 48
    return short.repr(value)


def _as_diagonal(value: Any, n: int) -> Any:
    """``diag(value)`` for a list of ``n`` numbers, else ``value`` (checked after)."""
    try:
        arr = np.asarray(value, dtype=float) if isinstance(value, list) else None
    except (TypeError, ValueError, OverflowError, RecursionError):
        return value
    return np.diag(arr) if arr is not None and arr.shape == (n,) else value


def _range(lo: float | None, hi: float | None) -> str:
    return f"[{fmt(-math.inf if lo is None else lo)}, {fmt(math.inf if hi is None else hi)}]"


def array(
    *shape: int,
    lo: float | None = None,
    hi: float | None = None,
    diagonal: bool = False,
    unit: str = "",
) -> Any:
    """Field type of a float array of ``shape`` with every entry finite and in ``[lo,
    hi]`` (``diagonal``: a list of ``n`` numbers is an ``n x n`` diagonal matrix)."""

    def validate(value: Any) -> np.ndarray:
        given = _as_diagonal(value, shape[0]) if diagonal else value
        try:
            arr = np.asarray(given, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError):
            raise custom_error(
                f"{HERE} must be a numeric array of shape {list(shape)}, got {short_repr(value)}"
            ) from None
        if arr.shape != shape:
            raise custom_error(f"{HERE} must have shape {list(shape)}, got shape {list(arr.shape)}")
        for bad, rule in (
            (~np.isfinite(arr), "is not finite; finite values required"),
            (arr < lo if lo is not None else None, f"is out of range; allowed {_range(lo, hi)}"),
            (arr > hi if hi is not None else None, f"is out of range; allowed {_range(lo, hi)}"),
        ):
            if bad is not None and np.any(bad):
                index = np.unravel_index(int(np.flatnonzero(bad)[0]), arr.shape)
                where = "".join(f"[{int(i)}]" for i in index)
                raise custom_error(
                    f"{HERE}{where} = {fmt(float(arr[index]))}{unit} {rule}{unit}", where
                )
        return arr

    return Annotated[np.ndarray, PlainValidator(validate)]


def limits_pair(abs_max: float, min_span: float = 0.0, unit: str = "") -> Any:
    """Field type of ``[min, max]``: finite, ``min < max`` by at least ``min_span``, both
    within ``+-abs_max``."""

    def validate(value: Any) -> np.ndarray:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError):
            arr = None
        if arr is None or arr.shape != (2,) or not np.all(np.isfinite(arr)) or not arr[0] < arr[1]:
            raise custom_error(
                f"{HERE} must be [min, max] with finite min < max, got {short_repr(value)}"
            )
        if np.abs(arr).max() > abs_max or arr[1] - arr[0] < min_span:
            raise custom_error(
                f"{HERE} = [{fmt(float(arr[0]))}, {fmt(float(arr[1]))}]{unit} is out of range; "
                f"min < max must lie within {_range(-abs_max, abs_max)}{unit} and max - min be "
                f"at least {fmt(min_span)}{unit}"
            )
        return arr

    return Annotated[np.ndarray, PlainValidator(validate)]

"""Validated reading of nested description dicts by hand: the thruster presets' reader.

Robot files are declared models (:mod:`models.robot_spec`), as requests are; the
thruster presets (:mod:`models.thrusters.params`, owned with the thruster models) still
read their TOML with :class:`FieldReader`, whose errors are worded the same way (field
path, value, allowed range; :func:`models.declared.unknown_key` for unknown keys). It
raises only the exception class it is given.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from models.declared import NAME_RE, fmt, unknown_key
from models.errors import UVMSPlannerError

__all__ = ["FieldReader"]


class FieldReader:
    """Read typed values out of a mapping, raising ``error_cls`` with the field path.

    Parameters
    ----------
    data
        The mapping (e.g. a parsed TOML table).
    path
        Dotted path of ``data`` itself (``"joints[1].link"``); ``""`` at the root.
    error_cls
        Exception class raised on bad input (a ``UVMSPlannerError`` subclass).
    source
        File name (or other origin) prefixed to messages.
    """

    def __init__(
        self,
        data: Any,
        path: str,
        error_cls: type[UVMSPlannerError],
        source: str = "",
    ) -> None:
        self.error_cls = error_cls
        self.source = source
        self.path = path
        if not isinstance(data, Mapping):
            self.fail(path or "<root>", f"must be a table/object, got {type(data).__name__}")
        self.data = data
        self._used: set[str] = set()

    # -- plumbing --------------------------------------------------------------------
    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, field: str, message: str) -> None:
        prefix = f"{self.source}: " if self.source else ""
        raise self.error_cls(f"{prefix}{field}: {message}", field=field)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = None) -> Any:
        self._used.add(key)
        return self.data.get(key, default)

    def sub(self, key: str, required: bool = False) -> FieldReader | None:
        if key not in self.data:
            if required:
                self.fail(self.field(key), "is required (a table)")
            return None
        self._used.add(key)
        return FieldReader(self.data[key], self.field(key), self.error_cls, self.source)

    def subs(self, key: str) -> list[FieldReader]:
        """A list of tables (TOML array of tables)."""
        if key not in self.data:
            return []
        self._used.add(key)
        items = self.data[key]
        if not isinstance(items, list):
            self.fail(self.field(key), "must be a list of tables")
        return [
            FieldReader(item, f"{self.field(key)}[{i}]", self.error_cls, self.source)
            for i, item in enumerate(items)
        ]

    def reject_unknown(self, allowed: Iterable[str] | None = None) -> None:
        """Raise on keys that were not read (or not in ``allowed``)."""
        known = set(allowed) if allowed is not None else self._used
        unknown = sorted(set(self.data) - known)
        if unknown:
            path = self.field(unknown[0])
            text = unknown_key(path, known, root="the file")  # the one wording
            self.fail(path, text[len(path) + 2 :])

    # -- typed readers ---------------------------------------------------------------
    def string(
        self,
        key: str,
        default: str | None = None,
        choices: Iterable[str] = (),
        max_length: int = 1000,
    ) -> str:
        value = self.raw(key, default)
        if value is None:
            self.fail(self.field(key), "is required (a string)")
        if not isinstance(value, str):
            self.fail(self.field(key), f"must be a string, got {_short(value)}")
        choices = list(choices)
        if choices and value not in choices:
            self.fail(self.field(key), f"must be one of {choices}, got {_short(value)}")
        if len(value) > max_length:
            self.fail(self.field(key), f"has {len(value)} characters; at most {max_length}")
        return value

    def name(self, key: str) -> str:
        """A name: 1-64 characters ``[A-Za-z0-9_.-]`` starting with a letter or digit (never
        empty, never a path)."""
        value = self.string(key)
        if not NAME_RE.fullmatch(value):
            self.fail(
                self.field(key),
                "must be a name of 1-64 characters [A-Za-z0-9_.-] starting with a letter or "
                f"digit, got {_short(value)}",
            )
        return value

    def boolean(self, key: str, default: bool | None = None) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            self.fail(self.field(key), f"must be true or false, got {_short(value)}")
        return value

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        min: float | None = None,
        max: float | None = None,
        strict_min: bool = False,
    ) -> float:
        value = self.raw(key, default)
        if value is None:
            self.fail(self.field(key), f"is required (a number{_range(min, max, strict_min)})")
        return self.check_number(self.field(key), value, min=min, max=max, strict_min=strict_min)

    def check_number(
        self,
        field: str,
        value: Any,
        *,
        min: float | None = None,
        max: float | None = None,
        strict_min: bool = False,
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(field, f"must be a number{_range(min, max, strict_min)}, got {_short(value)}")
        try:
            value = float(value)
        except OverflowError:  # an integer past 1e308
            value = math.inf
        if not math.isfinite(value):
            self.fail(field, f"must be finite, got {fmt(value)}")
        if min is not None and (value < min or (strict_min and value <= min)):
            self.fail(field, f"must be {_range(min, max, strict_min).strip()}, got {fmt(value)}")
        if max is not None and value > max:
            self.fail(field, f"must be {_range(min, max, strict_min).strip()}, got {fmt(value)}")
        return value

    def array(
        self,
        key: str,
        shape: tuple[int, ...],
        default: Any = None,
        *,
        min: float | None = None,
        max: float | None = None,
        abs_max: float | None = None,
    ) -> np.ndarray:
        value = self.raw(key, default)
        if value is None:
            self.fail(self.field(key), f"is required (an array of shape {list(shape)})")
        return self.check_array(self.field(key), value, shape, min=min, max=max, abs_max=abs_max)

    def check_array(
        self,
        field: str,
        value: Any,
        shape: tuple[int, ...],
        *,
        min: float | None = None,
        max: float | None = None,
        abs_max: float | None = None,
    ) -> np.ndarray:
        """``value`` as a float array of ``shape``; entries in ``[min, max]`` and within
        ``+-abs_max`` (each bound optional); errors name the first offending entry."""
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError):
            self.fail(field, f"must be a numeric array of shape {list(shape)}, got {_short(value)}")
        if arr.shape != tuple(shape):
            self.fail(field, f"must have shape {list(shape)}, got shape {list(arr.shape)}")
        for bad, rule in (
            (~np.isfinite(arr), "must be finite"),
            (arr < min if min is not None else None, f"must be >= {fmt(min)}"),
            (arr > max if max is not None else None, f"must be <= {fmt(max)}"),
            (
                np.abs(arr) > abs_max if abs_max is not None else None,
                f"must be within [{fmt(-abs_max)}, {fmt(abs_max)}]" if abs_max else "",
            ),
        ):
            if bad is not None and np.any(bad):
                index = np.unravel_index(int(np.flatnonzero(bad)[0]), arr.shape)
                where = "".join(f"[{int(i)}]" for i in index)
                self.fail(field, f"entry {where} = {fmt(float(arr[index]))} {rule}")
        return arr

    def limits(
        self, key: str, default: Any = None, *, abs_max: float = math.inf, min_span: float = 0.0
    ) -> np.ndarray:
        """A ``[min, max]`` pair with finite ``min < max``, ``max - min >= min_span`` and
        both within ``+-abs_max``."""
        value = self.raw(key, default)
        fld = self.field(key)
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError, RecursionError):
            arr = None
        if arr is None or arr.shape != (2,) or not np.all(np.isfinite(arr)) or not arr[0] < arr[1]:
            self.fail(fld, f"must be [min, max] with finite min < max, got {_short(value)}")
        if np.abs(arr).max() > abs_max or arr[1] - arr[0] < min_span:
            self.fail(
                fld,
                f"[{fmt(float(arr[0]))}, {fmt(float(arr[1]))}] is out of range: min < max "
                f"must lie within [{fmt(-abs_max)}, {fmt(abs_max)}] and max - min be at "
                f"least {fmt(min_span)}",
            )
        return arr

    def angle_array(
        self, key: str, shape: tuple[int, ...], default: Any = None, *, abs_max: float = 2 * math.pi
    ) -> np.ndarray:
        """Angles in radians under ``key`` or in degrees under ``key + '_deg'``, each within
        ``+-abs_max`` [rad]."""
        deg_key = key + "_deg"
        if self.has(key) and self.has(deg_key):
            self.fail(self.field(deg_key), f"give either {key!r} (rad) or {deg_key!r}, not both")
        if self.has(deg_key):
            return np.deg2rad(self.array(deg_key, shape, abs_max=math.degrees(abs_max)))
        return self.array(key, shape, default, abs_max=abs_max)

    def angle(
        self, key: str, default: float | None = None, *, abs_max: float = 2 * math.pi
    ) -> float:
        """An angle in radians under ``key`` or in degrees under ``key + '_deg'``, within
        ``+-abs_max`` [rad]."""
        deg_key = key + "_deg"
        if self.has(key) and self.has(deg_key):
            self.fail(self.field(deg_key), f"give either {key!r} (rad) or {deg_key!r}, not both")
        if self.has(deg_key):
            deg = math.degrees(abs_max)
            return math.radians(self.number(deg_key, min=-deg, max=deg))
        return self.number(key, default, min=-abs_max, max=abs_max)


def _short(value: Any) -> str:
    """A bounded repr of ``value`` for a message: a few levels and items only (a
    10,000-deep list has no repr)."""
    short = reprlib.Repr()
    short.maxlevel, short.maxlist, short.maxstring, short.maxother = 3, 8, 48, 48
    return short.repr(value)


def _range(min: float | None, max: float | None, strict_min: bool) -> str:
    parts = []
    if min is not None:
        parts.append(f"{'>' if strict_min else '>='} {fmt(min)}")
    if max is not None:
        parts.append(f"<= {fmt(max)}")
    return " " + " and ".join(parts) if parts else ""

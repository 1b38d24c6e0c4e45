"""Actuator limit overrides in requests (:data:`ActuatorLimits`).

``{name: [min, max]}`` or a (p, 2) array [N or N m], thrusters in robot-file order then
the joint motors. Decoding checks the form, ``min < max`` by at least ``MIN_LIMIT_SPAN``
and ``|limit| <= MAX_FORCE``; the names and the row count are checked against the robot
when the request is prepared (:meth:`models.Robot.with_actuator_limits`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any

import numpy as np
from pydantic import PlainSerializer, PlainValidator, WithJsonSchema

from models.declared import HERE, NAME_RE, custom_error, fmt, full_match

from .arrays import REF, decode_array
from .common import MAX_FORCE, MAX_VECTOR, MIN_LIMIT_SPAN

__all__ = ["ActuatorLimits"]


def _limits(value: Any) -> dict[str, tuple[float, float]] | np.ndarray:
    if isinstance(value, Mapping):
        if len(value) > MAX_VECTOR:
            raise custom_error(f"{len(value)} actuator limits; at most {MAX_VECTOR} allowed")
        out: dict[str, tuple[float, float]] = {}
        for key, pair in value.items():
            if not isinstance(key, str) or not NAME_RE.fullmatch(key):
                raise custom_error(f"{HERE}: {fmt(key)} is not an actuator name")
            ok = isinstance(pair, list | tuple) and len(pair) == 2
            if not ok or not all(
                isinstance(x, int | float) and not isinstance(x, bool) and abs(x) < float("inf")
                for x in pair
            ):
                raise custom_error(f"{HERE}.{key} must be [min, max] (finite numbers)", f".{key}")
            lo, hi = float(pair[0]), float(pair[1])
            _check_pair(lo, hi, f".{key}")
            out[key] = (lo, hi)
        return out
    try:
        arr = decode_array(value, HERE, ndim=2, max_rows=MAX_VECTOR, cols=2)
    except Exception as exc:  # InvalidRequestError from the codec
        field = getattr(exc, "field", None) or HERE
        raise custom_error(str(exc), sub=field[len(HERE) :]) from None
    for i, (lo, hi) in enumerate(arr):
        _check_pair(float(lo), float(hi), f"[{i}]")
    return arr


def _check_pair(lo: float, hi: float, sub: str) -> None:
    """``[lo, hi]`` within ``+-MAX_FORCE`` and ``hi - lo >= MIN_LIMIT_SPAN``."""
    where = f"{HERE}{sub} = [{fmt(lo)}, {fmt(hi)}]"
    if max(abs(lo), abs(hi)) > MAX_FORCE:
        raise custom_error(
            f"{where} is out of range; allowed within [{fmt(-MAX_FORCE)}, {fmt(MAX_FORCE)}] "
            "N or N m",
            sub,
        )
    if not hi - lo >= MIN_LIMIT_SPAN:
        raise custom_error(f"{where}: min must be < max by at least {fmt(MIN_LIMIT_SPAN)}", sub)


def _limits_json(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): [float(lo), float(hi)] for k, (lo, hi) in value.items()}
    return np.asarray(value, dtype=np.float64).tolist()


_FORCE_SCHEMA = {"type": "number", "minimum": -MAX_FORCE, "maximum": MAX_FORCE}

#: Actuator limit overrides: ``{name: [min, max]}`` or a (p, 2) array [N or N m].
ActuatorLimits = Annotated[
    Any,
    PlainValidator(_limits),
    PlainSerializer(_limits_json, when_used="json"),
    WithJsonSchema(
        {
            "oneOf": [
                {
                    "type": "object",
                    "maxProperties": MAX_VECTOR,
                    "propertyNames": {"pattern": full_match(NAME_RE.pattern)},
                    "additionalProperties": {
                        "type": "array",
                        "items": _FORCE_SCHEMA,
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
                {
                    "type": "array",
                    "maxItems": MAX_VECTOR,
                    "items": {
                        "type": "array",
                        "items": _FORCE_SCHEMA,
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
                {REF: "compact_array"},
            ],
            "description": "Actuator limit overrides [N or N m]: {name: [min, max]} or (p, 2), "
            f"min < max (by {MIN_LIMIT_SPAN:g} at least), each within +-{MAX_FORCE:g}.",
        }
    ),
]

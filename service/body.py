"""Request bodies as the service reads them: strict UTF-8 JSON under a size limit.

:func:`parse_body` is the first thing a request meets: it refuses, before any model sees
the body, a body over ``max_payload_bytes`` (:class:`WireLimits`), not UTF-8, not JSON or
not an object, nested too deeply, with duplicate keys, ``NaN``/``Infinity`` literals (or
``1e999``), integers over 30 digits, or a ``"schema"`` other than the one expected
(pydantic's own JSON parser would take duplicate keys and ``NaN``: bodies are parsed
here). Nothing is unpickled or evaluated.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from models.errors import InvalidRequestError

__all__ = ["DEFAULT_LIMITS", "Body", "WireLimits", "check_schema", "loads", "parse_body"]

#: What a body may be: bytes (Zenoh), text, or an already parsed object.
Body = bytes | bytearray | memoryview | str | Mapping[str, Any]

_MAX_INT_DIGITS = 30


@dataclass(frozen=True)
class WireLimits:
    """The body-size limit, enforced before a body is parsed.

    The limits on what a body holds (samples, waypoints, vector lengths, faults, options,
    ``allowed_planning_time``) are part of the declared requests
    (:mod:`planner.requests.common`) and of their JSON Schema files.

    Attributes
    ----------
    max_payload_bytes
        Largest request body [bytes] (default 4 MiB).
    """

    max_payload_bytes: int = 4 * 1024 * 1024


DEFAULT_LIMITS = WireLimits()


# --------------------------------------------------------------------------- JSON layer


def _bad(message: str, field: str | None = None) -> InvalidRequestError:
    return InvalidRequestError(message, field=field)


def _refuse_constant(name: str) -> float:
    raise _bad(f"non-finite number {name} is not allowed; send finite numbers only")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _bad(f"number {text[:40]} overflows float64; send finite numbers only")
    return value


def _bounded_int(text: str) -> int:
    if len(text.lstrip("-")) > _MAX_INT_DIGITS:
        raise _bad(f"integer with {len(text)} digits; at most {_MAX_INT_DIGITS} allowed")
    return int(text)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _bad(f"duplicate key {key[:64]!r} in a JSON object", key[:64])
        out[key] = value
    return out


def loads(payload: bytes | bytearray | memoryview | str, *, max_bytes: int) -> dict[str, Any]:
    """Parse a UTF-8 JSON object strictly.

    Parameters
    ----------
    payload
        The body.
    max_bytes
        Largest accepted size [bytes].

    Returns
    -------
    dict
        The parsed object.

    Raises
    ------
    InvalidRequestError
        Oversized, not UTF-8, not JSON, not an object, NaN/Infinity, duplicate keys,
        too deep.
    """
    raw = payload.encode("utf-8") if isinstance(payload, str) else bytes(payload)
    if len(raw) > max_bytes:
        raise _bad(f"payload of {len(raw)} bytes exceeds the limit of {max_bytes} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _bad(f"payload is not UTF-8 (byte {exc.start})") from None
    try:
        obj = json.loads(
            text,
            parse_constant=_refuse_constant,
            parse_float=_finite_float,
            parse_int=_bounded_int,
            object_pairs_hook=_unique_keys,
        )
    except RecursionError:
        raise _bad("JSON nested too deeply") from None
    except json.JSONDecodeError as exc:
        raise _bad(f"malformed JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    if not isinstance(obj, dict):
        raise _bad(f"the body must be a JSON object, got {type(obj).__name__}")
    return obj


def check_schema(obj: Mapping[str, Any], expected: str) -> None:
    """Raise unless ``obj["schema"]`` is ``expected`` (``field="schema"``)."""
    if "schema" not in obj:
        raise _bad(f"missing 'schema'; expected {expected!r}", "schema")
    schema = obj["schema"]
    if schema != expected:
        shown = schema[:80] if isinstance(schema, str) else type(schema).__name__
        raise _bad(f"schema {shown!r} is not supported here; expected {expected!r}", "schema")


def parse_body(payload: Body, expected: str, limits: WireLimits) -> dict[str, Any]:
    """The JSON object of a request body whose ``schema`` is ``expected`` (a mapping given
    is taken as parsed; its ``schema`` is still checked).

    Raises
    ------
    InvalidRequestError
        See the module notes.
    """
    obj = (
        dict(payload)
        if isinstance(payload, Mapping)
        else loads(payload, max_bytes=limits.max_payload_bytes)
    )
    check_schema(obj, expected)
    return obj

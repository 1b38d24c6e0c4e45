"""The wire format of the planning service: versioned UTF-8 JSON, validated before use.

Every body is a JSON object with a ``"schema"`` string naming its kind and version:

================================  =========================================
``uvms-planner/plan-request/1``   a plan request (query payload of ``<prefix>/plan``)
``uvms-planner/plan-reply/1``     the plan (joint references, feedforward thrust)
``uvms-planner/check-request/1``  a joint reference to check (``<prefix>/check``)
``uvms-planner/check-reply/1``    required thrust per actuator against its limits
``uvms-planner/error/1``          an error reply ``{"code", "message", "field"}``
``uvms-planner/robots-reply/1``   the robots the service plans for
``uvms-planner/tasks-reply/1``    the named tasks
``uvms-planner/status-reply/1``   version, uptime, queue, counts
================================  =========================================

The requests are declared once in :mod:`planner.requests` (pydantic models); this module
parses bodies strictly, checks their ``schema``, hands them to those models, and encodes
the replies. JSON Schema (draft 2020-12) files for every body ship in ``service/schemas/``,
generated from the models (:mod:`service.schema_files`).

Arrays travel compact (:mod:`planner.requests.arrays`). JSON has no NaN or Infinity:
non-finite numbers in replies (metrics, stats, check ratios) travel as the strings
``"NaN"``, ``"Infinity"``, ``"-Infinity"``; requests may not contain any.

Safety: nothing is unpickled or evaluated. A request is refused (``invalid_request``)
before any robot is loaded or solver built when it is larger than ``max_payload_bytes``,
not UTF-8 JSON, too deep, has duplicate or unknown keys, wrong types, ``NaN``/``Infinity``
(also ``1e999``), integers over 30 digits, or sizes past :mod:`planner.requests.common`
(pydantic's own parser would take duplicate keys and ``NaN``: bodies are parsed here).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from models import json_codec
from models.errors import (
    InfeasibleProblemError,
    InvalidRequestError,
    PlanningTimeout,
    SolverError,
    UnknownNameError,
    UVMSPlannerError,
)
from planner.plan_result import Plan
from planner.requests import CheckRequest, PlanRequest
from planner.requests.arrays import decode_array, encode_array
from planner.requests.schema_ids import (
    CHECK_REPLY,
    CHECK_REQUEST,
    ERROR,
    PLAN_REPLY,
    PLAN_REQUEST,
    ROBOTS_REPLY,
    STATUS_REPLY,
    TASKS_REPLY,
)
from service.errors import ServiceBusyError, ServiceError
from service.replies import ERROR_CODES

__all__ = [
    "CHECK_REPLY",
    "CHECK_REQUEST",
    "DEFAULT_LIMITS",
    "ERROR",
    "ERROR_CODES",
    "PLAN_ARRAYS",
    "PLAN_REPLY",
    "PLAN_REQUEST",
    "ROBOTS_REPLY",
    "STATUS_REPLY",
    "TASKS_REPLY",
    "CheckRequest",
    "PlanReply",
    "PlanRequest",
    "WireLimits",
    "decode_array",
    "decode_check_request",
    "decode_plan_reply",
    "decode_plan_request",
    "decode_reply",
    "dumps",
    "encode_array",
    "encode_check_request",
    "encode_error",
    "encode_plan_reply",
    "encode_plan_request",
    "error_body",
    "exception_from_error",
    "loads",
    "wire_code",
]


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


def dumps(obj: Any) -> bytes:
    """The UTF-8 bytes of a body (:func:`models.json_codec.dumps`: strict JSON, non-finite
    numbers as ``"NaN"``, ``"Infinity"``, ``"-Infinity"``)."""
    return json_codec.dumps(obj).encode("utf-8")


# --------------------------------------------------------------------------- requests


def _check_schema(obj: Mapping[str, Any], expected: str) -> None:
    if "schema" not in obj:
        raise _bad(f"missing 'schema'; expected {expected!r}", "schema")
    schema = obj["schema"]
    if schema != expected:
        shown = schema[:80] if isinstance(schema, str) else type(schema).__name__
        raise _bad(f"schema {shown!r} is not supported here; expected {expected!r}", "schema")


def _parse_body(
    payload: bytes | bytearray | memoryview | str | Mapping[str, Any],
    expected: str,
    limits: WireLimits,
) -> dict[str, Any]:
    obj = (
        dict(payload)
        if isinstance(payload, Mapping)
        else loads(payload, max_bytes=limits.max_payload_bytes)
    )
    _check_schema(obj, expected)
    return obj


def decode_plan_request(
    payload: bytes | bytearray | memoryview | str | Mapping[str, Any],
    *,
    limits: WireLimits = DEFAULT_LIMITS,
) -> PlanRequest:
    """Decode and validate a ``uvms-planner/plan-request/1`` body.

    Parameters
    ----------
    payload
        The UTF-8 JSON body (or an already parsed object).
    limits
        The body-size limit.

    Returns
    -------
    planner.requests.PlanRequest

    Raises
    ------
    InvalidRequestError
        The only exception this raises (``UnknownNameError`` for an unknown method).
    """
    return PlanRequest.parse(_parse_body(payload, PLAN_REQUEST, limits), "")


def decode_check_request(
    payload: bytes | bytearray | memoryview | str | Mapping[str, Any],
    *,
    limits: WireLimits = DEFAULT_LIMITS,
) -> CheckRequest:
    """Decode and validate a ``uvms-planner/check-request/1`` body.

    The reference is ``{"t": (K,), "q": (K, 6+n), "w": (K, 6+n), "w_dot": (K, 6+n)}``;
    the column count is checked against the robot when the request is checked.

    Raises
    ------
    InvalidRequestError
        The only exception this raises.
    """
    return CheckRequest.parse(_parse_body(payload, CHECK_REQUEST, limits), "")


def encode_plan_request(request: PlanRequest) -> bytes:
    """Wire bytes of a plan request."""
    return dumps(request.to_wire())


def encode_check_request(request: CheckRequest) -> bytes:
    """Wire bytes of a check request."""
    return dumps(request.to_wire())


# --------------------------------------------------------------------------- replies


#: The array attributes of a plan, in reply order: name -> required ndim.
PLAN_ARRAYS = {"t": 1, "q": 2, "w": 2, "w_dot": 2, "F": 2, "ee": 2, "ee_ref": 2}


@dataclass(frozen=True)
class PlanReply:
    """A decoded plan reply: the :class:`planner.Plan`, the request ``id`` and the
    service ``timing`` [s] (``queue``: receipt to start of planning, ``plan``, ``total``)."""

    plan: Plan
    id: str | None = None
    timing: dict[str, float] = field(default_factory=dict)


def encode_plan_reply(
    plan: Plan, *, request_id: str | None = None, timing: Mapping[str, float] | None = None
) -> bytes:
    """Wire bytes of a ``uvms-planner/plan-reply/1`` for a plan.

    Parameters
    ----------
    plan
        The plan.
    request_id
        The request's id, echoed.
    timing
        Service times [s]: ``queue`` (receipt to start), ``plan`` (``planner.plan``),
        ``total`` (receipt to reply).
    """
    body: dict[str, Any] = {
        "schema": PLAN_REPLY,
        "id": request_id,
        "robot": str(plan.robot_name),
        "method": str(plan.method),
        "task": str(plan.task_name or ""),
    }
    for name in PLAN_ARRAYS:
        body[name] = encode_array(getattr(plan, name))
    body["ee_raw"] = None if plan.ee_raw is None else encode_array(plan.ee_raw)
    body["faults"] = [
        {"actuator": json_codec.to_json(a), "time": json_codec.to_json(t)}
        for a, t in (plan.faults or ())
    ]
    body["options"] = json_codec.to_json(dict(plan.options or {}))
    body["metrics"] = json_codec.to_json(dict(plan.metrics or {}))
    body["stats"] = json_codec.to_json(dict(plan.stats or {}))
    body["timing"] = json_codec.to_json(dict(timing or {}))
    return dumps(body)


def decode_reply(payload: bytes | bytearray | memoryview | str, expected: str) -> dict[str, Any]:
    """Parse a reply body and check its schema (client side; no size limit).

    Raises
    ------
    ServiceError
        The reply is not valid JSON of the expected schema.
    """
    try:
        obj = loads(payload, max_bytes=1 << 40)
        _check_schema(obj, expected)
    except InvalidRequestError as exc:
        raise ServiceError(f"malformed reply from the service: {exc.message}") from None
    return obj


def decode_plan_reply(payload: bytes | bytearray | memoryview | str) -> PlanReply:
    """Decode a ``uvms-planner/plan-reply/1`` body.

    Raises
    ------
    ServiceError
        The reply is malformed (including arrays whose shapes do not make a plan).
    """
    obj = decode_reply(payload, PLAN_REPLY)
    try:
        arrays = {
            name: decode_array(
                obj[name], name, ndim=ndim, max_rows=1 << 40, max_cols=1 << 20, finite=False
            )
            for name, ndim in PLAN_ARRAYS.items()
        }
        plan = Plan(
            **arrays,
            method=str(obj["method"]),
            robot_name=str(obj["robot"]),
            options=json_codec.from_json(dict(obj.get("options") or {})),
            stats=json_codec.from_json(dict(obj.get("stats") or {})),
            metrics=json_codec.from_json(dict(obj.get("metrics") or {})),
            faults=tuple((f["actuator"], float(f["time"])) for f in obj.get("faults") or ()),
            ee_raw=(
                None
                if obj.get("ee_raw") is None
                else decode_array(
                    obj["ee_raw"], "ee_raw", ndim=2, max_rows=1 << 40, max_cols=3, finite=False
                )
            ),
            task_name=str(obj.get("task") or ""),
        )
    except (KeyError, TypeError, ValueError, AttributeError, UVMSPlannerError) as exc:
        raise ServiceError(f"malformed plan reply from the service: {exc}") from None
    rid = obj.get("id")
    return PlanReply(plan, rid if isinstance(rid, str) else None, dict(obj.get("timing") or {}))


# --------------------------------------------------------------------------- errors


def wire_code(exc: BaseException) -> str:
    """The wire error code for an exception (see :data:`ERROR_CODES`): the ``code`` of our
    exceptions; a rejected robot override (``invalid_robot``) is an ``invalid_request``;
    anything else (a bug) is ``internal``."""
    code = getattr(exc, "code", None) if isinstance(exc, UVMSPlannerError) else None
    if code == "invalid_robot":
        return "invalid_request"
    return code if code in ERROR_CODES else "internal"


def error_body(exc: BaseException, request_id: str | None = None) -> dict[str, Any]:
    """The ``uvms-planner/error/1`` body for an exception.

    Exceptions outside the :class:`~models.errors.UVMSPlannerError` hierarchy are bugs:
    their text is not sent (it may hold paths); the message says to see the server log.
    """
    code = wire_code(exc)
    if isinstance(exc, UVMSPlannerError):
        message, fld = str(exc.message), exc.field
    else:
        message, fld = f"internal error ({type(exc).__name__}); see the server log", None
    return {"schema": ERROR, "code": code, "message": message, "field": fld, "id": request_id}


def encode_error(exc: BaseException, request_id: str | None = None) -> bytes:
    """Wire bytes of the error body for an exception."""
    return dumps(error_body(exc, request_id))


_CODE_TO_ERROR: dict[str, type[UVMSPlannerError]] = {
    cls.code: cls
    for cls in (
        InvalidRequestError,
        UnknownNameError,
        InfeasibleProblemError,
        PlanningTimeout,
        SolverError,
        ServiceBusyError,
        ServiceError,
    )
}


def exception_from_error(payload: bytes | bytearray | memoryview | str) -> UVMSPlannerError:
    """The exception (not raised) for an error reply body, chosen by its code.

    Unknown codes and malformed bodies give :class:`~service.errors.ServiceError`.
    """
    try:
        obj = loads(payload, max_bytes=1 << 30)
    except InvalidRequestError as exc:
        return ServiceError(f"malformed error reply from the service: {exc.message}")
    message = obj.get("message")
    fld = obj.get("field")
    cls = _CODE_TO_ERROR.get(obj.get("code"), ServiceError)
    text = str(message) if message is not None else f"service error {obj.get('code')!r}"
    return cls(text, field=fld if isinstance(fld, str) else None)

"""The wire format of the planning service: versioned UTF-8 JSON, decoded into declared models.

Every body is a JSON object with a ``"schema"`` string naming its kind and version
(:mod:`planner.requests.schema_ids`):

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

Requests are declared in :mod:`planner.requests`, replies in :mod:`service.replies`;
this module is the codec between bytes and those models: a body is parsed strictly
(:mod:`service.body`) and validated by its model once, a reply is encoded from its model.
JSON Schema (draft 2020-12) files for every body ship in ``service/schemas/``, generated
from the same models (:mod:`service.schema_files`).

Arrays travel compact (:mod:`planner.requests.arrays`). JSON has no NaN or Infinity:
non-finite numbers in replies (metrics, stats, check ratios) travel as the strings
``"NaN"``, ``"Infinity"``, ``"-Infinity"`` (:mod:`models.json_codec`); requests may not
contain any.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

from models import json_codec
from models.errors import InvalidRequestError, UVMSPlannerError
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
from service.body import DEFAULT_LIMITS, Body, WireLimits, loads, parse_body
from service.errors import ServiceError
from service.replies import (
    ERROR_CODES,
    PLAN_ARRAYS,
    ErrorReply,
    PlanReply,
    PlanReplyBody,
    Reply,
    wire_code,
)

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

R = TypeVar("R", bound=Reply)


def dumps(obj: Any) -> bytes:
    """The UTF-8 bytes of a body (:func:`models.json_codec.dumps`: strict JSON, non-finite
    numbers as ``"NaN"``, ``"Infinity"``, ``"-Infinity"``)."""
    return json_codec.dumps(obj).encode("utf-8")


# --------------------------------------------------------------------------- requests


def decode_plan_request(payload: Body, *, limits: WireLimits = DEFAULT_LIMITS) -> PlanRequest:
    """Decode and validate a ``uvms-planner/plan-request/1`` body, once: the method's
    options and a named task's parameters come out as their declared models.

    Raises
    ------
    InvalidRequestError
        The only exception this raises (``UnknownNameError`` for an unknown method or
        named task).
    """
    return PlanRequest.parse(parse_body(payload, PLAN_REQUEST, limits), "")


def decode_check_request(payload: Body, *, limits: WireLimits = DEFAULT_LIMITS) -> CheckRequest:
    """Decode and validate a ``uvms-planner/check-request/1`` body.

    The reference is ``{"t": (K,), "q": (K, 6+n), "w": (K, 6+n), "w_dot": (K, 6+n)}``;
    the column count is checked against the robot when the request is prepared.

    Raises
    ------
    InvalidRequestError
        The only exception this raises.
    """
    return CheckRequest.parse(parse_body(payload, CHECK_REQUEST, limits), "")


def encode_plan_request(request: PlanRequest) -> bytes:
    """Wire bytes of a plan request."""
    return dumps(request.to_wire())


def encode_check_request(request: CheckRequest) -> bytes:
    """Wire bytes of a check request."""
    return dumps(request.to_wire())


# --------------------------------------------------------------------------- replies


def encode_plan_reply(
    plan: Plan, *, request_id: str | None = None, timing: Mapping[str, float] | None = None
) -> bytes:
    """Wire bytes of the ``uvms-planner/plan-reply/1`` of a plan (``timing`` [s]:
    ``queue``, receipt to start; ``plan``; ``total``, receipt to reply)."""
    return PlanReplyBody.of(plan, request_id, timing).encode()


def decode_reply(payload: Body, model: type[R]) -> R:
    """The reply model of a reply body (client side; no size limit).

    Raises
    ------
    ServiceError
        The body is not valid JSON, or not a valid reply of that model.
    """
    if isinstance(payload, Mapping):
        return model.decode(payload)
    try:
        obj = loads(payload, max_bytes=1 << 40)
    except InvalidRequestError as exc:
        raise ServiceError(f"malformed {model.what} from the service: {exc.message}") from None
    return model.decode(obj)


def decode_plan_reply(payload: Body) -> PlanReply:
    """Decode a ``uvms-planner/plan-reply/1`` body.

    Raises
    ------
    ServiceError
        The reply is malformed (including arrays whose shapes do not make a plan).
    """
    reply = decode_reply(payload, PlanReplyBody)
    try:
        plan = reply.plan()
    except UVMSPlannerError as exc:
        raise ServiceError(f"malformed plan reply from the service: {exc}") from None
    return PlanReply(plan, reply.id, dict(reply.timing))


# --------------------------------------------------------------------------- errors


def error_body(exc: BaseException, request_id: str | None = None) -> dict[str, Any]:
    """The ``uvms-planner/error/1`` body of an exception (:meth:`ErrorReply.of`)."""
    return ErrorReply.of(exc, request_id).as_json()


def encode_error(exc: BaseException, request_id: str | None = None) -> bytes:
    """Wire bytes of the error body of an exception."""
    return ErrorReply.of(exc, request_id).encode()


def exception_from_error(payload: Body) -> UVMSPlannerError:
    """The exception (not raised) of an error reply body, chosen by its code; a
    malformed body or an unknown code gives :class:`~service.errors.ServiceError`."""
    try:
        return decode_reply(payload, ErrorReply).exception()
    except ServiceError as exc:
        return exc

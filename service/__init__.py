"""The Zenoh planning service, its client and the wire schema.

Start a service (embedded router on ``tcp/127.0.0.1:7447``)::

    with service.PlannerServer() as server:
        ...

or ``uvms-plan serve``; ask it with :class:`PlannerClient` or any Zenoh client sending
the JSON bodies described in :mod:`service.wire` (JSON Schemas in ``service/schemas``).
"""

from service.check import check_reference
from service.cli import (
    add_request_arguments,
    add_serve_arguments,
    request_main,
    run_request,
    run_serve,
    serve_main,
)
from service.client import PlannerClient
from service.errors import (
    AmbiguousReplyError,
    NoReplyError,
    ServiceBusyError,
    ServiceError,
    ServiceUnreachableError,
)
from service.server import DEFAULT_PREFIX, PlannerServer, RequestProcessor
from service.wire import (
    CheckRequest,
    PlanReply,
    PlanRequest,
    WireLimits,
    decode_array,
    decode_check_request,
    decode_plan_reply,
    decode_plan_request,
    encode_array,
    encode_plan_reply,
    encode_plan_request,
)
from service.zconfig import DEFAULT_ENDPOINT

serve = serve_main

__all__ = [
    "DEFAULT_ENDPOINT",
    "DEFAULT_PREFIX",
    "AmbiguousReplyError",
    "CheckRequest",
    "NoReplyError",
    "PlanReply",
    "PlanRequest",
    "PlannerClient",
    "PlannerServer",
    "RequestProcessor",
    "ServiceBusyError",
    "ServiceError",
    "ServiceUnreachableError",
    "WireLimits",
    "add_request_arguments",
    "add_serve_arguments",
    "check_reference",
    "decode_array",
    "decode_check_request",
    "decode_plan_reply",
    "decode_plan_request",
    "encode_array",
    "encode_plan_reply",
    "encode_plan_request",
    "request_main",
    "run_request",
    "run_serve",
    "serve",
    "serve_main",
]

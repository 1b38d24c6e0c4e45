"""The Zenoh planning service, its client and the wire schema.

Start a service (embedded router on ``tcp/127.0.0.1:7447``)::

    with service.PlannerServer() as server:
        ...

or ``uvms-plan serve``; ask it with :class:`PlannerClient` or any Zenoh client sending
the JSON bodies described in :mod:`service.wire` (JSON Schemas in ``service/schemas``).
Requests are declared in :mod:`planner.requests`, replies in :mod:`service.replies`:
a front end (the Zenoh service, a ROS 2 node) decodes into the one
:class:`~planner.requests.PlanRequest`, hands it to :func:`planner.prepare` with its
catalogue of what it serves (:class:`~service.catalogue.ServedCatalogue`), and encodes
the reply from its model.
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
from service.server import PlannerServer, RequestProcessor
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
from service.zconfig import DEFAULT_ENDPOINT, DEFAULT_PREFIX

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

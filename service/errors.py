"""Errors that only the service and its client raise.

They extend the one hierarchy of :mod:`models.errors` (root
:class:`~models.errors.UVMSPlannerError`), so ``except UVMSPlannerError`` in mission
software catches them too::

    UVMSPlannerError
    └── ServiceError            the service failed (wire code "internal")
        ├── ServiceBusyError    the worker queue is full (wire code "busy")
        ├── ServiceUnreachableError  the client cannot open its session (client side only)
        ├── NoReplyError        no reply before the client's timeout (client side only)
        └── AmbiguousReplyError more than one replier answered (client side only)
"""

from __future__ import annotations

from models.errors import UVMSPlannerError

__all__ = [
    "AmbiguousReplyError",
    "NoReplyError",
    "ServiceBusyError",
    "ServiceError",
    "ServiceUnreachableError",
]


class ServiceError(UVMSPlannerError):
    """The planning service failed for a reason that is not the request's fault."""

    code = "internal"


class ServiceBusyError(ServiceError):
    """Every worker is busy and the bounded queue is full: retry later."""

    code = "busy"


class NoReplyError(ServiceError):
    """No reply arrived before the client's timeout (service down, unreachable or refused)."""

    code = "no_reply"


class ServiceUnreachableError(ServiceError):
    """The client's Zenoh session could not be opened: no router at the endpoint, or the
    router refused it (e.g. missing or wrong ``transport/auth/usrpwd`` credentials)."""

    code = "unreachable"


class AmbiguousReplyError(ServiceError):
    """Replies came from more than one Zenoh session (replier id): another process answers
    on the service's key space, possibly with forged plans. Pin the genuine service with
    ``PlannerClient(service_id=...)`` and configure access control / TLS."""

    code = "ambiguous_reply"

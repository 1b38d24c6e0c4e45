"""The error reply (``uvms-planner/error/1``): the payload of a Zenoh error reply.

:meth:`ErrorReply.of` is the reply of an exception, :meth:`ErrorReply.exception` the
exception of a reply (chosen by its ``code``, :data:`ERROR_CODES`). Exceptions outside
the :class:`~models.errors.UVMSPlannerError` hierarchy are bugs: their text is not sent
(it may hold paths).
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from models.errors import (
    InfeasibleProblemError,
    InvalidRequestError,
    PlanningTimeout,
    SolverError,
    UnknownNameError,
    UVMSPlannerError,
)
from planner.requests.schema_ids import ERROR
from service.errors import ServiceBusyError, ServiceError

from .base import Reply, schema_const

__all__ = ["ERROR_CODES", "ErrorReply", "wire_code"]

ERROR_CODES = (
    "invalid_request",  # malformed, wrong schema/types/sizes, bad values
    "unknown_name",  # unknown robot, task, method, actuator name
    "infeasible",  # the request cannot be met (authority, limits)
    "timed_out",  # the planning time budget ran out
    "solver_failed",  # a numerical backend failed (not a timeout)
    "busy",  # worker queue full: retry later
    "internal",  # a bug or a server-side failure
)

#: The exception class of each code.
_ERRORS: dict[str, type[UVMSPlannerError]] = {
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


def wire_code(exc: BaseException) -> str:
    """The wire error code of an exception (:data:`ERROR_CODES`): the ``code`` of ours; a
    rejected robot override (``invalid_robot``) is an ``invalid_request``; anything else
    (a bug) is ``internal``."""
    code = getattr(exc, "code", None) if isinstance(exc, UVMSPlannerError) else None
    if code == "invalid_robot":
        return "invalid_request"
    return code if code in ERROR_CODES else "internal"


class ErrorReply(Reply):
    """The payload of a Zenoh error reply."""

    model_config = Reply.model_config | {
        "title": "uvms-planner error reply (the payload of a Zenoh error reply)"
    }
    what: ClassVar[str] = "error reply"

    schema_: schema_const(ERROR)
    code: Literal[ERROR_CODES]  # type: ignore[valid-type]
    message: str
    field: str | None = Field(description="Dotted name of the offending field, e.g. faults[0].time")
    id: str | None = None

    @classmethod
    def of(cls, exc: BaseException, request_id: str | None = None) -> ErrorReply:
        """The reply of ``exc`` (a bug's text replaced by a pointer to the server log)."""
        if isinstance(exc, UVMSPlannerError):
            message, field = str(exc.message), exc.field
        else:
            message, field = f"internal error ({type(exc).__name__}); see the server log", None
        return cls(schema=ERROR, code=wire_code(exc), message=message, field=field, id=request_id)

    def exception(self) -> UVMSPlannerError:
        """The exception (not raised) of this reply, by its code."""
        return _ERRORS.get(self.code, ServiceError)(self.message, field=self.field)

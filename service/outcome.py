"""What processing one request gives: :class:`Outcome` (the reply body, its code, the log
fields and the plan to keep for re-plans)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

from service.plan_store import StoredPlan
from service.redact import public_error
from service.replies import ErrorReply

__all__ = ["Outcome"]


@dataclass(frozen=True)
class Outcome:
    """The result of processing one request, before it goes on the wire.

    Attributes
    ----------
    ok
        True for a normal reply, False for an error reply.
    body
        The JSON body (UTF-8 bytes).
    code
        ``"ok"`` or the error code.
    fields
        What the log line reports: id, robot, task, method.
    keep
        The plan to keep for re-plans (:class:`~service.plan_store.StoredPlan`), for a
        successful plan request with an ``id``; else None.
    """

    ok: bool
    body: bytes
    code: str
    fields: dict[str, Any] = field(default_factory=dict)
    keep: StoredPlan | None = None

    def without_keep(self) -> Outcome:
        """The same outcome without the plan to keep (once it is kept)."""
        return replace(self, keep=None)

    @classmethod
    def error(
        cls, exc: BaseException, fields: dict[str, Any] | None = None, *, decoding: bool = True
    ) -> Outcome:
        """The error outcome of ``exc``, its message and field made public
        (:func:`service.redact.public_error`; ``decoding``: raised while decoding)."""
        fields = fields or {}
        reply = ErrorReply.of(exc, fields.get("id"))
        message, field = public_error(reply.message, reply.field, decoding=decoding)
        public = reply.model_copy(update={"message": message, "field": field})
        return cls(False, public.encode(), reply.code, fields)

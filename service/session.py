"""A Zenoh session on the service's key space: :class:`ServiceSession` (queries, repliers).

Who answers
-----------
Every query collects the replies of all queryables on its key (no consolidation) and
reads each one's replier id (the Zenoh id of the replying session). Replies from more
than one replier raise :class:`~service.errors.AmbiguousReplyError`, naming them: in the
default configuration any local process can declare a queryable on the service's keys.
With ``service_id`` (the ``<zid>`` of the service's liveliness token
``<prefix>/alive/<zid>``, listed by :meth:`ServiceSession.services`) only that replier is
believed and the others are logged and ignored. A replier id is what the replying
session says it is: authenticity needs the access-control / TLS configuration (README,
"Security").

Error replies are raised as the :mod:`models.errors` exception of their code
(:meth:`service.replies.ErrorReply.exception`); no reply before the timeout raises
``NoReplyError``, a session that cannot be opened ``ServiceUnreachableError``.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Sequence

import zenoh

from models.errors import InvalidRequestError
from service import wire
from service.errors import (
    AmbiguousReplyError,
    NoReplyError,
    ServiceError,
    ServiceUnreachableError,
)
from service.zconfig import DEFAULT_PREFIX, ConfigLike, client_config

__all__ = ["DEFAULT_PREFIX", "ServiceSession"]

log = logging.getLogger("service.client")

_JSON = zenoh.Encoding.APPLICATION_JSON
_BLOCK = zenoh.CongestionControl.BLOCK
_ZID = re.compile(r"[0-9a-f]{1,32}")


def _zenoh_timeout(reply: zenoh.Reply) -> bool:
    """Zenoh's own "Timeout" error at the end of a query (from the router), not a reply."""
    err = reply.err
    return err is not None and err.encoding != _JSON and err.payload.to_bytes() == b"Timeout"


class ServiceSession:
    """Queries to one service's key space, believing one replier (module notes).

    Parameters
    ----------
    connect
        Endpoint(s) of the service's router; default ``tcp/127.0.0.1:7447`` unless
        ``config`` lists connect endpoints.
    prefix
        Key-space prefix of the service.
    timeout
        Seconds to wait for a reply by default.
    config
        Zenoh configuration (file path, JSON5 text, dict or ``zenoh.Config``), e.g. with
        ``transport/auth/usrpwd`` credentials or TLS.
    service_id
        Zenoh id (hex) of the one service to believe; default: whichever single service
        answers.

    Raises
    ------
    InvalidRequestError
        ``timeout`` is not positive or ``service_id`` is not a Zenoh id.
    ServiceUnreachableError
        The session cannot be opened (router unreachable, credentials refused).
    """

    def __init__(
        self,
        connect: str | Sequence[str] | None = None,
        prefix: str = DEFAULT_PREFIX,
        timeout: float = 30.0,
        config: ConfigLike = None,
        service_id: str | None = None,
    ) -> None:
        if not timeout > 0.0:
            raise InvalidRequestError(f"timeout = {timeout}: must be > 0 s", field="timeout")
        if service_id is not None and not (
            isinstance(service_id, str) and _ZID.fullmatch(service_id.lower())
        ):
            raise InvalidRequestError(
                f"service_id = {service_id!r}: must be a Zenoh id (1-32 hex digits)",
                field="service_id",
            )
        self.service_id = service_id.lower() if service_id is not None else None
        self.prefix = prefix.strip("/")
        self.timeout = float(timeout)
        cfg = client_config(config, connect=connect)
        try:
            self.session: zenoh.Session | None = zenoh.open(cfg)
        except zenoh.ZError as exc:
            raise ServiceUnreachableError(
                f"cannot open a Zenoh session to the service: {exc}"
            ) from None

    def close(self) -> None:
        """Close the session (idempotent)."""
        if self.session is not None:
            session, self.session = self.session, None
            session.close()

    def request(self, kind: str, body: bytes | None = None, timeout: float | None = None) -> bytes:
        """Send one query to ``<prefix>/<kind>`` and return the reply body.

        Raises
        ------
        UVMSPlannerError
            The error reply's exception (by code); ``NoReplyError`` without a reply (from
            the pinned service); ``AmbiguousReplyError`` with replies from several
            repliers and no ``service_id``.
        """
        if self.session is None:
            raise ServiceError("the client is closed")
        wait = self.timeout if timeout is None else float(timeout)
        key = f"{self.prefix}/{kind}"
        replies = self.session.get(
            key,
            payload=body,
            encoding=_JSON if body is not None else None,
            timeout=wait,
            congestion_control=_BLOCK,
            consolidation=zenoh.ConsolidationMode.NONE,  # every replier's answer
            target=zenoh.QueryTarget.ALL,
        )
        by_replier: dict[str, zenoh.Reply] = {}
        for reply in replies:
            if reply.replier_id is not None and not _zenoh_timeout(reply):
                by_replier.setdefault(str(reply.replier_id.zid), reply)
        reply = self._believed(key, by_replier, wait)
        if reply.ok is not None:
            return reply.ok.payload.to_bytes()
        raise wire.exception_from_error(reply.err.payload.to_bytes())

    def _believed(self, key: str, by_replier: dict[str, zenoh.Reply], wait: float) -> zenoh.Reply:
        """The one reply to believe (see the module notes)."""
        pinned = self.service_id
        others = sorted(z for z in by_replier if z != pinned)
        if pinned is not None and others:
            log.warning("ignored replies on %r from %s: not the service %s", key, others, pinned)
        if pinned is not None and pinned in by_replier:
            return by_replier[pinned]
        if pinned is None and len(others) == 1:
            return by_replier[others[0]]
        if pinned is None and others:
            raise AmbiguousReplyError(
                f"replies on {key!r} came from {len(others)} repliers: {', '.join(others)}; "
                "another process answers on the service's key space (a forged service?). "
                "Pin the genuine one with PlannerClient(service_id=...) (the ids of "
                "PlannerClient.services()) and configure access control / TLS"
            )
        who = f"service {pinned}" if pinned is not None else "the service"
        heard = f"; replies came only from {', '.join(others)}" if others else ""
        raise NoReplyError(
            f"no reply from {who} on {key!r} within {wait:.4g} s (not running, unreachable, "
            f"access refused, or a body over the service's size limit){heard}"
        )

    def services(self, timeout: float = 2.0) -> list[str]:
        """Zenoh ids of the services alive on this prefix (their liveliness tokens
        ``<prefix>/alive/<zid>``); a token proves as little as a replier id (see the
        module notes)."""
        if self.session is None:
            raise ServiceError("the client is closed")
        found = set()
        for reply in self.session.liveliness().get(f"{self.prefix}/alive/*", timeout=timeout):
            if reply.ok is not None:
                found.add(str(reply.ok.key_expr).rsplit("/", 1)[-1])
        return sorted(found)

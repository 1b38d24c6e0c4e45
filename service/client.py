"""Python client of the planning service.

>>> from service import PlannerClient
>>> with PlannerClient() as client:                       # tcp/127.0.0.1:7447
...     plan = client.plan("paper-uvms", "square", method="udmp-closed-form",
...                        faults=[(0, 6.0), (4, 6.0)], allowed_planning_time=10.0)
...     plan.q.shape, plan.F.shape

Error replies are raised as the :mod:`models.errors` exception of their code
(``invalid_request`` -> ``InvalidRequestError``, ``unknown_name`` -> ``UnknownNameError``,
``infeasible`` -> ``InfeasibleProblemError``, ``timed_out`` -> ``PlanningTimeout``,
``solver_failed`` -> ``SolverError``, ``busy`` -> ``ServiceBusyError``, ``internal`` ->
``ServiceError``); no reply before the timeout raises ``NoReplyError``, a session that
cannot be opened ``ServiceUnreachableError`` (all three are ``ServiceError``).

Who answers
-----------
Every query collects the replies of all queryables on its key (no consolidation) and
reads each one's replier id (the Zenoh id of the replying session). Replies from more
than one replier raise :class:`~service.errors.AmbiguousReplyError`, naming them: in the
default configuration any local process can declare a queryable on the service's keys.
With ``service_id`` (the ``<zid>`` of the service's liveliness token
``<prefix>/alive/<zid>``, listed by :meth:`PlannerClient.services`) only that replier is
believed and the others are logged and ignored. A replier id is what the replying
session says it is: authenticity needs the access-control / TLS configuration (README,
"Security").
"""

from __future__ import annotations

import logging
import re
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import zenoh
from numpy.typing import ArrayLike

from models import json_codec
from models.errors import InvalidRequestError
from service import wire
from service.errors import (
    AmbiguousReplyError,
    NoReplyError,
    ServiceError,
    ServiceUnreachableError,
)
from service.server import DEFAULT_PREFIX
from service.zconfig import ConfigLike, client_config

__all__ = ["PlannerClient", "request_faults"]

log = logging.getLogger(__name__)

#: Seconds the client waits beyond ``allowed_planning_time`` (transfer, encoding).
REPLY_MARGIN = 5.0
#: Plan requests (with an id) a client remembers for :meth:`PlannerClient.replan`.
REMEMBERED_REQUESTS = 32

_JSON = zenoh.Encoding.APPLICATION_JSON
_BLOCK = zenoh.CongestionControl.BLOCK
_ZID = re.compile(r"[0-9a-f]{1,32}")


def request_faults(faults: Sequence[Any] | None) -> list[dict[str, Any]]:
    """``[(actuator, time), ...]`` or ``[{"actuator", "time"}, ...]`` as request faults."""
    out = []
    for item in faults or ():
        if isinstance(item, Mapping):
            out.append(dict(item))
        else:
            actuator, time_s = item
            out.append({"actuator": actuator, "time": time_s})
    return out


def _task_origin(plan: Any) -> list[float] | None:
    """Where a replied plan's task is placed: a re-plan's ``stats.replan.origin``, else
    ``ee_ref[0]`` of a plan from the task's start (``t[0] = 0``), else None."""
    origin = (plan.stats.get("replan") or {}).get("origin")
    if origin is None and plan.t.size and plan.t[0] == 0.0:
        origin = plan.ee_ref[0].tolist()
    return None if origin is None else [float(x) for x in origin]


def _zenoh_timeout(reply: zenoh.Reply) -> bool:
    """Zenoh's own "Timeout" error at the end of a query (from the router), not a reply."""
    err = reply.err
    return err is not None and err.encoding != _JSON and err.payload.to_bytes() == b"Timeout"


class PlannerClient:
    """Ask a planning service for plans and checks over Zenoh.

    Parameters
    ----------
    connect
        Endpoint(s) of the service's router; default ``tcp/127.0.0.1:7447`` unless
        ``config`` lists connect endpoints.
    prefix
        Key-space prefix of the service.
    timeout
        Seconds to wait for a reply (a plan waits at least its
        ``allowed_planning_time`` + 5 s).
    config
        Zenoh configuration (file path, JSON5 text, dict or ``zenoh.Config``), e.g. with
        ``transport/auth/usrpwd`` credentials or TLS.
    service_id
        Zenoh id (hex) of the one service to believe (see the module notes); default:
        whichever single service answers.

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
        # id -> (request, task origin of its reply): what replan() re-sends
        self._sent: OrderedDict[str, tuple[wire.PlanRequest, list[float] | None]] = OrderedDict()
        self.prefix = prefix.strip("/")
        self.timeout = float(timeout)
        cfg = client_config(config, connect=connect)
        try:
            self._session: zenoh.Session | None = zenoh.open(cfg)
        except zenoh.ZError as exc:
            raise ServiceUnreachableError(
                f"cannot open a Zenoh session to the service: {exc}"
            ) from None

    # ----------------------------------------------------------------- lifecycle
    def close(self) -> None:
        """Close the session (idempotent)."""
        if self._session is not None:
            session, self._session = self._session, None
            session.close()

    def __enter__(self) -> PlannerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------- raw queries
    def default_budget(self) -> float:
        """The ``allowed_planning_time`` [s] sent when none is given: what this client's
        timeout leaves after the reply margin (at least half the timeout)."""
        return max(self.timeout - REPLY_MARGIN, 0.5 * self.timeout)

    def request(self, kind: str, body: bytes | None = None, timeout: float | None = None) -> bytes:
        """Send one query to ``<prefix>/<kind>`` and return the reply body.

        Raises
        ------
        UVMSPlannerError
            The error reply's exception (by code); ``NoReplyError`` without a reply (from
            the pinned service); ``AmbiguousReplyError`` with replies from several
            repliers and no ``service_id``.
        """
        if self._session is None:
            raise ServiceError("the client is closed")
        wait = self.timeout if timeout is None else float(timeout)
        key = f"{self.prefix}/{kind}"
        replies = self._session.get(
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
        if self._session is None:
            raise ServiceError("the client is closed")
        found = set()
        for reply in self._session.liveliness().get(f"{self.prefix}/alive/*", timeout=timeout):
            if reply.ok is not None:
                found.add(str(reply.ok.key_expr).rsplit("/", 1)[-1])
        return sorted(found)

    # ----------------------------------------------------------------- API
    def plan(
        self,
        robot: str,
        task: str | Mapping[str, Any],
        method: str = "udmp-closed-form",
        *,
        faults: Sequence[Any] = (),
        start_state: Mapping[str, ArrayLike] | None = None,
        actuator_limits: Any = None,
        options: Mapping[str, Any] | None = None,
        allowed_planning_time: float | None = None,
        id: str | None = None,
        environment: Mapping[str, Any] | None = None,
    ) -> Any:
        """Ask for a plan (the arguments of ``planner.plan``; the request is
        :meth:`plan_request`'s).

        Parameters
        ----------
        robot
            Robot name (see :meth:`robots`).
        task
            Task name, or ``{"name", "params"}``, ``{"waypoints": {"t", "p",
            "blend_time"}}``, ``{"samples": {"t", "p"}}`` with ``t`` [s], ``p`` [m] (K, 3).
        method
            ``"pseudoinverse"``, ``"udmp-closed-form"`` or ``"udmp-nlp"``.
        faults
            ``[(actuator index or name, time [s]), ...]``.
        start_state
            ``{"q": (6+n,), "w": (6+n,)}``.
        actuator_limits
            ``{name: [min, max]}`` or a (p, 2) array [N or N m].
        options
            Planner options.
        allowed_planning_time
            Time budget [s] at the server, queueing included. Default: the client's
            ``timeout`` less 5 s (at least half of it), so that the server does not keep
            planning after the client has stopped waiting.
        id
            Request id echoed in the reply (:meth:`plan_reply` returns it with the plan).
        environment
            Seabed, obstacles and clearance (``{"seabed": {"depth": 8.0}, "obstacles":
            [{"sphere": {"center": [x, y, z], "radius": r}}], "clearance": 0.1}``, NED [m]).

        Returns
        -------
        planner.Plan

        Raises
        ------
        InvalidRequestError
            The request is malformed (checked here, before it is sent).
        """
        request = self.plan_request(
            robot,
            task,
            method,
            faults=faults,
            start_state=start_state,
            actuator_limits=actuator_limits,
            options=options,
            allowed_planning_time=allowed_planning_time,
            id=id,
            environment=environment,
        )
        return self.plan_reply(request).plan

    def plan_request(
        self,
        robot: str,
        task: str | Mapping[str, Any],
        method: str = "udmp-closed-form",
        *,
        faults: Sequence[Any] = (),
        start_state: Mapping[str, ArrayLike] | None = None,
        actuator_limits: Any = None,
        options: Mapping[str, Any] | None = None,
        allowed_planning_time: float | None = None,
        id: str | None = None,
        environment: Mapping[str, Any] | None = None,
        replan: Mapping[str, Any] | None = None,
    ) -> wire.PlanRequest:
        """The :class:`~planner.requests.PlanRequest` of :meth:`plan`'s arguments, for
        :meth:`plan_reply`, with an optional ``replan`` block (``{"from", "t", "origin"}``,
        see :meth:`replan`); checked here (``InvalidRequestError``)."""
        fields = {
            "robot": robot,
            "task": dict(task) if isinstance(task, Mapping) else task,
            "method": method,
            "id": id,
            "start_state": dict(start_state) if start_state is not None else None,
            "faults": request_faults(faults),
            "actuator_limits": actuator_limits,
            "options": dict(options) if options is not None else None,
            "environment": dict(environment) if environment is not None else None,
            "replan": dict(replan) if replan is not None else None,
            "allowed_planning_time": (
                allowed_planning_time
                if allowed_planning_time is not None
                else self.default_budget()
            ),
        }
        return wire.PlanRequest(**{k: v for k, v in fields.items() if v is not None})

    def plan_reply(self, request: wire.PlanRequest) -> wire.PlanReply:
        """Send a :class:`~planner.requests.PlanRequest`; return the decoded reply (the
        plan with the request ``id`` and the service ``timing``)."""
        wait = self.timeout
        if request.allowed_planning_time is not None:
            wait = max(wait, request.allowed_planning_time + REPLY_MARGIN)
        body = self.request("plan", wire.encode_plan_request(request), timeout=wait)
        reply = wire.decode_plan_reply(body)
        if request.id is not None:
            self._sent[request.id] = (request, _task_origin(reply.plan))
            self._sent.move_to_end(request.id)
            while len(self._sent) > REMEMBERED_REQUESTS:
                self._sent.popitem(last=False)
        return reply

    def replan(
        self,
        from_id: str,
        t: float,
        start_state: Mapping[str, ArrayLike],
        faults: Sequence[Any] = (),
        *,
        id: str | None = None,
        allowed_planning_time: float | None = None,
        origin: ArrayLike | None = None,
        **fields: Any,
    ) -> wire.PlanReply:
        """Re-plan the rest of the task of the plan requested as ``from_id``, from the
        measured ``start_state`` at task time ``t`` [s], with the fault set now known.

        The service warm-starts from the plan it sent for ``from_id`` if it still holds
        it, else it solves cold (``reply.plan.stats["replan"]["held"]`` says which).

        Parameters
        ----------
        from_id
            The id of an earlier plan request.
        t
            Task time [s] of ``start_state``.
        start_state
            ``{"q": (6+n,), "w": (6+n,)}`` measured.
        faults
            ``[(actuator, time [s]), ...]``, all known faults (task time).
        id
            This request's id (to re-plan from it in turn).
        allowed_planning_time
            Budget [s], as for :meth:`plan`.
        origin
            ``[x, y, z]`` NED [m] where the task was placed (``replan.origin``, used when
            the service no longer holds the plan); default the origin of the reply to
            ``from_id`` when this client sent that request, else none (the service then
            places the task through the measured end-effector position at ``t``).
        **fields
            ``robot``, ``task``, ``method``, ``actuator_limits``, ``environment``: default
            those of the request ``from_id`` when this client sent it (then the task
            origin of its reply goes along, for a cold re-plan), else ``robot`` and
            ``task`` are required; ``options``: default the held plan's (without its
            horizon, see :func:`planner.replan`), or the method's defaults.

        Returns
        -------
        service.wire.PlanReply
            The new plan (task time, from ``t``), its id and the service timing.
        """
        allowed = {"robot", "task", "method", "options", "actuator_limits", "environment"}
        unknown = sorted(set(fields) - allowed)
        if unknown:
            raise InvalidRequestError(
                f"replan: unknown argument {unknown[0]!r}; allowed: {sorted(allowed)}",
                field=unknown[0],
            )
        sent, sent_origin = self._sent.get(from_id, (None, None))
        if origin is None:
            origin = sent_origin
        elif not isinstance(origin, list):
            origin = np.asarray(origin, dtype=float).tolist()
        base = sent.to_wire() if sent is not None else {}
        base = {k: v for k, v in base.items() if k in allowed - {"options"}}
        body = {
            **base,
            **{k: v for k, v in fields.items() if v is not None},
            "start_state": dict(start_state),
            "faults": request_faults(faults),
            "replan": {
                "from": from_id,
                "t": t,
                **({"origin": origin} if origin is not None else {}),
            },
            "allowed_planning_time": (
                allowed_planning_time
                if allowed_planning_time is not None
                else self.default_budget()
            ),
        }
        if id is not None:
            body["id"] = id
        return self.plan_reply(wire.PlanRequest(**body))

    def check(
        self,
        robot: str,
        t: ArrayLike,
        q: ArrayLike,
        w: ArrayLike,
        w_dot: ArrayLike,
        *,
        faults: Sequence[Any] = (),
        actuator_limits: Any = None,
        id: str | None = None,
    ) -> dict[str, Any]:
        """Dynamic feasibility of a joint reference (see :func:`service.check.check_reference`).

        Returns
        -------
        dict
            The ``check-reply/1`` body with ``tau``, ``F``, ``unmet`` decoded to arrays.
        """
        request = wire.CheckRequest(
            robot=robot,
            reference={
                "t": np.asarray(t, dtype=np.float64),
                "q": np.asarray(q, dtype=np.float64),
                "w": np.asarray(w, dtype=np.float64),
                "w_dot": np.asarray(w_dot, dtype=np.float64),
            },
            faults=request_faults(faults),
            actuator_limits=actuator_limits,
            id=id,
        )
        body = wire.decode_reply(
            self.request("check", wire.encode_check_request(request)), wire.CHECK_REPLY
        )
        body = {
            k: (v if k in ("tau", "F", "unmet") else json_codec.from_json(v))
            for k, v in body.items()
        }
        for key in ("tau", "F", "unmet"):
            if key in body:
                body[key] = wire.decode_array(
                    body[key], key, ndim=2, max_rows=1 << 40, max_cols=1 << 20, finite=False
                )
        return body

    def robots(self) -> list[dict[str, Any]]:
        """The robots the service plans for (name, sizes, actuator names and limits)."""
        return wire.decode_reply(self.request("robots"), wire.ROBOTS_REPLY)["robots"]

    def tasks(self) -> list[str]:
        """The named tasks the service knows."""
        return wire.decode_reply(self.request("tasks"), wire.TASKS_REPLY)["tasks"]

    def status(self) -> dict[str, Any]:
        """Version, uptime [s], workers, queue, request counts of the service."""
        return wire.decode_reply(self.request("status"), wire.STATUS_REPLY)

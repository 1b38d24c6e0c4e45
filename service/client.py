"""Python client of the planning service.

>>> from service import PlannerClient
>>> with PlannerClient() as client:                       # tcp/127.0.0.1:7447
...     plan = client.plan("paper-uvms", "square", method="udmp-closed-form",
...                        faults=[(0, 6.0), (4, 6.0)], allowed_planning_time=10.0)
...     plan.q.shape, plan.F.shape

The client speaks the declared models: it builds a
:class:`~planner.requests.PlanRequest` (checked before it is sent), and decodes every
reply into its model of :mod:`service.replies`. Error replies are raised as the
:mod:`models.errors` exception of their code (``invalid_request`` ->
``InvalidRequestError``, ``unknown_name`` -> ``UnknownNameError``, ``infeasible`` ->
``InfeasibleProblemError``, ``timed_out`` -> ``PlanningTimeout``, ``solver_failed`` ->
``SolverError``, ``busy`` -> ``ServiceBusyError``, ``internal`` -> ``ServiceError``); no
reply before the timeout raises ``NoReplyError``, a session that cannot be opened
``ServiceUnreachableError`` (all three are ``ServiceError``). Which replier is believed:
:mod:`service.session`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from models.build_cache import BuildCache
from models.errors import InvalidRequestError
from planner.plan_result import Plan
from service import wire
from service.replies import CheckReply, PlanReply, RobotsReply, StatusReply, TasksReply
from service.session import ServiceSession
from service.zconfig import DEFAULT_PREFIX, ConfigLike

__all__ = ["PlannerClient", "request_faults"]

#: Seconds the client waits beyond ``allowed_planning_time`` (transfer, encoding).
REPLY_MARGIN = 5.0
#: Plan requests (with an id) a client remembers for :meth:`PlannerClient.replan`.
REMEMBERED_REQUESTS = 32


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


def _task_origin(plan: Plan) -> list[float] | None:
    """Where a replied plan's task is placed: a re-plan's ``stats.replan.origin``, else
    ``ee_ref[0]`` of a plan from the task's start (``t[0] = 0``), else None."""
    origin = (plan.stats.get("replan") or {}).get("origin")
    if origin is None and plan.t.size and plan.t[0] == 0.0:
        origin = plan.ee_ref[0].tolist()
    return None if origin is None else [float(x) for x in origin]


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
        Zenoh id (hex) of the one service to believe (:mod:`service.session`); default:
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
        self.queries = ServiceSession(connect, prefix, timeout, config, service_id)
        # id -> (request, task origin of its reply): what replan() re-sends
        self._sent: BuildCache[tuple[wire.PlanRequest, list[float] | None]] = BuildCache(
            REMEMBERED_REQUESTS
        )

    @property
    def prefix(self) -> str:
        """The service's key-space prefix."""
        return self.queries.prefix

    @property
    def timeout(self) -> float:
        """Seconds a query waits for its reply by default."""
        return self.queries.timeout

    @property
    def service_id(self) -> str | None:
        """The Zenoh id of the one service believed, or None."""
        return self.queries.service_id

    @property
    def _session(self) -> Any:
        """The open Zenoh session (for raw queries), or None once closed."""
        return self.queries.session

    # ----------------------------------------------------------------- lifecycle
    def close(self) -> None:
        """Close the session (idempotent)."""
        self.queries.close()

    def __enter__(self) -> PlannerClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def request(self, kind: str, body: bytes | None = None, timeout: float | None = None) -> bytes:
        """Send one query to ``<prefix>/<kind>`` and return the reply body
        (:meth:`service.session.ServiceSession.request`)."""
        return self.queries.request(kind, body, timeout)

    def services(self, timeout: float = 2.0) -> list[str]:
        """Zenoh ids of the services alive on this prefix (their liveliness tokens)."""
        return self.queries.services(timeout)

    def _budget(self, allowed_planning_time: float | None) -> float:
        return self.default_budget() if allowed_planning_time is None else allowed_planning_time

    def default_budget(self) -> float:
        """The ``allowed_planning_time`` [s] sent when none is given: what this client's
        timeout leaves after the reply margin (at least half the timeout)."""
        return max(self.timeout - REPLY_MARGIN, 0.5 * self.timeout)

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
    ) -> Plan:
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
            "allowed_planning_time": self._budget(allowed_planning_time),
        }
        return wire.PlanRequest(**{k: v for k, v in fields.items() if v is not None})

    def plan_reply(self, request: wire.PlanRequest) -> PlanReply:
        """Send a :class:`~planner.requests.PlanRequest`; return the decoded reply (the
        plan with the request ``id`` and the service ``timing``)."""
        wait = self.timeout
        if request.allowed_planning_time is not None:
            wait = max(wait, request.allowed_planning_time + REPLY_MARGIN)
        body = self.request("plan", wire.encode_plan_request(request), timeout=wait)
        reply = wire.decode_plan_reply(body)
        if request.id is not None:
            self._sent.put(request.id, (request, _task_origin(reply.plan)))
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
    ) -> PlanReply:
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
        service.PlanReply
            The new plan (task time, from ``t``), its id and the service timing.
        """
        allowed = {"robot", "task", "method", "options", "actuator_limits", "environment"}
        unknown = sorted(set(fields) - allowed)
        if unknown:
            raise InvalidRequestError(
                f"replan: unknown argument {unknown[0]!r}; allowed: {sorted(allowed)}",
                field=unknown[0],
            )
        sent, sent_origin = self._sent.find(from_id) or (None, None)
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
            "allowed_planning_time": self._budget(allowed_planning_time),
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
        environment: Mapping[str, Any] | None = None,
    ) -> dict[str, Any]:
        """Dynamic feasibility of a joint reference (see :func:`service.check.check_reference`).

        Returns
        -------
        dict
            The ``check-reply/1`` (:class:`~service.replies.CheckReply`) as a dict, with
            ``tau``, ``F``, ``unmet`` as arrays and non-finite ratios as floats.
        """
        fields = {
            "robot": robot,
            "reference": {
                "t": np.asarray(t, dtype=np.float64),
                "q": np.asarray(q, dtype=np.float64),
                "w": np.asarray(w, dtype=np.float64),
                "w_dot": np.asarray(w_dot, dtype=np.float64),
            },
            "faults": request_faults(faults),
            "actuator_limits": actuator_limits,
            "id": id,
            "environment": dict(environment) if environment is not None else None,
        }
        request = wire.CheckRequest(**{k: v for k, v in fields.items() if v is not None})
        body = self.request("check", wire.encode_check_request(request))
        return wire.decode_reply(body, CheckReply).result()

    def robots(self) -> list[dict[str, Any]]:
        """The robots the service plans for (name, sizes, actuator names and limits)."""
        reply = wire.decode_reply(self.request("robots"), RobotsReply)
        return [robot.model_dump() for robot in reply.robots]

    def tasks(self) -> list[str]:
        """The named tasks the service knows."""
        return wire.decode_reply(self.request("tasks"), TasksReply).tasks

    def status(self) -> dict[str, Any]:
        """Version, uptime [s], workers, queue, request counts of the service."""
        return wire.decode_reply(self.request("status"), StatusReply).model_dump(by_alias=True)

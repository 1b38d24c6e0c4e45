"""The plan reply (``uvms-planner/plan-reply/1``): a :class:`~planner.Plan` on the wire.

:meth:`PlanReplyBody.of` is the reply of a plan, :meth:`PlanReplyBody.plan` the plan of a
reply: encoding and decoding both go through the model, so the reply is what
``service/schemas/plan-reply.json`` says. Arrays are compact, time along axis 0; ``F`` is
held on ``[t_k, t_k+1)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Annotated, Any, ClassVar

from pydantic import Field, WithJsonSchema

from planner.plan_result import Plan
from planner.requests.arrays import REF
from planner.requests.schema_ids import PLAN_REPLY

from .base import JSONObject, Reply, Timing, array, schema_const

__all__ = ["PLAN_ARRAYS", "FaultEntry", "PlanReply", "PlanReplyBody"]

#: The array attributes of a plan, in reply order: name -> ndim.
PLAN_ARRAYS = {"t": 1, "q": 2, "w": 2, "w_dot": 2, "F": 2, "ee": 2, "ee_ref": 2}


def _method(schema: dict[str, Any]) -> None:
    from planner.methods.registry import method_names

    schema["enum"] = list(method_names())


class FaultEntry(Reply):
    """A fault of the plan: actuator index from ``time`` [s] on."""

    actuator: int | str
    time: float


class PlanReplyBody(Reply):
    """The plan: joint references and feedforward thrust, with diagnostics."""

    model_config = Reply.model_config | {"title": "uvms-planner plan reply"}
    what: ClassVar[str] = "plan reply"

    schema_: schema_const(PLAN_REPLY)
    id: str | None
    robot: str
    method: Annotated[str, Field(json_schema_extra=_method)]
    task: str = Field(description='Task name ("square", "waypoints", "samples", ...).')
    t: array(1, "(N+1,) sample times [s]")
    q: array(2, "(N+1, 6+n) generalised coordinates [m, rad]")
    w: array(2, "(N+1, 6+n) quasi-velocities [m/s, rad/s]")
    w_dot: array(2, "(N+1, 6+n) their derivatives [m/s^2, rad/s^2]")
    F: array(2, "(N, p) feedforward actuator forces on [t_k, t_k+1) [N, N m]")
    ee: array(2, "(N+1, 3) achieved end-effector position, NED [m]", cols=3)
    ee_ref: array(2, "(N+1, 3) demanded end-effector position, NED [m]", cols=3)
    ee_raw: Annotated[
        array(2, "", cols=3) | None,
        WithJsonSchema(
            {
                "oneOf": [{REF: "compact_array"}, {"type": "null"}],
                "description": "(N+1, 3) raw (unsmoothed) task path, NED [m], or null",
            }
        ),
    ]
    faults: list[FaultEntry]
    options: JSONObject
    metrics: JSONObject = Field(
        description="Figures of merit (numbers, or objects/lists of them per actuator); "
        'non-finite numbers are the strings "NaN", "Infinity", "-Infinity".'
    )
    stats: JSONObject = Field(
        description="Solver diagnostics (JSON values; non-finite numbers as in metrics)."
    )
    timing: Timing

    @classmethod
    def of(
        cls, plan: Plan, request_id: str | None = None, timing: Mapping[str, float] | None = None
    ) -> PlanReplyBody:
        """The reply of ``plan`` (``timing`` [s]: ``queue``, ``plan``, ``total``)."""
        return cls(
            schema=PLAN_REPLY,
            id=request_id,
            robot=str(plan.robot_name),
            method=str(plan.method),
            task=str(plan.task_name or ""),
            **{name: getattr(plan, name) for name in PLAN_ARRAYS},
            ee_raw=plan.ee_raw,
            faults=[{"actuator": a, "time": t} for a, t in plan.faults or ()],
            options=dict(plan.options or {}),
            metrics=dict(plan.metrics or {}),
            stats=dict(plan.stats or {}),
            timing=dict(timing or {}),
        )

    def plan(self) -> Plan:
        """The :class:`~planner.Plan` this reply carries (no environment, task spec or
        origin: a reply does not hold them)."""
        return Plan(
            **{name: getattr(self, name) for name in PLAN_ARRAYS},
            method=self.method,
            robot_name=self.robot,
            options=self.options,
            stats=self.stats,
            metrics=self.metrics,
            faults=tuple((f.actuator, float(f.time)) for f in self.faults),
            ee_raw=self.ee_raw,
            task_name=self.task,
        )


@dataclass(frozen=True)
class PlanReply:
    """A decoded plan reply: the :class:`planner.Plan`, the request ``id`` and the
    service ``timing`` [s] (``queue``: receipt to start of planning, ``plan``, ``total``)."""

    plan: Plan
    id: str | None = None
    timing: dict[str, float] = field(default_factory=dict)

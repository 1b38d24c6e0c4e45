"""The reply bodies of the planning service, declared (for their JSON Schema files).

The service encodes replies directly (:mod:`service.wire`); these models declare what
those bodies hold, so that ``service/schemas/*.json`` is generated from one place and the
tests validate real replies against it. Arrays are compact (``#/$defs/compact_array``);
non-finite numbers in metrics, stats and ratios travel as the strings ``"NaN"``,
``"Infinity"``, ``"-Infinity"`` (``#/$defs/xnumber``).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema

from planner.requests.arrays import REF
from planner.requests.schema_ids import (
    CHECK_REPLY,
    ERROR,
    PLAN_REPLY,
    ROBOTS_REPLY,
    STATUS_REPLY,
    TASKS_REPLY,
)

__all__ = [
    "CheckReply",
    "ErrorReply",
    "PlanReplyBody",
    "RobotsReply",
    "StatusReply",
    "TasksReply",
]

ERROR_CODES = (
    "invalid_request",  # malformed, wrong schema/types/sizes, bad values
    "unknown_name",  # unknown robot, task, method, actuator name
    "infeasible",  # the request cannot be met (authority, limits)
    "timed_out",  # the planning time budget ran out
    "solver_failed",  # a numerical backend failed (not a timeout)
    "busy",  # worker queue full: retry later
    "internal",  # a bug or a server-side failure
)

XNUMBER: dict[str, Any] = {
    "oneOf": [{"type": "number"}, {"enum": ["NaN", "Infinity", "-Infinity"]}],
    "description": "A number; non-finite values as the strings NaN, Infinity, -Infinity.",
}


def _array(description: str) -> Any:
    return Annotated[
        Any,
        WithJsonSchema({REF: "compact_array", "description": description}),
    ]


def _schema_const(name: str) -> Any:
    return Annotated[Literal[name], Field(alias="schema")]  # type: ignore[valid-type]


def _method(schema: dict[str, Any]) -> None:
    from planner.methods.registry import method_names

    schema["enum"] = list(method_names())


def _methods_enum(schema: dict[str, Any]) -> None:
    from planner.methods.registry import method_names

    schema["items"] = {"enum": list(method_names())}


Seconds = Annotated[float, Field(ge=0.0)]
Timing = Annotated[
    dict[str, float], Field(description="Service times [s]: queue, plan/check, total.")
]


class _Reply(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class FaultEntry(_Reply):
    actuator: int | str
    time: float


class PlanReplyBody(_Reply):
    """The plan: joint references and feedforward thrust, with diagnostics."""

    model_config = ConfigDict(title="uvms-planner plan reply")

    schema_: _schema_const(PLAN_REPLY)
    id: str | None
    robot: str
    method: Annotated[str, Field(json_schema_extra=_method)]
    task: str = Field(description='Task name ("square", "waypoints", "samples", ...).')
    t: _array("(N+1,) sample times [s]")
    q: _array("(N+1, 6+n) generalised coordinates [m, rad]")
    w: _array("(N+1, 6+n) quasi-velocities [m/s, rad/s]")
    w_dot: _array("(N+1, 6+n) their derivatives [m/s^2, rad/s^2]")
    F: _array("(N, p) feedforward actuator forces on [t_k, t_k+1) [N, N m]")
    ee: _array("(N+1, 3) achieved end-effector position, NED [m]")
    ee_ref: _array("(N+1, 3) demanded end-effector position, NED [m]")
    ee_raw: Annotated[
        Any,
        WithJsonSchema(
            {
                "oneOf": [{REF: "compact_array"}, {"type": "null"}],
                "description": "(N+1, 3) raw (unsmoothed) task path, NED [m], or null",
            }
        ),
    ]
    faults: list[FaultEntry]
    options: dict[str, Any]
    metrics: dict[str, Any] = Field(
        description="Figures of merit (numbers, or objects/lists of them per actuator); "
        'non-finite numbers are the strings "NaN", "Infinity", "-Infinity".'
    )
    stats: dict[str, Any] = Field(
        description="Solver diagnostics (JSON values; non-finite numbers as in metrics)."
    )
    timing: Timing


class ActuatorCheck(_Reply):
    name: str
    index: Annotated[int, Field(ge=0)]
    min: float
    max: float
    failed_at: float | None
    peak: float = Field(description="signed force of largest magnitude [N or N m]")
    peak_time: float
    ratio: Annotated[Any, WithJsonSchema({REF: "xnumber"})] = Field(
        description='largest F/max (F/min for F<0); > 1 is over the limit; "Infinity" when '
        "a zero limit is asked for force"
    )
    time_over_limit: Seconds


class PairClearance(_Reply):
    pair: str = Field(description='e.g. "J1 link / hull", "hull / sphere 0"')
    min_clearance: float = Field(description="smallest distance minus the clearance [m]")
    time: float = Field(description="when [s]")


class CheckReply(_Reply):
    """Required thrust per actuator against its limits."""

    model_config = ConfigDict(
        title="uvms-planner check reply: required thrust per actuator against limits"
    )

    schema_: _schema_const(CHECK_REPLY)
    id: str | None
    robot: str
    feasible: bool = Field(description="within the thrust limits and collision-free")
    collision_free: bool
    collisions: list[PairClearance] = Field(description="per checked pair, worst first")
    min_norm_within_limits: bool
    bounded_check: Literal["qp", "none", "not-needed"]
    allocation: str
    n_samples: int
    duration: float
    actuators: list[ActuatorCheck]
    unmet_peak: float
    unmet_time: float
    steps_over_limit: int
    tau: _array("(K, 6+n) inverse-dynamics forces [N, N m]")
    F: _array("(K, p) required actuator forces [N, N m]")
    unmet: _array("(K, 6+n) tau - E F [N, N m]")
    timing: Timing


class ErrorReply(_Reply):
    """The payload of a Zenoh error reply."""

    model_config = ConfigDict(title="uvms-planner error reply (the payload of a Zenoh error reply)")

    schema_: _schema_const(ERROR)
    code: Literal[ERROR_CODES]  # type: ignore[valid-type]
    message: str
    field: str | None = Field(description="Dotted name of the offending field, e.g. faults[0].time")
    id: str | None = None


class RobotInfo(_Reply):
    name: str
    n_dof: int
    n_actuators: int
    dof_names: list[str]
    actuator_names: list[str]
    actuator_limits: list[
        Annotated[list[float], Field(min_length=2, max_length=2, description="[min, max]")]
    ] = Field(description="[min, max] per actuator [N or N m]")
    home_q: list[float]


class RobotsReply(_Reply):
    """The robots the service plans for."""

    model_config = ConfigDict(title="uvms-planner robots reply")

    schema_: _schema_const(ROBOTS_REPLY)
    robots: list[RobotInfo]


class TasksReply(_Reply):
    """The named tasks and the planning methods."""

    model_config = ConfigDict(title="uvms-planner tasks reply")

    schema_: _schema_const(TASKS_REPLY)
    tasks: list[str]
    methods: Annotated[list[str], Field(json_schema_extra=_methods_enum)]


class StatusReply(_Reply):
    """Version, uptime, queue and counts of a running service."""

    model_config = ConfigDict(title="uvms-planner status reply")

    schema_: _schema_const(STATUS_REPLY)
    version: str
    prefix: str
    zenoh_id: str | None
    uptime: Seconds = Field(description="[s]")
    executor: Literal["thread", "process"]
    workers: int
    queue_size: int
    running: int
    queued: int
    counts: dict[str, int] = Field(description="Replies so far by outcome: ok or the error code.")
    robots: list[str]
    methods: list[str]

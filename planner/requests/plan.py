"""The plan request (``uvms-planner/plan-request/1``): one typed object from the wire to the solver.

The payload of ``<prefix>/plan``, the line of a batch manifest, and what
:func:`planner.plan` and :func:`planner.replan` build from their arguments: every front
end decodes into :class:`PlanRequest` once and hands it to :func:`planner.solve`
(:func:`planner.prepare` turns it into the :class:`~planner.methods.context.PlanningContext`
the methods plan). Decoding validates the types, sizes and ranges of every field, the
method's ``options`` with its declared model and a named task's ``params`` with theirs;
what depends on the robot (vector lengths, actuator names, joint limits) is checked when
the request is prepared.

A new field is one attribute here (with its type and range), read in
:mod:`planner.prepare`; the JSON Schema file follows (``python -m service.schema_files``).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import (
    Field,
    ValidationInfo,
    WrapSerializer,
    WrapValidator,
    field_serializer,
    field_validator,
    model_validator,
)

from models.declared import (
    Declared,
    DeclaredRoot,
    Float,
    Name,
    custom_error,
    fmt,
    validate_nested,
)
from models.robot import Robot

from .common import (
    MAX_ANGLE,
    MAX_FAULTS,
    MAX_PLANNING_TIME,
    MAX_TIME,
    ActuatorRef,
    Params,
    RequestId,
)
from .environment import Environment, Position
from .limits import ActuatorLimits
from .schema_ids import PLAN_REQUEST
from .state import StartState
from .tasks import TaskSpec

__all__ = [
    "Budget",
    "Fault",
    "PlanRequest",
    "Replan",
    "schema_required",
]


class Fault(Declared):
    """From ``time`` on, ``actuator`` gives no force."""

    actuator: ActuatorRef
    time: Annotated[
        Float,
        Field(ge=0.0, le=MAX_TIME, description=f"Fault time [s] (task time), [0, {MAX_TIME:g}]."),
    ]

    def pair(self) -> tuple[int | str, float]:
        """``(actuator, time)`` as :meth:`models.Robot.normalize_faults` takes it."""
        return (self.actuator, self.time)


Budget = Annotated[
    Float,
    Field(
        gt=0.0,
        le=MAX_PLANNING_TIME,
        description="Time budget [s] counted from receipt at the server (queueing included).",
    ),
]


class Replan(Declared):
    """Re-plan the rest of an earlier plan's task from ``start_state`` at task time ``t``
    (with the request's ``faults``: the whole fault set now known).

    The service keeps the last plans it sent, by request id, and warm-starts from the one
    ``from`` names; when it holds none (``from`` not given, or the plan gone) the plan is
    solved cold (``stats.replan.held`` is false) with the task placed at ``origin``, or,
    without ``origin``, so that it passes through the measured end-effector position at
    ``t``.
    """

    from_: RequestId | None = Field(
        None, alias="from", description="The id of an earlier plan request (its reply's id)."
    )
    t: Annotated[
        Float,
        Field(ge=0.0, le=MAX_TIME, description=f"Task time [s] of start_state, [0, {MAX_TIME:g}]."),
    ]
    origin: Position = Field(
        None,
        description="NED position [m] the task was placed at (the earlier reply's "
        "stats.replan.origin, or its ee_ref[0]), for a cold re-plan.",
    )
    heading: Annotated[
        Float,
        Field(
            ge=-MAX_ANGLE,
            le=MAX_ANGLE,
            description="Yaw [rad] the heading band is centred on (the first plan's start "
            "yaw), for a cold re-plan; default the yaw of start_state.",
        ),
    ] = None


def schema_required(schema: dict[str, Any]) -> None:
    """JSON Schema hook of a request: ``schema`` has a default for Python callers, on the
    wire it is required; the description is the docstring's first paragraph (the rest
    speaks of Python)."""
    schema["required"] = ["schema", *schema.get("required", [])]
    schema["description"] = schema.get("description", "").split("\n\n")[0]


def _method_enum(schema: dict[str, Any]) -> None:
    from planner.methods.registry import method_names

    schema["enum"] = list(method_names())


def _robot_or_name(value: Any, handler: Any) -> Any:
    return value if isinstance(value, Robot) else handler(value)


def _robot_name(value: Any, handler: Any) -> Any:
    return value.name if isinstance(value, Robot) else handler(value)


def _task_or_spec(value: Any, handler: Any) -> Any:
    from planner.tasks.task import Task

    return value if isinstance(value, Task) else handler(value)


def _task_spec(value: Any, handler: Any) -> Any:
    from planner.tasks.task import Task

    return value.spec if isinstance(value, Task) else handler(value)


def _declared_or_params(value: Any, handler: Any) -> Any:
    return value if isinstance(value, Declared) else handler(value)


#: The robot: a name served by the service (see ``<prefix>/robots``); from Python also a
#: loaded :class:`models.Robot`.
RobotRef = Annotated[
    Name,
    WrapValidator(_robot_or_name),
    WrapSerializer(_robot_name),
    Field(description="Robot name served by the service (see <prefix>/robots)."),
]
#: The task: a :class:`~planner.requests.tasks.TaskSpec`; from Python also a built
#: :class:`planner.Task`.
TaskRef = Annotated[TaskSpec, WrapValidator(_task_or_spec), WrapSerializer(_task_spec)]
#: The method's options: on the wire a flat object (:data:`~.common.Params`), validated
#: with the method's declared model; from Python also an instance of that model.
MethodOptions = Annotated[
    Params, WrapValidator(_declared_or_params), Field(description="The method's options.")
]


class PlanRequest(DeclaredRoot):
    """A plan request (``uvms-planner/plan-request/1``).

    Attributes
    ----------
    robot
        The robot's name (a Python caller may give the :class:`models.Robot` itself).
    task
        The task's spec (a Python caller may give the :class:`planner.Task` itself).
    method
        A registered planning method (``planner.METHODS``).
    start_state
        Where the robot starts (default its ``home_q`` at rest); for a re-plan, the
        measured state at ``replan.t``.
    faults
        The fault schedule, task time.
    actuator_limits
        Limit overrides.
    options
        The method's options, an instance of its declared model (its ``options_type``;
        the keys given are its ``model_fields_set``), or None for the defaults (for a
        re-plan: the replaced plan's).
    allowed_planning_time
        Budget [s] (at the service: counted from receipt).
    environment
        Seabed, obstacles, clearance and ocean current; None: none (for a re-plan: the
        replaced plan's).
    replan
        Re-plan an earlier plan from ``start_state``.
    """

    model_config = Declared.model_config | {
        "title": "uvms-planner plan request (query payload of <prefix>/plan)",
        "json_schema_extra": schema_required,
    }

    schema_: Literal[PLAN_REQUEST] = Field(PLAN_REQUEST, alias="schema")
    id: RequestId | None = None
    robot: RobotRef
    task: TaskRef
    method: str = Field("udmp-closed-form", json_schema_extra=_method_enum)
    start_state: StartState = None
    faults: Annotated[tuple[Fault, ...], Field(max_length=MAX_FAULTS)] = ()
    actuator_limits: ActuatorLimits | None = None
    options: MethodOptions | None = None
    allowed_planning_time: Budget | None = None
    environment: Environment = Field(
        None, description="Seabed, obstacles, clearance and ocean current."
    )
    replan: Replan = Field(
        None, description="Re-plan an earlier plan from start_state (start_state required)."
    )

    @model_validator(mode="after")
    def _replan_needs_a_state(self) -> PlanRequest:
        if self.replan is not None and (self.start_state is None or self.start_state.q is None):
            raise custom_error(
                "start_state: required with replan (the measured state at replan.t)",
                "start_state",
            )
        return self

    @field_validator("method", mode="plain")
    @classmethod
    def _known_method(cls, value: Any) -> str:
        from planner.methods.registry import method_names

        names = method_names()
        if not isinstance(value, str) or value not in names:
            shown = fmt(value) if isinstance(value, str) else type(value).__name__
            raise custom_error(f"unknown method {shown}; valid: {list(names)}", kind="unknown_name")
        return value

    @field_validator("options")
    @classmethod
    def _method_options(cls, value: Any, info: ValidationInfo) -> Declared:
        """The options as the method's declared model (validated once, here)."""
        from planner.methods.registry import get_method

        if "method" not in info.data:  # an unknown method: reported for ``method``
            return value
        kind = get_method(info.data["method"]).options_type
        if isinstance(value, Declared) and not isinstance(value, kind):
            raise custom_error(
                f"a {type(value).__name__} is not the options of method "
                f"{info.data['method']!r} (a {kind.__name__} or a mapping)"
            )
        return validate_nested(kind, value)

    @field_serializer("options")
    def _given_options(self, options: Declared | None, info: Any) -> Any:
        """On the wire the options given (``model_fields_set``), as they were sent."""
        if options is None or info.mode != "json":
            return options
        return options.model_dump(mode="json", exclude_unset=True, by_alias=True)

    @property
    def task_label(self) -> str:
        """Short description of the task for logs: its name, or ``waypoints[K]``."""
        task = self.task
        return task.label if isinstance(task, TaskSpec) else task.name

    def fault_pairs(self) -> list[tuple[int | str, float]]:
        """``[(actuator, time), ...]``."""
        return [f.pair() for f in self.faults]

    def to_wire(self) -> dict[str, Any]:
        """The request as a JSON-able dict (arrays in the compact base64 form)."""
        return self.model_dump(mode="json", by_alias=True, exclude_none=True)

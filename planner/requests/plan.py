"""Plan and check requests, and the pieces they share (faults, start state, limits).

``uvms-planner/plan-request/1`` is the query payload of ``<prefix>/plan`` and the line of
a batch manifest; ``uvms-planner/check-request/1`` the payload of ``<prefix>/check``.
Decoding validates types, sizes and ranges; what depends on the robot (vector lengths,
actuator names, joint limits) is checked when the request is planned.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    Field,
    PlainSerializer,
    PlainValidator,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from models.declared import (
    HERE,
    NAME_RE,
    Declared,
    DeclaredRoot,
    Float,
    Name,
    custom_error,
    fmt,
    full_match,
)

from .arrays import REF, decode_array, matrix, vector
from .common import (
    MAX_ACCELERATION,
    MAX_ANGLE,
    MAX_FAULTS,
    MAX_FORCE,
    MAX_PLANNING_TIME,
    MAX_POSITION,
    MAX_RATE,
    MAX_SAMPLES,
    MAX_SPEED,
    MAX_TIME,
    MAX_VECTOR,
    MIN_LIMIT_SPAN,
    MIN_STEP,
    ActuatorRef,
    Params,
    RequestId,
)
from .environment import Environment, Position
from .schema_ids import CHECK_REQUEST, PLAN_REQUEST
from .tasks import TaskSpec

__all__ = [
    "CHECK_REQUEST",
    "PLAN_REQUEST",
    "ActuatorLimits",
    "CheckRequest",
    "Fault",
    "PlanRequest",
    "Reference",
    "Replan",
    "StartState",
]


class Fault(Declared):
    """From ``time`` on, ``actuator`` gives no force."""

    actuator: ActuatorRef
    time: Annotated[
        Float,
        Field(ge=0.0, le=MAX_TIME, description=f"Fault time [s] (task time), [0, {MAX_TIME:g}]."),
    ]

    def pair(self) -> tuple[int | str, float]:
        """``(actuator, time)`` as ``planner.plan`` takes it."""
        return (self.actuator, self.time)


#: Ranges of the entries of ``q``, ``w`` and ``w_dot`` (:data:`~.arrays.Bounds`).
Q_BOUNDS = ((MAX_POSITION, "m"),) * 3 + ((MAX_ANGLE, "rad"),)
W_BOUNDS = ((MAX_SPEED, "m/s"),) * 3 + ((MAX_RATE, "rad/s"),)
A_BOUNDS = ((MAX_ACCELERATION, "m/s^2"),) * 3 + ((MAX_ACCELERATION, "rad/s^2"),)
_Q_RANGE = f"|x|, |y|, |z| <= {MAX_POSITION:g} m, angles within +-{MAX_ANGLE:.4g} rad"
_W_RANGE = f"|u|, |v|, |w| <= {MAX_SPEED:g} m/s, rates within +-{MAX_RATE:g} rad/s"
_A_RANGE = f"each within +-{MAX_ACCELERATION:g} m/s^2 or rad/s^2"

Coordinates = vector(
    MAX_VECTOR,
    description=f"[x, y, z, roll, pitch, yaw, q_1..q_n] [m, rad]; {_Q_RANGE}.",
    bounds=Q_BOUNDS,
)
Velocities = vector(
    MAX_VECTOR,
    description=f"[u, v, w, p, q, r, qd_1..qd_n] [m/s, rad/s]; {_W_RANGE}.",
    bounds=W_BOUNDS,
)
Times = vector(
    MAX_SAMPLES,
    min_rows=2,
    description=f"Sample times [s], increasing by at least {MIN_STEP:g} s, within "
    f"+-{MAX_TIME:g} s.",
    bounds=((MAX_TIME, "s"),),
)
QRows = matrix(
    MAX_SAMPLES,
    max_cols=MAX_VECTOR,
    description=f"q, (K, 6+n) [m, rad]; {_Q_RANGE}.",
    bounds=Q_BOUNDS,
)
WRows = matrix(
    MAX_SAMPLES,
    max_cols=MAX_VECTOR,
    description=f"w, (K, 6+n) [m/s, rad/s]; {_W_RANGE}.",
    bounds=W_BOUNDS,
)
ARows = matrix(
    MAX_SAMPLES,
    max_cols=MAX_VECTOR,
    description=f"w_dot, (K, 6+n) [m/s^2, rad/s^2]; {_A_RANGE}.",
    bounds=A_BOUNDS,
)


class StartState(Declared):
    """Start state; the robot's ``home_q`` at rest by default."""

    q: Coordinates
    w: Velocities = None

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{"q": ..., "w": ...}`` (``w`` only when given)."""
        return {k: getattr(self, k) for k in ("q", "w") if getattr(self, k) is not None}


def _limits(value: Any) -> dict[str, tuple[float, float]] | np.ndarray:
    if isinstance(value, Mapping):
        if len(value) > MAX_VECTOR:
            raise custom_error(f"{len(value)} actuator limits; at most {MAX_VECTOR} allowed")
        out: dict[str, tuple[float, float]] = {}
        for key, pair in value.items():
            if not isinstance(key, str) or not NAME_RE.fullmatch(key):
                raise custom_error(f"{HERE}: {fmt(key)} is not an actuator name")
            ok = isinstance(pair, list | tuple) and len(pair) == 2
            if not ok or not all(
                isinstance(x, int | float) and not isinstance(x, bool) and abs(x) < float("inf")
                for x in pair
            ):
                raise custom_error(f"{HERE}.{key} must be [min, max] (finite numbers)", f".{key}")
            lo, hi = float(pair[0]), float(pair[1])
            _check_pair(lo, hi, f".{key}")
            out[key] = (lo, hi)
        return out
    try:
        arr = decode_array(value, HERE, ndim=2, max_rows=MAX_VECTOR, cols=2)
    except Exception as exc:  # InvalidRequestError from the codec
        field = getattr(exc, "field", None) or HERE
        raise custom_error(str(exc), sub=field[len(HERE) :]) from None
    for i, (lo, hi) in enumerate(arr):
        _check_pair(float(lo), float(hi), f"[{i}]")
    return arr


def _check_pair(lo: float, hi: float, sub: str) -> None:
    """``[lo, hi]`` within ``+-MAX_FORCE`` and ``hi - lo >= MIN_LIMIT_SPAN``."""
    where = f"{HERE}{sub} = [{fmt(lo)}, {fmt(hi)}]"
    if max(abs(lo), abs(hi)) > MAX_FORCE:
        raise custom_error(
            f"{where} is out of range; allowed within [{fmt(-MAX_FORCE)}, {fmt(MAX_FORCE)}] "
            "N or N m",
            sub,
        )
    if not hi - lo >= MIN_LIMIT_SPAN:
        raise custom_error(f"{where}: min must be < max by at least {fmt(MIN_LIMIT_SPAN)}", sub)


def _limits_json(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): [float(lo), float(hi)] for k, (lo, hi) in value.items()}
    return np.asarray(value, dtype=np.float64).tolist()


_FORCE_SCHEMA = {"type": "number", "minimum": -MAX_FORCE, "maximum": MAX_FORCE}

#: Actuator limit overrides: ``{name: [min, max]}`` or a (p, 2) array [N or N m].
ActuatorLimits = Annotated[
    Any,
    PlainValidator(_limits),
    PlainSerializer(_limits_json, when_used="json"),
    WithJsonSchema(
        {
            "oneOf": [
                {
                    "type": "object",
                    "maxProperties": MAX_VECTOR,
                    "propertyNames": {"pattern": full_match(NAME_RE.pattern)},
                    "additionalProperties": {
                        "type": "array",
                        "items": _FORCE_SCHEMA,
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
                {
                    "type": "array",
                    "maxItems": MAX_VECTOR,
                    "items": {
                        "type": "array",
                        "items": _FORCE_SCHEMA,
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
                {REF: "compact_array"},
            ],
            "description": "Actuator limit overrides [N or N m]: {name: [min, max]} or (p, 2), "
            f"min < max (by {MIN_LIMIT_SPAN:g} at least), each within +-{MAX_FORCE:g}.",
        }
    ),
]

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
    named; when it no longer holds it the plan is solved cold (``stats.replan.held`` is
    false) with the task placed at ``origin``, or, without ``origin``, so that
    it passes through the measured end-effector position at ``t``.
    """

    from_: RequestId = Field(
        alias="from", description="The id of an earlier plan request (its reply's id)."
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


def _schema_required(schema: dict[str, Any]) -> None:
    # "schema" has a default for Python callers; on the wire it is required
    schema["required"] = ["schema", *schema.get("required", [])]


def _method_enum(schema: dict[str, Any]) -> None:
    from planner.methods.registry import method_names

    schema["enum"] = list(method_names())


class PlanRequest(DeclaredRoot):
    """A plan request (``uvms-planner/plan-request/1``)."""

    model_config = Declared.model_config | {
        "title": "uvms-planner plan request (query payload of <prefix>/plan)",
        "json_schema_extra": _schema_required,
    }

    schema_: Literal[PLAN_REQUEST] = Field(PLAN_REQUEST, alias="schema")
    id: RequestId | None = None
    robot: Name = Field(description="Robot name served by the service (see <prefix>/robots).")
    task: TaskSpec
    method: str = Field("udmp-closed-form", json_schema_extra=_method_enum)
    start_state: StartState = None
    faults: Annotated[tuple[Fault, ...], Field(max_length=MAX_FAULTS)] = ()
    actuator_limits: ActuatorLimits | None = None
    options: Params | None = Field(None, description="The method's options.")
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

    @property
    def task_label(self) -> str:
        """Short description of the task for logs: its name, or ``waypoints[K]``."""
        return self.task.label

    def fault_pairs(self) -> list[tuple[int | str, float]]:
        """``[(actuator, time), ...]``."""
        return [f.pair() for f in self.faults]

    def to_wire(self) -> dict[str, Any]:
        """The request as a JSON-able dict (arrays in the compact base64 form)."""
        return self.model_dump(mode="json", by_alias=True, exclude_none=True)


class Reference(Declared):
    """A joint reference ``(t, q, w, w_dot)`` of K samples."""

    t: Times
    q: QRows
    w: WRows
    w_dot: ARows

    @model_validator(mode="after")
    def _shapes(self) -> Reference:
        steps = np.diff(self.t)
        if np.any(steps <= 0.0):
            k = int(np.nonzero(steps <= 0.0)[0][0])
            raise custom_error(f"{HERE}.t must be strictly increasing (t[{k + 1}] <= t[{k}])", ".t")
        if np.any(steps < MIN_STEP):
            k = int(np.nonzero(steps < MIN_STEP)[0][0])
            raise custom_error(
                f"{HERE}.t[{k + 1}] - t[{k}] = {fmt(float(steps[k]))} s; samples must be at "
                f"least {fmt(MIN_STEP)} s apart",
                f".t[{k + 1}]",
            )
        for key in ("q", "w", "w_dot"):
            rows = getattr(self, key).shape[0]
            if rows != self.t.size:
                raise custom_error(
                    f"{HERE}.{key} has {rows} rows but {HERE}.t has {self.t.size}", f".{key}"
                )
        if not self.q.shape == self.w.shape == self.w_dot.shape:
            raise custom_error(f"{HERE}.q, .w and .w_dot must have the same shape")
        return self


class CheckRequest(DeclaredRoot):
    """A check request (``uvms-planner/check-request/1``): a reference to check."""

    model_config = Declared.model_config | {
        "title": "uvms-planner check request (query payload of <prefix>/check)",
        "json_schema_extra": _schema_required,
    }

    schema_: Literal[CHECK_REQUEST] = Field(CHECK_REQUEST, alias="schema")
    id: RequestId | None = None
    robot: Name
    reference: Reference
    faults: Annotated[tuple[Fault, ...], Field(max_length=MAX_FAULTS)] = ()
    actuator_limits: ActuatorLimits | None = None
    environment: Environment = Field(
        None, description="Seabed, obstacles and clearance the reference is checked against."
    )

    def fault_pairs(self) -> list[tuple[int | str, float]]:
        """``[(actuator, time), ...]``."""
        return [f.pair() for f in self.faults]

    def to_wire(self) -> dict[str, Any]:
        """The request as a JSON-able dict (arrays in the compact base64 form)."""
        return self.model_dump(mode="json", by_alias=True, exclude_none=True)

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

from models.declared import HERE, NAME_RE, Declared, DeclaredRoot, Float, Name, custom_error, fmt

from .arrays import REF, decode_array, matrix, vector
from .common import (
    MAX_FAULTS,
    MAX_PLANNING_TIME,
    MAX_SAMPLES,
    MAX_VECTOR,
    ActuatorRef,
    Params,
    RequestId,
)
from .environment import Environment
from .tasks import TaskSpec

__all__ = [
    "CHECK_REQUEST",
    "PLAN_REQUEST",
    "ActuatorLimits",
    "CheckRequest",
    "Fault",
    "PlanRequest",
    "Reference",
    "StartState",
]

PLAN_REQUEST = "uvms-planner/plan-request/1"
CHECK_REQUEST = "uvms-planner/check-request/1"


class Fault(Declared):
    """From ``time`` on, ``actuator`` gives no force."""

    actuator: ActuatorRef
    time: Annotated[Float, Field(ge=0.0, description="Fault time [s] (task time).")]

    def pair(self) -> tuple[int | str, float]:
        """``(actuator, time)`` as ``planner.plan`` takes it."""
        return (self.actuator, self.time)


Coordinates = vector(MAX_VECTOR, description="[x, y, z, roll, pitch, yaw, q_1..q_n] [m, rad]")
Velocities = vector(MAX_VECTOR, description="[u, v, w, p, q, r, qd_1..qd_n] [m/s, rad/s]")
Times = vector(MAX_SAMPLES, min_rows=2, description="Sample times [s], increasing.")
Rows = matrix(MAX_SAMPLES, max_cols=MAX_VECTOR, description="(K, 6+n), SI units")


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
            if lo > hi:
                raise custom_error(
                    f"{HERE}.{key} = [{fmt(lo)}, {fmt(hi)}]: min must be <= max", f".{key}"
                )
            out[key] = (lo, hi)
        return out
    try:
        arr = decode_array(value, HERE, ndim=2, max_rows=MAX_VECTOR, cols=2)
    except Exception as exc:  # InvalidRequestError from the codec
        field = getattr(exc, "field", None) or HERE
        raise custom_error(str(exc), sub=field[len(HERE) :]) from None
    bad = np.nonzero(arr[:, 0] > arr[:, 1])[0]
    if bad.size:
        i = int(bad[0])
        raise custom_error(f"{HERE}[{i}] = {arr[i].tolist()}: min must be <= max", f"[{i}]")
    return arr


def _limits_json(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): [float(lo), float(hi)] for k, (lo, hi) in value.items()}
    return np.asarray(value, dtype=np.float64).tolist()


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
                    "propertyNames": {"pattern": "^" + NAME_RE.pattern + "$"},
                    "additionalProperties": {
                        "type": "array",
                        "items": {"type": "number"},
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
                {
                    "type": "array",
                    "maxItems": MAX_VECTOR,
                    "items": {
                        "type": "array",
                        "items": {"type": "number"},
                        "minItems": 2,
                        "maxItems": 2,
                    },
                },
                {REF: "compact_array"},
            ],
            "description": "Actuator limit overrides [N or N m]: {name: [min, max]} or (p, 2).",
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

    schema_: Literal["uvms-planner/plan-request/1"] = Field(PLAN_REQUEST, alias="schema")
    id: RequestId | None = None
    robot: Name = Field(description="Robot name served by the service (see <prefix>/robots).")
    task: TaskSpec
    method: str = Field("udmp-closed-form", json_schema_extra=_method_enum)
    start_state: StartState = None
    faults: Annotated[tuple[Fault, ...], Field(max_length=MAX_FAULTS)] = ()
    actuator_limits: ActuatorLimits | None = None
    options: Params | None = Field(None, description="The method's options.")
    allowed_planning_time: Budget | None = None
    environment: Environment = Field(None, description="Seabed, obstacles and clearance.")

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
    q: Rows
    w: Rows
    w_dot: Rows

    @model_validator(mode="after")
    def _shapes(self) -> Reference:
        steps = np.diff(self.t)
        if np.any(steps <= 0.0):
            k = int(np.nonzero(steps <= 0.0)[0][0])
            raise custom_error(f"{HERE}.t must be strictly increasing (t[{k + 1}] <= t[{k}])", ".t")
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

    schema_: Literal["uvms-planner/check-request/1"] = Field(CHECK_REQUEST, alias="schema")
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

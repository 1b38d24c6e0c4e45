"""Sizes and small field types shared by the request declarations.

The size limits are part of the contract (the JSON Schema files state them) and are
checked while decoding, before any robot is loaded or solver built.
"""

from __future__ import annotations

import math
import re
from typing import Annotated, Any

from pydantic import Field, PlainValidator, WithJsonSchema

from models import ranges as _robot_ranges
from models.declared import HERE, KEY_RE, NAME_RE, Float, Key, custom_error, fmt, full_match

__all__ = [
    "MAX_ACCELERATION",
    "MAX_ANGLE",
    "MAX_FAULTS",
    "MAX_FORCE",
    "MAX_LIST",
    "MAX_OPTIONS",
    "MAX_PLANNING_TIME",
    "MAX_POSITION",
    "MAX_RATE",
    "MAX_SAMPLES",
    "MAX_SPEED",
    "MAX_STRING",
    "MAX_TIME",
    "MAX_VECTOR",
    "MAX_WAYPOINTS",
    "MIN_LENGTH",
    "MIN_LIMIT_SPAN",
    "MIN_SPACING",
    "MIN_STEP",
    "ActuatorRef",
    "Duration",
    "Offset",
    "OptionValue",
    "Params",
    "RequestId",
    "Size",
    "Step",
    "Time",
]

#: Most time samples in a ``samples`` task or a checked reference.
MAX_SAMPLES = 100_000
#: Most waypoints in a ``waypoints`` task.
MAX_WAYPOINTS = 10_000
#: Longest state vector, most actuators.
MAX_VECTOR = 64
#: Most entries in ``faults``.
MAX_FAULTS = 256
#: Most entries in ``options`` and task ``params``.
MAX_OPTIONS = 64
#: Longest list value of an option or task parameter.
MAX_LIST = 1_000
#: Longest string value of an option or task parameter.
MAX_STRING = 256
#: Largest ``allowed_planning_time`` [s].
MAX_PLANNING_TIME = 3600.0

# Physical ranges of the numbers in a request. They keep every value far from overflow
# and from rounding (a start position of 1e308 m would swallow a 1 m task; waypoint times
# 1e-300 s apart overflow the velocity), while covering every real mission with margin.

#: Latest time in a request [s]: task times and durations, fault times (one day).
MAX_TIME = 86_400.0
#: Smallest planning time step ``dt`` [s] (10 kHz).
MIN_STEP = 1e-4
#: Smallest spacing of waypoint and sample times [s]; also the shortest blend, ramp,
#: period or move.
MIN_SPACING = 1e-3
#: Largest |position| or offset [m] (a start position in NED, a task offset, a task size):
#: 100 km, deeper than the deepest ocean (:data:`models.ranges.MAX_POSITION`).
MAX_POSITION = _robot_ranges.MAX_POSITION
#: Smallest task size (square half side, circle diameter, line length) [m].
MIN_LENGTH = 1e-6
#: Largest |angle| [rad] of a start attitude or joint angle (two turns).
MAX_ANGLE = 4.0 * math.pi
#: Largest |linear velocity| component [m/s].
MAX_SPEED = 20.0
#: Largest |angular velocity| component or joint rate [rad/s].
MAX_RATE = 20.0
#: Largest |acceleration| component [m/s^2 or rad/s^2] of a checked reference.
MAX_ACCELERATION = 1e4
#: Largest |actuator limit| [N or N m] (:data:`models.ranges.MAX_ACTUATOR_LIMIT`).
MAX_FORCE = _robot_ranges.MAX_ACTUATOR_LIMIT
#: Smallest ``max - min`` of an actuator's limits [N or N m].
MIN_LIMIT_SPAN = _robot_ranges.MIN_LIMIT_SPAN

#: A planning step [s].
Step = Annotated[Float, Field(ge=MIN_STEP, le=MAX_TIME)]
#: A period, duration or move time [s].
Duration = Annotated[Float, Field(ge=MIN_SPACING, le=MAX_TIME)]
#: A time that may be zero [s].
Time = Annotated[Float, Field(ge=0.0, le=MAX_TIME)]
#: A task size [m].
Size = Annotated[Float, Field(ge=MIN_LENGTH, le=MAX_POSITION)]
#: A signed offset [m].
Offset = Annotated[Float, Field(ge=-MAX_POSITION, le=MAX_POSITION)]

#: The ranges of :data:`Step`, :data:`Duration`, :data:`Size` and :data:`Offset`, for
#: field descriptions.
STEP_RANGE = f"[{MIN_STEP:g}, {MAX_TIME:g}] s"
DURATION_RANGE = f"[{MIN_SPACING:g}, {MAX_TIME:g}] s"
SIZE_RANGE = f"[{MIN_LENGTH:g}, {MAX_POSITION:g}] m"
OFFSET_RANGE = f"[{-MAX_POSITION:g}, {MAX_POSITION:g}] m"

_ID_CHARS = r"A-Za-z0-9_.:@+/\-"
_ID_RE = f"[{_ID_CHARS}]{{1,128}}"


def _request_id(value: Any) -> str:
    if not isinstance(value, str) or not re.fullmatch(_ID_RE, value):
        shown = fmt(value) if isinstance(value, str) else type(value).__name__
        raise custom_error(
            f"{HERE} must be a string of 1-128 characters [A-Za-z0-9_.:@+/-], got {shown}"
        )
    return value


RequestId = Annotated[
    str,
    PlainValidator(_request_id),
    WithJsonSchema(
        {
            "type": "string",
            "pattern": full_match(_ID_RE),
            "description": "Request id, echoed in the reply.",
        }
    ),
]


def _actuator(value: Any) -> int | str:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 0 <= value < MAX_VECTOR:
            raise custom_error(f"{HERE} = {value} is out of range [0, {MAX_VECTOR})")
        return value
    if isinstance(value, str) and NAME_RE.fullmatch(value):
        return value
    raise custom_error(
        f"{HERE} must be an actuator index in [0, {MAX_VECTOR}) or an actuator name, "
        f"got {fmt(value)}"
    )


ActuatorRef = Annotated[
    int | str,
    PlainValidator(_actuator),
    WithJsonSchema(
        {
            "oneOf": [
                {"type": "integer", "minimum": 0, "maximum": MAX_VECTOR - 1},
                {"type": "string", "pattern": full_match(NAME_RE.pattern)},
            ],
            "description": "Actuator index (thrusters in robot-file order, then joint "
            "motors) or name.",
        }
    ),
]


def _option_value(value: Any) -> Any:
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        if not math.isfinite(value):
            raise custom_error(f"{HERE} must be finite, got {fmt(value)}")
        return value
    if isinstance(value, str):
        if len(value) > MAX_STRING:
            raise custom_error(
                f"{HERE} is a string of {len(value)} characters; at most {MAX_STRING}"
            )
        return value
    if isinstance(value, list | tuple):
        if len(value) > MAX_LIST:
            raise custom_error(f"{HERE} has {len(value)} items; at most {MAX_LIST} allowed")
        if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in value):
            raise custom_error(f"{HERE} must be a list of numbers")
        if not all(math.isfinite(x) for x in value):
            raise custom_error(f"{HERE} must hold finite numbers")
        return list(value)
    raise custom_error(f"{HERE} must be a number, bool, string, null or list of numbers")


#: An option or task parameter value: a JSON scalar or a flat list of numbers.
OptionValue = Annotated[
    Any,
    PlainValidator(_option_value),
    WithJsonSchema(
        {
            "oneOf": [
                {"type": ["number", "boolean", "null"]},
                {"type": "string", "maxLength": MAX_STRING},
                {"type": "array", "items": {"type": "number"}, "maxItems": MAX_LIST},
            ]
        }
    ),
]

#: Options / task parameters: identifier keys to :data:`OptionValue`.
Params = Annotated[
    dict[Key, OptionValue],
    Field(
        max_length=MAX_OPTIONS,
        json_schema_extra={"propertyNames": {"pattern": full_match(KEY_RE.pattern)}},
    ),
]

"""Requests declared once: plan and check requests, task specs, faults, start states,
method options, as validated models (pydantic v2).

=================  ==============================================================
module             declares
=================  ==============================================================
``plan``           :class:`PlanRequest` (the one request object), faults, re-plans
``check``          :class:`CheckRequest`
``tasks``          :class:`TaskSpec`: named, waypoints, samples
``named_tasks``    each named task's parameters (:data:`NAMED_TASKS`)
``options``        each method's options
``state``          :class:`StartState`, :class:`Reference`
``limits``         actuator limit overrides
``environment``    seabed, obstacles, clearance, current
``arrays``         the compact array form and the array field types
``common``         sizes, ranges and small field types
``schema_ids``     the schema id of every body
=================  ==============================================================

The service (:mod:`service.wire`), the batch runner (:mod:`planner.batch`) and
``planner.plan`` all validate with these models; the JSON Schema files the service ships
are generated from them (``python -m service.schemas``). Decoding refuses, before any
robot is loaded or solver built: unknown keys, wrong types (``true`` is not a number,
``"10"`` is not a number), NaN/Infinity, sizes past the limits and numbers outside the
physical ranges of :mod:`planner.requests.common`, names that are not plain names (never
paths); errors are
:class:`~models.errors.InvalidRequestError` naming the request path (``task.samples.t``).
"""

from planner.requests.arrays import ARRAY_DEFS, decode_array, encode_array, matrix, vector
from planner.requests.check import CheckRequest
from planner.requests.common import (
    MAX_FAULTS,
    MAX_LIST,
    MAX_OPTIONS,
    MAX_PLANNING_TIME,
    MAX_SAMPLES,
    MAX_VECTOR,
    MAX_WAYPOINTS,
)
from planner.requests.environment import Environment, Obstacle, Seabed
from planner.requests.limits import ActuatorLimits
from planner.requests.named_tasks import NAMED_TASKS, NamedTaskParams
from planner.requests.options import (
    ClosedFormOptions,
    NLPMethodOptions,
    PseudoinverseOptions,
    UDMPClosedFormOptions,
)
from planner.requests.plan import Fault, PlanRequest, Replan
from planner.requests.schema_ids import CHECK_REQUEST, PLAN_REQUEST
from planner.requests.state import Reference, StartState
from planner.requests.tasks import Samples, TaskSpec, Waypoints

__all__ = [
    "ARRAY_DEFS",
    "CHECK_REQUEST",
    "MAX_FAULTS",
    "MAX_LIST",
    "MAX_OPTIONS",
    "MAX_PLANNING_TIME",
    "MAX_SAMPLES",
    "MAX_VECTOR",
    "MAX_WAYPOINTS",
    "NAMED_TASKS",
    "PLAN_REQUEST",
    "ActuatorLimits",
    "CheckRequest",
    "ClosedFormOptions",
    "Environment",
    "Fault",
    "NLPMethodOptions",
    "NamedTaskParams",
    "Obstacle",
    "PlanRequest",
    "PseudoinverseOptions",
    "Reference",
    "Replan",
    "Samples",
    "Seabed",
    "StartState",
    "TaskSpec",
    "UDMPClosedFormOptions",
    "Waypoints",
    "decode_array",
    "encode_array",
    "matrix",
    "vector",
]

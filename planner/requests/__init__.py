"""Requests declared once: plan and check requests, task specs, faults, start states,
method options and batch manifests, as validated models (pydantic v2).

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
from planner.requests.options import (
    ClosedFormOptions,
    NLPMethodOptions,
    PseudoinverseOptions,
    UDMPClosedFormOptions,
)
from planner.requests.plan import (
    CHECK_REQUEST,
    PLAN_REQUEST,
    CheckRequest,
    Fault,
    PlanRequest,
    Reference,
    Replan,
    StartState,
)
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
    "PLAN_REQUEST",
    "CheckRequest",
    "ClosedFormOptions",
    "Environment",
    "Fault",
    "NLPMethodOptions",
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

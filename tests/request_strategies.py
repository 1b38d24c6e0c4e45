"""Hypothesis strategies of plan requests, built from the declared request models.

Every number comes from the ranges the models declare (``planner.requests``, the method
options, the named-task parameter models): their bounds, the floats just inside and just
outside them, and extremes that sit far outside any physical range (``1e308``,
``5e-324``, ``-0.0``); the arrays (times, points, states) are drawn the same way from the
constants in :mod:`planner.requests.common`. Most requests are valid, many are at the
edge of validity, some are not; the planning grids are kept small (``dt`` near the task's
horizon over a few intervals) so that planned examples stay cheap.
"""

from __future__ import annotations

import math
import types
import typing
from typing import Annotated, Any, Literal

import annotated_types as at
from hypothesis import strategies as st
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from models.errors import InvalidRequestError
from planner.methods.registry import get_method
from planner.requests import common as C
from planner.requests.named_tasks import NAMED_TASKS

#: Robots the strategies plan for: name -> (n_dof, n_actuators).
ROBOTS = {"paper-uvms": (9, 11), "odin": (6, 8)}
#: Methods planned in the fuzz test (the NLP is fuzzed at decode level only: too slow).
METHODS = ("pseudoinverse", "udmp-closed-form")
#: Most intervals of a planned example (the processor refuses larger grids up front).
MAX_INTERVALS = 12

#: Values far outside every physical range, and awkward ones inside.
EXTREMES = (0.0, -0.0, 5e-324, -5e-324, 1e-300, -1e-300, 1e-12, 1e300, -1e300, 1e308, -1e308)


def _bounds(annotation: Any, metadata: list[Any]) -> tuple[float | None, float | None]:
    lo = hi = None
    for m in metadata:
        if isinstance(m, FieldInfo):
            m_lo, m_hi = _bounds(None, m.metadata)
            lo = m_lo if m_lo is not None else lo
            hi = m_hi if m_hi is not None else hi
        elif isinstance(m, at.Ge | at.Gt):
            lo = float(m.ge if isinstance(m, at.Ge) else m.gt)
        elif isinstance(m, at.Le | at.Lt):
            hi = float(m.le if isinstance(m, at.Le) else m.lt)
    return lo, hi


def numbers(lo: float | None, hi: float | None, typical: float = 1.0) -> st.SearchStrategy:
    """Floats in ``[lo, hi]``, the bounds and their neighbours on both sides, extremes."""
    edges = [typical]
    for b in (lo, hi):
        if b is not None:
            edges += [b, math.nextafter(b, math.inf), math.nextafter(b, -math.inf)]
            edges += [b * (1 + 1e-9) if b else 1e-9, b * (1 - 1e-9) if b else -1e-9]
    inside = st.floats(
        min_value=lo if lo is not None else -1e6,
        max_value=hi if hi is not None else 1e6,
        allow_nan=False,
        allow_infinity=False,
    )
    return st.one_of(
        st.sampled_from(edges), inside, inside, st.sampled_from(EXTREMES), st.integers(-3, 3)
    )


def _integers(lo: float | None, hi: float | None) -> st.SearchStrategy:
    lo_i = int(lo) if lo is not None else -10
    hi_i = int(hi) if hi is not None else 10**6
    return st.one_of(
        st.integers(lo_i, min(hi_i, lo_i + 10)),
        st.sampled_from([lo_i - 1, lo_i, hi_i, hi_i + 1, 10**18, -(10**18)]),
        st.integers(lo_i, hi_i),
    )


def for_annotation(annotation: Any, metadata: list[Any] | None = None) -> st.SearchStrategy:
    """A strategy of JSON values for a declared field type (numbers by their bounds)."""
    metadata = list(metadata or [])
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        base, *extra = typing.get_args(annotation)
        return for_annotation(base, metadata + extra)
    if origin in (typing.Union, types.UnionType):
        return st.one_of([for_annotation(a, metadata) for a in typing.get_args(annotation)])
    if origin is Literal:
        return st.sampled_from(typing.get_args(annotation))
    if origin in (list, tuple):
        item = typing.get_args(annotation)[0]
        low = next((m.min_length for m in metadata if isinstance(m, at.MinLen)), 0)
        high = next((m.max_length for m in metadata if isinstance(m, at.MaxLen)), 3)
        return st.lists(for_annotation(item), min_size=max(0, low - 1), max_size=high + 1)
    if annotation is type(None):
        return st.none()
    if annotation is bool:
        return st.booleans()
    if annotation is int:
        return _integers(*_bounds(annotation, metadata))
    if annotation is float:
        return numbers(*_bounds(annotation, metadata))
    if annotation is str:
        return st.sampled_from(["gcc", "-O1", "x", ""])
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return model_values(annotation)
    return st.one_of(st.none(), numbers(None, None))  # Any: the model's own validator


def model_values(
    model: type[BaseModel], skip: tuple[str, ...] = (), most: int = 4
) -> st.SearchStrategy[dict]:
    """Dicts of some of ``model``'s fields (by alias), each from its declared type."""
    fields = {
        (f.alias or n): for_annotation(f.annotation, f.metadata)
        for n, f in model.model_fields.items()
        if (f.alias or n) not in skip and f.annotation is not typing.Any
    }
    if not fields:
        return st.just({})
    keys = st.lists(st.sampled_from(sorted(fields)), max_size=most, unique=True)
    return keys.flatmap(lambda ks: st.fixed_dictionaries({k: fields[k] for k in ks}))


def _declared(model: type[BaseModel], name: str) -> st.SearchStrategy:
    f = model.model_fields[name]
    return for_annotation(f.annotation, f.metadata)


# ----------------------------------------------------------------------------- tasks


@st.composite
def named_task(draw: Any) -> dict:
    """``{"name", "params"}``: declared parameters, and mostly a ``dt`` of few intervals."""
    name = draw(st.sampled_from(sorted(NAMED_TASKS)))
    model = NAMED_TASKS[name]
    params = draw(model_values(model, skip=("dt",)))
    for key in ("period", "duration", "segment_time"):  # short horizons, mostly
        if key in model.model_fields and key not in params and draw(st.booleans()):
            params[key] = draw(st.sampled_from([0.5, 1.0, 2.0]))
    if name == "odin-depth-sway-surge" and "hover_time" not in params:
        params["hover_time"] = draw(st.sampled_from([0.0, 0.5]))
    try:
        horizon = model.parse(params, "task.params").horizon()
    except InvalidRequestError:  # an invalid set of parameters: any dt
        horizon = None
    if horizon is not None and draw(st.integers(0, 3)):
        params["dt"] = horizon / draw(st.integers(2, MAX_INTERVALS))
    else:
        params["dt"] = draw(_declared(model, "dt"))
    return {"name": name, "params": params}


def rarely(typical: st.SearchStrategy, rare: st.SearchStrategy, odds: int = 8) -> st.SearchStrategy:
    """``rare`` once in ``odds`` draws, else ``typical``."""
    return st.integers(1, odds).flatmap(lambda i: rare if i == 1 else typical)


def _steps() -> st.SearchStrategy[float]:
    edges = [C.MIN_SPACING, math.nextafter(C.MIN_SPACING, 0.0), 1e-300, 5e-324, 0.0, C.MAX_TIME]
    return rarely(st.floats(0.1, 2.0), st.sampled_from(edges))


def _coordinates() -> st.SearchStrategy[float]:
    edges = [C.MAX_POSITION, -C.MAX_POSITION, 1e300, -1e308, 5e-324]
    return rarely(st.floats(-2.0, 2.0), st.sampled_from(edges), odds=24)


@st.composite
def path_task(draw: Any) -> dict:
    """``{"waypoints": ...}`` or ``{"samples": ...}`` with times and points at the edges."""
    kind = draw(st.sampled_from(["waypoints", "samples"]))
    k = draw(st.integers(2, 5))
    t = [draw(st.sampled_from([0.0, 0.0, 0.0, 5e-324, 1e-13]))]
    for _ in range(k - 1):
        t.append(t[-1] + draw(_steps()))
    p = [[draw(_coordinates()) for _ in range(3)] for _ in range(k)]
    body: dict[str, Any] = {"t": t, "p": p}
    if draw(st.integers(0, 3)):
        body["dt"] = max(t[-1], 1e-3) / draw(st.integers(2, MAX_INTERVALS))
    elif draw(st.booleans()):
        body["dt"] = draw(numbers(C.MIN_STEP, C.MAX_TIME, 0.1))
    if kind == "waypoints" and draw(st.booleans()):
        body["blend_time"] = draw(numbers(C.MIN_SPACING, C.MAX_TIME, 0.1))
    if kind == "samples" and draw(st.booleans()):
        body["boundary"] = draw(st.sampled_from(["natural", "rest"]))
    return {kind: body}


# -------------------------------------------------------------------------- requests


def _state(n: int, limits: tuple[float, float, float]) -> st.SearchStrategy[list[float]]:
    """A state vector: mostly near zero, some entries at or past their ranges."""
    linear, angular, _ = limits

    def entry(i: int) -> st.SearchStrategy[float]:
        limit = linear if i < 3 else angular
        edges = [limit, -limit, math.nextafter(limit, math.inf), 1e308, 1e20]
        return rarely(st.one_of(st.just(0.0), st.floats(-0.2, 0.2)), st.sampled_from(edges), 16)

    sizes = st.sampled_from([n, n, n, n - 1, n + 1])
    return sizes.flatmap(lambda m: st.tuples(*[entry(i) for i in range(m)]).map(list))


@st.composite
def plan_request(draw: Any) -> dict:
    """A ``uvms-planner/plan-request/1`` body (a JSON-able dict)."""
    robot = draw(st.sampled_from(sorted(ROBOTS)))
    n_dof, n_act = ROBOTS[robot]
    method = draw(st.sampled_from(METHODS))
    req: dict[str, Any] = {
        "schema": "uvms-planner/plan-request/1",
        "robot": robot,
        "task": draw(st.one_of(named_task(), path_task())),
        "method": method,
    }
    if draw(st.integers(0, 3)) == 0:
        state: dict[str, Any] = {"q": draw(_state(n_dof, (C.MAX_POSITION, C.MAX_ANGLE, 0)))}
        if draw(st.booleans()):
            state["w"] = draw(_state(n_dof, (C.MAX_SPEED, C.MAX_RATE, 0)))
        req["start_state"] = state
    if draw(st.integers(0, 3)) == 0:
        actuator = st.one_of(st.integers(0, n_act), st.sampled_from([63, "T1", "J1", "nope"]))
        time = numbers(0.0, C.MAX_TIME, 0.5)
        req["faults"] = draw(
            st.lists(st.fixed_dictionaries({"actuator": actuator, "time": time}), max_size=3)
        )
    if draw(st.integers(0, 4)) == 0:
        bound = rarely(st.floats(-500.0, 500.0), numbers(-C.MAX_FORCE, C.MAX_FORCE, 100.0), 16)
        pairs = st.lists(st.tuples(bound, bound).map(sorted), min_size=n_act, max_size=n_act)
        req["actuator_limits"] = draw(pairs)
    if draw(st.booleans()):
        options_type = get_method(method).options_type
        req["options"] = draw(model_values(options_type, most=5))
    if draw(st.booleans()):
        req["allowed_planning_time"] = draw(numbers(1e-3, 2.0, 2.0))
    return req

"""Task specs: :func:`load_task` turns a name or a spec dict into a :class:`Task`.

Every check of a spec dict lives here: its keys, the kind of task, the named tasks'
parameters (types and ranges), and the fields of waypoint and sample specs. The builders
(:mod:`planner.tasks.named`, :mod:`planner.tasks.user`) receive values in range. Errors
are :class:`~models.errors.InvalidRequestError` (``UnknownNameError`` for a task name)
whose ``field`` is the path in the request, e.g. ``"task.waypoints.t[3]"``,
``"task.params.harmonics"``.

Spec forms
----------
``"square"``, ``{"name": "square", "params": {...}}``
    a named task (``list_tasks()``), parameters overriding ``task_parameters(name)``.
``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": tb, "dt": dt}}``
    timed waypoints, straight segments with parabolic blends.
``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "natural"|"rest", "dt": dt}}``
    timed samples, a C2 cubic spline.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from models.errors import UnknownNameError
from planner.tasks import named
from planner.tasks.blends import blend_durations
from planner.tasks.checks import (
    bad,
    finite,
    int_in,
    numeric_array,
    positive,
    valid_points,
    valid_times,
)
from planner.tasks.task import Task
from planner.tasks.user import check_boundary, sample_task, waypoint_task

__all__ = ["load_task"]

_MAX_HARMONICS = 1000
_PARAMS = "task.params"


def _check_keys(spec: Mapping, allowed: tuple[str, ...], field: str) -> None:
    for key in spec:
        if key not in allowed:
            where = f"{field}.{key}" if field else str(key)
            raise bad(f"unknown key {key!r} in {field or 'spec'}; allowed: {list(allowed)}", where)


# ---------------------------------------------------------------------------- named tasks


def _ramp_time(value: Any, period: float, base: float, field: str) -> float:
    """0 for no ramp; ``period / 4`` for True; else seconds in (0, base]."""
    if value is False or value is None:
        return 0.0
    if value is True:
        return min(0.25 * period, base)
    return positive(value, field, allow_zero=True, upper=base)


def _square(params: dict) -> Task:
    f = _PARAMS
    k = positive(params["k"], f"{f}.k")
    P = positive(params["period"], f"{f}.period")
    p1 = int_in(params["harmonics"], f"{f}.harmonics", 1, _MAX_HARMONICS)
    cycles = int_in(params["cycles"], f"{f}.cycles", 1, 1000)
    ramp = _ramp_time(params["ramp"], P, cycles * P, f"{f}.ramp")
    dt = positive(params["dt"], f"{f}.dt", upper=cycles * P)
    return named.square(
        k=k, period=P, harmonics=p1, cycles=cycles, ramp_time=ramp, dt=dt, params=params
    )


def _circle(params: dict) -> Task:
    f = _PARAMS
    diameter = positive(params["diameter"], f"{f}.diameter")
    P = positive(params["period"], f"{f}.period")
    cycles = int_in(params["cycles"], f"{f}.cycles", 1, 1000)
    ramp = _ramp_time(params["ramp"], P, cycles * P, f"{f}.ramp")
    dt = positive(params["dt"], f"{f}.dt", upper=cycles * P)
    return named.circle(
        diameter=diameter, period=P, cycles=cycles, ramp_time=ramp, dt=dt, params=params
    )


def _line(params: dict) -> Task:
    f = _PARAMS
    length = positive(params["length"], f"{f}.length")
    T = positive(params["duration"], f"{f}.duration")
    frac = positive(params["accel_fraction"], f"{f}.accel_fraction", upper=0.5)
    dt = positive(params["dt"], f"{f}.dt", upper=T)
    direction = numeric_array(params["direction"], f"{f}.direction")
    if direction.shape != (3,) or not np.all(np.isfinite(direction)):
        raise bad(
            f"{f}.direction must be a finite [x, y, z] vector, got {params['direction']!r}",
            f"{f}.direction",
        )
    if float(np.linalg.norm(direction)) < 1e-12:
        raise bad(f"{f}.direction = {params['direction']!r} must be non-zero", f"{f}.direction")
    params = {**params, "direction": [float(x) for x in direction]}
    return named.line(
        length=length, duration=T, direction=direction, accel_fraction=frac, dt=dt, params=params
    )


def _odin(params: dict) -> Task:
    f = _PARAMS
    depth = finite(params["depth"], f"{f}.depth")
    sway = finite(params["sway"], f"{f}.sway")
    surge = finite(params["surge"], f"{f}.surge")
    Ts = positive(params["segment_time"], f"{f}.segment_time")
    Th = positive(params["hover_time"], f"{f}.hover_time", allow_zero=True)
    frac = positive(params["accel_fraction"], f"{f}.accel_fraction", upper=0.5)
    dt = positive(params["dt"], f"{f}.dt", upper=3 * Ts + Th)
    return named.odin(
        depth=depth,
        sway=sway,
        surge=surge,
        segment_time=Ts,
        hover_time=Th,
        accel_fraction=frac,
        dt=dt,
        params=params,
    )


_NAMED: dict[str, Callable[[dict], Task]] = {
    "square": _square,
    "circle": _circle,
    "line": _line,
    "odin-depth-sway-surge": _odin,
}


def _named_task(spec: Mapping, params: dict) -> Task:
    _check_keys(spec, ("name", "params"), "task")
    name = spec["name"]
    if not isinstance(name, str) or name not in _NAMED:
        raise UnknownNameError(
            f"unknown task {name!r}; valid names: {list(_NAMED)}", field="task.name"
        )
    given = spec.get("params", {})
    if given is None:
        given = {}
    if not isinstance(given, Mapping):
        raise bad(f"task.params must be an object, got {type(given).__name__}", _PARAMS)
    merged = named.task_parameters(name)
    for key, value in {**given, **params}.items():
        if key not in merged:
            raise bad(
                f"unknown parameter {key!r} for task {name!r}; allowed: {list(merged)}",
                f"{_PARAMS}.{key}",
            )
        merged[key] = copy.deepcopy(value)
    return _NAMED[name](merged)


# ----------------------------------------------------------------------------- user tasks


def _user_fields(spec: Any, field: str, optional: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    """Checked ``(t, p)`` of a waypoint or sample spec (keys ``t``, ``p`` and ``optional``)."""
    if not isinstance(spec, Mapping):
        raise bad(f"{field} must be an object with keys t, p ({', '.join(optional)})", field)
    _check_keys(spec, ("t", "p", *optional), field)
    for key in ("t", "p"):
        if key not in spec:
            raise bad(f"{field}.{key} is missing", f"{field}.{key}")
    t = valid_times(spec["t"], f"{field}.t")
    return t, valid_points(spec["p"], f"{field}.p", t.shape[0])


def _user_dt(spec: Mapping, duration: float, field: str) -> float | None:
    if "dt" in spec:
        return positive(spec["dt"], f"{field}.dt", upper=duration)
    return None


def _waypoint_task(spec: Any) -> Task:
    fw = "task.waypoints"
    t, p = _user_fields(spec, fw, ("blend_time", "dt"))
    tb = spec.get("blend_time")
    blend_durations(tb, t, fw)
    return waypoint_task(t, p, tb, _user_dt(spec, float(t[-1]), fw))


def _samples_task(spec: Any) -> Task:
    fs = "task.samples"
    t, p = _user_fields(spec, fs, ("boundary", "dt"))
    boundary = spec.get("boundary", "natural")
    check_boundary(boundary, fs)
    return sample_task(t, p, boundary, _user_dt(spec, float(t[-1]), fs))


# ------------------------------------------------------------------------------ load_task


def load_task(name_or_spec: str | Mapping | Task, **params: Any) -> Task:
    """Build a :class:`Task` from a name, a spec dict, or return a Task unchanged.

    Parameters
    ----------
    name_or_spec
        * a task name (``list_tasks()``), e.g. ``"square"``;
        * ``{"name": "square", "params": {"harmonics": 10, "ramp": True}}``;
        * ``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": tb, "dt": dt}}``;
        * ``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "natural", "dt": dt}}``;
        * a :class:`Task` (returned as is; no ``params`` allowed).
    **params
        Parameters of a named task, overriding the spec's ``params`` (see
        ``task_parameters`` for the defaults).

    Raises
    ------
    UnknownNameError
        Unknown task name (``field="task.name"``; the message lists the valid names).
    InvalidRequestError
        Bad spec or parameter; ``field`` names it, e.g. ``"task.waypoints.t[3]"``,
        ``"task.params.harmonics"``.
    """
    if isinstance(name_or_spec, Task):
        if params:
            raise bad("parameters cannot be given with a Task object", _PARAMS)
        return name_or_spec
    if isinstance(name_or_spec, str):
        spec: Mapping = {"name": name_or_spec}
    elif isinstance(name_or_spec, Mapping):
        spec = name_or_spec
    else:
        raise bad(
            f"task must be a name, a spec object or a Task, got {type(name_or_spec).__name__}",
            "task",
        )
    kinds = [k for k in ("name", "waypoints", "samples") if k in spec]
    if len(kinds) != 1:
        raise bad(
            "task spec must have exactly one of 'name', 'waypoints', 'samples'; "
            f"got {sorted(spec)}",
            "task",
        )
    kind = kinds[0]
    if kind == "name":
        return _named_task(spec, params)
    if params:
        raise bad(f"parameters apply to named tasks only, not to {kind!r} tasks", _PARAMS)
    _check_keys(spec, (kind,), "task")
    if kind == "waypoints":
        return _waypoint_task(spec["waypoints"])
    return _samples_task(spec["samples"])

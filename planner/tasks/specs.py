"""Task specs: :func:`load_task` turns a name or a spec dict into a :class:`Task`.

A spec is validated by the declared models of :mod:`planner.requests.tasks` (the same
ones the service and batch manifests use): :class:`~planner.requests.TaskSpec` for its
form and, when it is decoded, the named task's parameter model (``NAMED_TASKS``) for
``params``; a decoded spec is not validated again here. What depends on
several values at once and on the task's own arithmetic (blends that fit their segments,
``dt`` within the duration) is checked here. The builders (:mod:`planner.tasks.named`,
:mod:`planner.tasks.user`) receive values in range. Errors are
:class:`~models.errors.InvalidRequestError` (``UnknownNameError`` for a task name) whose
``field`` is the path in the request, e.g. ``"task.waypoints.t[3]"``,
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

from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.requests.named_tasks import (
    NAMED_TASKS,
    CircleParams,
    LineParams,
    NamedTaskParams,
    OdinParams,
    SquareParams,
)
from planner.requests.tasks import Samples, TaskSpec, Waypoints
from planner.tasks import named
from planner.tasks.blends import blend_durations
from planner.tasks.checks import bad, positive
from planner.tasks.task import Task
from planner.tasks.user import sample_task, waypoint_task

__all__ = ["load_task"]

_PARAMS = "task.params"


# ---------------------------------------------------------------------------- named tasks


def _square(p: SquareParams) -> Task:
    return named.square(
        k=p.k,
        period=p.period,
        harmonics=p.harmonics,
        cycles=p.cycles,
        ramp_time=p.ramp_time(),
        dt=p.dt,
        params=p.model_dump(),
    )


def _circle(p: CircleParams) -> Task:
    return named.circle(
        diameter=p.diameter,
        period=p.period,
        cycles=p.cycles,
        ramp_time=p.ramp_time(),
        dt=p.dt,
        params=p.model_dump(),
    )


def _line(p: LineParams) -> Task:
    return named.line(
        length=p.length,
        duration=p.duration,
        direction=np.array(p.direction, dtype=float),
        accel_fraction=p.accel_fraction,
        dt=p.dt,
        params=p.model_dump(),
    )


def _odin(p: OdinParams) -> Task:
    return named.odin(
        depth=p.depth,
        sway=p.sway,
        surge=p.surge,
        segment_time=p.segment_time,
        hover_time=p.hover_time,
        accel_fraction=p.accel_fraction,
        dt=p.dt,
        params=p.model_dump(),
    )


_BUILDERS = {
    "square": _square,
    "circle": _circle,
    "line": _line,
    "odin-depth-sway-surge": _odin,
}


def _named_task(spec: TaskSpec, extra: Mapping[str, Any]) -> Task:
    """The named task of ``spec`` (its parameters validated when the spec was), with the
    ``extra`` parameters of a Python call over them."""
    params: NamedTaskParams = spec.named_params()
    if extra:
        given = params.model_dump(exclude_unset=True)
        params = NAMED_TASKS[spec.name].parse({**given, **extra}, _PARAMS)
    return _BUILDERS[spec.name](params)


# ----------------------------------------------------------------------------- user tasks


def _user_dt(dt: float | None, duration: float, field: str) -> float | None:
    return None if dt is None else positive(dt, f"{field}.dt", upper=duration)


def _waypoint_task(w: Waypoints) -> Task:
    fw = "task.waypoints"
    blend_durations(w.blend_time, w.t, fw)
    return waypoint_task(w.t, w.p, w.blend_time, _user_dt(w.dt, float(w.t[-1]), fw))


def _samples_task(s: Samples) -> Task:
    fs = "task.samples"
    return sample_task(s.t, s.p, s.boundary, _user_dt(s.dt, float(s.t[-1]), fs))


# ------------------------------------------------------------------------------ load_task


def load_task(name_or_spec: str | Mapping | TaskSpec | Task, **params: Any) -> Task:
    """Build a :class:`Task` from a name, a spec dict, or return a Task unchanged.

    Parameters
    ----------
    name_or_spec
        * a task name (``list_tasks()``), e.g. ``"square"``;
        * ``{"name": "square", "params": {"harmonics": 10, "ramp": True}}``;
        * ``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": tb, "dt": dt}}``;
        * ``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "natural", "dt": dt}}``;
        * a :class:`~planner.requests.TaskSpec` (a decoded request's ``task``);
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
        name_or_spec = {"name": name_or_spec}
    if not isinstance(name_or_spec, Mapping | TaskSpec):
        raise bad(
            f"task must be a name, a spec object or a Task, got {type(name_or_spec).__name__}",
            "task",
        )
    spec = TaskSpec.parse(name_or_spec, "task")
    if spec.name is not None:
        return _named_task(spec, params)
    if params:
        raise bad(f"parameters apply to named tasks only, not to {spec.kind!r} tasks", _PARAMS)
    if spec.waypoints is not None:
        return _waypoint_task(spec.waypoints)
    return _samples_task(spec.samples)

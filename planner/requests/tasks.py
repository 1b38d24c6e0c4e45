"""Task specs: a named task with parameters, waypoints, or samples (:class:`TaskSpec`).

A task spec is one of

* ``"square"`` or ``{"name": "square", "params": {"ramp": true}}`` (see ``uvms-plan tasks``;
  the parameters of each named task: :mod:`planner.requests.named_tasks`);
* ``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": 1.0, "dt": 0.05}}``:
  straight segments through the points with parabolic blends;
* ``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "rest", "dt": 0.05}}``:
  a cubic spline through sampled positions.

``t`` [s] strictly increasing, ``p`` [m] end-effector offsets from its start (NED),
``dt`` [s] the suggested planning step, ``blend_time`` [s].

Decoding validates everything a spec holds: the name (one of
:data:`~planner.requests.named_tasks.NAMED_TASKS`), its parameters (then a typed model,
``spec.params``), the times and points. Ranges (:mod:`planner.requests.common`): times
within ``[0, MAX_TIME]`` (one day) and at least ``MIN_SPACING`` (1 ms) apart, ``dt`` at
least ``MIN_STEP`` (0.1 ms), positions at most ``MAX_POSITION`` (100 km); each field's
description states its range.
"""

from __future__ import annotations

import hashlib
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    Field,
    ValidationInfo,
    field_serializer,
    field_validator,
    model_validator,
)

from models.declared import (
    HERE,
    NAME_RE,
    Declared,
    Float,
    Name,
    custom_error,
    fmt,
    full_match,
    unknown_key,
    validate_nested,
)
from models.json_codec import canonical

from .arrays import matrix, vector
from .common import (
    DURATION_RANGE,
    MAX_POSITION,
    MAX_SAMPLES,
    MAX_TIME,
    MAX_WAYPOINTS,
    MIN_SPACING,
    MIN_STEP,
    OFFSET_RANGE,
    STEP_RANGE,
    Params,
)
from .named_tasks import NAMED_TASKS, NamedTaskParams

__all__ = ["Samples", "TaskSpec", "Waypoints"]

_KINDS = ("name", "waypoints", "samples")


def _times(t: np.ndarray) -> np.ndarray:
    """Task times: starting at 0 (to 1e-12 s, then set to 0), strictly increasing, at
    least ``MIN_SPACING`` apart."""
    if abs(t[0]) > 1e-12:
        raise custom_error(f"{HERE}.t[0] = {fmt(t[0])} s; a task starts at t = 0 s", ".t[0]")
    t[0] = 0.0
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        i = int(np.nonzero(steps <= 0.0)[0][0]) + 1
        raise custom_error(
            f"{HERE}.t[{i}] = {fmt(t[i])} s is not after t[{i - 1}] = {fmt(t[i - 1])} s; "
            "times must increase strictly",
            f".t[{i}]",
        )
    if np.any(steps < MIN_SPACING):
        i = int(np.nonzero(steps < MIN_SPACING)[0][0]) + 1
        raise custom_error(
            f"{HERE}.t[{i}] - t[{i - 1}] = {fmt(float(steps[i - 1]))} s is out of range; times "
            f"must be at least {fmt(MIN_SPACING)} s apart",
            f".t[{i}]",
        )
    return t


class _Path(Declared):
    """Times and points of a user path (shared by waypoints and samples)."""

    t: Any
    p: Any
    dt: Annotated[
        Float,
        Field(
            ge=MIN_STEP,
            le=MAX_TIME,
            description=f"Suggested planning step [s], {STEP_RANGE} and at most the duration.",
        ),
    ] = None

    @model_validator(mode="after")
    def _shapes(self) -> _Path:
        _times(self.t)
        if self.p.shape[0] != self.t.size:
            raise custom_error(
                f"{HERE}.p has {self.p.shape[0]} rows but {HERE}.t has {self.t.size}", ".p"
            )
        far = np.flatnonzero(np.abs(self.p - self.p[0]).max(axis=1) > MAX_POSITION)
        if far.size:
            i = int(far[0])
            raise custom_error(
                f"{HERE}.p[{i}] is {fmt(float(np.abs(self.p[i] - self.p[0]).max()))} m from "
                f"p[0]; the path must stay within {fmt(MAX_POSITION)} m of its start",
                f".p[{i}]",
            )
        return self


_T_BOUNDS = ((MAX_TIME, "s"),)
_P_BOUNDS = ((MAX_POSITION, "m"),)
_T_RANGE = f"from 0, at least {MIN_SPACING:g} s apart, at most {MAX_TIME:g} s"
_P_RANGE = f"each coordinate within {OFFSET_RANGE}, also from p[0]"


def _path_fields(max_rows: int, what: str) -> tuple[Any, Any]:
    """Field types of the times and points of a path of at most ``max_rows`` rows."""
    times = vector(
        max_rows,
        min_rows=2,
        description=f"{what} times [s], increasing: {_T_RANGE}.",
        bounds=_T_BOUNDS,
    )
    points = matrix(
        max_rows, cols=3, description=f"{what}s [m], NED offsets, {_P_RANGE}.", bounds=_P_BOUNDS
    )
    return times, points


WaypointTimes, WaypointPoints = _path_fields(MAX_WAYPOINTS, "Waypoint")
SampleTimes, SamplePoints = _path_fields(MAX_SAMPLES, "Sample")


class Waypoints(_Path):
    """Straight segments through ``p`` at times ``t`` with parabolic blends."""

    t: WaypointTimes
    p: WaypointPoints
    blend_time: (
        Annotated[
            Float,
            Field(
                ge=MIN_SPACING,
                le=MAX_TIME,
                description=f"Parabolic blend time [s], {DURATION_RANGE}; the blends must fit "
                "their segments (default a quarter of the shortest segment).",
            ),
        ]
        | None
    ) = None


class Samples(_Path):
    """A cubic spline through the sampled positions ``p`` at times ``t``."""

    t: SampleTimes
    p: SamplePoints
    boundary: Literal["natural", "rest"] = "natural"


class TaskSpec(Declared):
    """Exactly one of ``name`` (with optional ``params``), ``waypoints``, ``samples``."""

    # ``params``: decoded into the named task's model (NamedTaskParams); on the wire
    # the keys given. Optional but not nullable: absent keys default to None (defaults
    # are not validated)
    name: Name = Field(None, json_schema_extra={"enum": list(NAMED_TASKS)})
    params: Params = None
    waypoints: Waypoints = None
    samples: Samples = None

    @field_validator("name")
    @classmethod
    def _known_name(cls, value: str) -> str:
        if value not in NAMED_TASKS:
            raise custom_error(
                f"unknown task {value!r}; valid names: {list(NAMED_TASKS)}", kind="unknown_name"
            )
        return value

    @field_validator("params")
    @classmethod
    def _typed_params(cls, value: dict[str, Any], info: ValidationInfo) -> NamedTaskParams:
        """The parameters as the named task's model (an invalid name is reported for
        ``name``, and these are left alone)."""
        name = info.data.get("name")
        return value if name is None else validate_nested(NAMED_TASKS[name], value)

    @field_serializer("params")
    def _given_params(self, params: NamedTaskParams | None) -> dict[str, Any] | None:
        return None if params is None else params.model_dump(mode="json", exclude_unset=True)

    @model_validator(mode="before")
    @classmethod
    def _one_kind(cls, data: Any) -> Any:
        if isinstance(data, str):
            data = {"name": data}
        if not isinstance(data, dict):
            return data
        kinds = [k for k in _KINDS if k in data]
        if len(kinds) != 1:
            raise custom_error(f"{HERE} must have exactly one of 'name', 'waypoints', 'samples'")
        if kinds[0] != "name" and "params" in data:
            raise custom_error(unknown_key(f"{HERE}.params", [kinds[0]]), sub=".params")
        return data

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: Any) -> dict[str, Any]:
        obj = handler.resolve_ref_schema(handler(core_schema))
        obj["oneOf"] = [
            {"required": ["name"]},
            {"required": ["waypoints"], "not": {"required": ["params"]}},
            {"required": ["samples"], "not": {"required": ["params"]}},
        ]
        name = {"type": "string", "pattern": full_match(NAME_RE.pattern), "enum": list(NAMED_TASKS)}
        return {"oneOf": [{**name, "description": "A named task."}, obj]}

    @property
    def kind(self) -> str:
        """``"name"``, ``"waypoints"`` or ``"samples"``."""
        return next(k for k in _KINDS if getattr(self, k) is not None)

    @property
    def label(self) -> str:
        """Short description for logs: the task's name, or ``waypoints[K]``."""
        if self.name is not None:
            return self.name
        body = self.waypoints if self.waypoints is not None else self.samples
        return f"{self.kind}[{body.t.size}]"

    def named_params(self) -> NamedTaskParams:
        """The named task's parameters (its defaults when none were given)."""
        return self.params if self.params is not None else NAMED_TASKS[self.name]()

    def fingerprint(self) -> str:
        """The identity of the task this spec describes (equal specs, equal
        fingerprints): a named task's name and every parameter (defaults included), or
        a digest of a user path's values."""
        if self.name is not None:
            return canonical([self.name, self.named_params().model_dump(mode="json")])
        body = self.waypoints if self.waypoints is not None else self.samples
        digest = hashlib.sha256()
        for key, value in sorted(body.model_dump(exclude_none=True).items()):
            digest.update(key.encode())
            raw = np.asarray(value).tobytes() if key in ("t", "p") else repr(value).encode()
            digest.update(raw)
        return f"{self.kind}:{digest.hexdigest()[:32]}"

    def to_spec(self) -> str | dict[str, Any]:
        """The plain spec (name string, or a dict with numpy arrays)."""
        if self.name is not None:
            return self.model_dump(exclude_none=True) if self.params is not None else self.name
        body = self.waypoints if self.waypoints is not None else self.samples
        return {self.kind: body.model_dump(exclude_none=True)}

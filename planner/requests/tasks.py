"""Task specs: a named task with parameters, waypoints, or samples.

A task spec is one of

* ``"square"`` or ``{"name": "square", "params": {"ramp": true}}`` (see ``uvms-plan tasks``);
* ``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": 1.0, "dt": 0.05}}``:
  straight segments through the points with parabolic blends;
* ``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "rest", "dt": 0.05}}``:
  a cubic spline through sampled positions.

``t`` [s] strictly increasing, ``p`` [m] end-effector offsets from its start (NED),
``dt`` [s] the suggested planning step, ``blend_time`` [s].

Ranges (:mod:`planner.requests.common`): times within ``[0, MAX_TIME]`` (one day) and at
least ``MIN_SPACING`` (1 ms) apart, ``dt`` at least ``MIN_STEP`` (0.1 ms), positions and
sizes at most ``MAX_POSITION`` (100 km); each field's description states its range.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from models.declared import (
    HERE,
    NAME_RE,
    Declared,
    Float,
    Int,
    Name,
    custom_error,
    fmt,
    full_match,
)

from .arrays import matrix, vector
from .common import (
    MAX_POSITION,
    MAX_SAMPLES,
    MAX_TIME,
    MAX_WAYPOINTS,
    MIN_LENGTH,
    MIN_SPACING,
    MIN_STEP,
    Params,
)

__all__ = [
    "NAMED_TASKS",
    "CircleParams",
    "LineParams",
    "NamedTaskParams",
    "OdinParams",
    "Samples",
    "SquareParams",
    "TaskSpec",
    "Waypoints",
]

_KINDS = ("name", "waypoints", "samples")
_MAX_HARMONICS = 1000
_MAX_CYCLES = 1000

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

_STEP = f"[{MIN_STEP:g}, {MAX_TIME:g}] s"
_DURATION = f"[{MIN_SPACING:g}, {MAX_TIME:g}] s"
_SIZE = f"[{MIN_LENGTH:g}, {MAX_POSITION:g}] m"
_OFFSET = f"[{-MAX_POSITION:g}, {MAX_POSITION:g}] m"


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
            description=f"Suggested planning step [s], {_STEP} and at most the duration.",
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
_P_RANGE = f"each coordinate within {_OFFSET}, also from p[0]"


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
                description=f"Parabolic blend time [s], {_DURATION}; the blends must fit "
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

    # optional but not nullable: absent keys default to None (defaults are not validated)
    name: Name = None
    params: Params = None
    waypoints: Waypoints = None
    samples: Samples = None

    @model_validator(mode="before")
    @classmethod
    def _one_kind(cls, data: Any) -> Any:
        if isinstance(data, str):
            return {"name": data}
        if not isinstance(data, dict):
            return data
        kinds = [k for k in _KINDS if k in data]
        if len(kinds) != 1:
            raise custom_error(f"{HERE} must have exactly one of 'name', 'waypoints', 'samples'")
        if kinds[0] != "name" and "params" in data:
            raise custom_error(
                f"unknown key 'params' in {HERE}; allowed: [{kinds[0]!r}]", sub=".params"
            )
        return data

    @classmethod
    def __get_pydantic_json_schema__(cls, core_schema: Any, handler: Any) -> dict[str, Any]:
        obj = handler.resolve_ref_schema(handler(core_schema))
        obj["oneOf"] = [
            {"required": ["name"]},
            {"required": ["waypoints"], "not": {"required": ["params"]}},
            {"required": ["samples"], "not": {"required": ["params"]}},
        ]
        name = {"type": "string", "pattern": full_match(NAME_RE.pattern)}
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

    def to_spec(self) -> str | dict[str, Any]:
        """The plain spec (name string, or a dict with numpy arrays) for ``load_task``."""
        if self.name is not None:
            return {"name": self.name, "params": dict(self.params)} if self.params else self.name
        body = self.waypoints if self.waypoints is not None else self.samples
        return {self.kind: body.model_dump(exclude_none=True)}


# ---------------------------------------------------------------------- named tasks


class NamedTaskParams(Declared):
    """Parameters of a named task (``task.params``); the defaults are the paper's."""

    where: ClassVar[str] = "task.params"
    description: ClassVar[str] = ""

    dt: Step = Field(
        0.05, description=f"Suggested planning step [s], {_STEP} and at most the horizon."
    )

    def horizon(self) -> float:
        """The task's length before any ramp [s] (the upper bound of ``dt``)."""
        raise NotImplementedError

    @model_validator(mode="after")
    def _dt_fits(self) -> NamedTaskParams:
        dt, horizon = self.dt, self.horizon()
        if horizon > MAX_TIME:
            raise custom_error(
                f"{HERE}: the task lasts {fmt(horizon)} s; at most {fmt(MAX_TIME)} s allowed"
            )
        if dt > horizon:
            raise custom_error(
                f"{HERE}.dt = {fmt(dt)} is out of range; allowed (0, {fmt(horizon)}] s", ".dt"
            )
        return self


class _Periodic(NamedTaskParams):
    period: Duration
    cycles: Annotated[
        Int,
        Field(ge=1, le=_MAX_CYCLES, description="Number of periods (cycles * period <= 1 day)."),
    ] = 1
    ramp: bool | Time | None = Field(
        False,
        description=f"false, true (a quarter period), or the ramp time [s]: 0 or "
        f"[{MIN_SPACING:g} s, the horizon].",
    )

    def horizon(self) -> float:
        return self.cycles * self.period

    def ramp_time(self) -> float:
        """0 for no ramp; ``period / 4`` (at most the horizon) for true; else seconds."""
        if self.ramp is False or self.ramp is None:
            return 0.0
        if self.ramp is True:
            return min(0.25 * self.period, self.horizon())
        return float(self.ramp)

    @model_validator(mode="after")
    def _ramp_fits(self) -> _Periodic:
        if not isinstance(self.ramp, bool) and self.ramp is not None:
            if 0.0 < self.ramp < MIN_SPACING or self.ramp > self.horizon():
                raise custom_error(
                    f"{HERE}.ramp = {fmt(self.ramp)} is out of range; allowed 0 or "
                    f"[{fmt(MIN_SPACING)}, {fmt(self.horizon())}] s",
                    ".ramp",
                )
        return self


class SquareParams(_Periodic):
    """2k x 2k square in the horizontal plane, period 2L = 10 s, 0.8 m/s (paper eqs.
    18-19), Fourier series truncated at p1 = 30."""

    description: ClassVar[str] = (
        "2k x 2k square in the horizontal plane, period 2L = 10 s, 0.8 m/s "
        "(paper eqs. 18-19), Fourier series truncated at p1 = 30"
    )

    k: Size = Field(1.0, description=f"Half the side [m], {_SIZE}.")
    period: Duration = Field(10.0, description=f"Period 2L [s], {_DURATION}.")
    harmonics: Annotated[Int, Field(ge=1, le=_MAX_HARMONICS)] = 30


class CircleParams(_Periodic):
    """Circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)."""

    description: ClassVar[str] = (
        "circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)"
    )

    diameter: Size = Field(2.65, description=f"[m], {_SIZE}")
    period: Duration = Field(20.0, description=f"[s], {_DURATION}")


#: Share of a move spent accelerating (and as much decelerating).
AccelFraction = Annotated[
    Float,
    Field(ge=1e-3, le=0.5, description="Share of each move spent accelerating, [0.001, 0.5]."),
]
#: Largest |component| of a line direction (any length; it is normalised).
_MAX_DIRECTION = 1e6
#: Shortest line direction accepted.
_MIN_DIRECTION = 1e-6


class LineParams(NamedTaskParams):
    """10 m straight line in 15 s, trapezoidal velocity with smooth ramps (section 6.2)."""

    description: ClassVar[str] = (
        "10 m straight line in 15 s, trapezoidal velocity with smooth ramps (paper section 6.2)"
    )

    length: Size = Field(10.0, description=f"[m], {_SIZE}")
    duration: Duration = Field(15.0, description=f"[s], {_DURATION}")
    direction: Annotated[
        list[Annotated[Float, Field(ge=-_MAX_DIRECTION, le=_MAX_DIRECTION)]],
        Field(min_length=3, max_length=3),
    ] = Field(
        default_factory=lambda: [1.0, 0.0, 0.0],
        description=f"NED direction (any length from {_MIN_DIRECTION:g}; components within "
        f"+-{_MAX_DIRECTION:g}).",
    )
    accel_fraction: AccelFraction = 0.2

    def horizon(self) -> float:
        return self.duration

    @model_validator(mode="after")
    def _direction(self) -> LineParams:
        if float(np.linalg.norm(self.direction)) < _MIN_DIRECTION:
            raise custom_error(
                f"{HERE}.direction = {[fmt(x) for x in self.direction]} is too short; its "
                f"length must be at least {fmt(_MIN_DIRECTION)}",
                ".direction",
            )
        return self


class OdinParams(NamedTaskParams):
    """2 m down, 2 m in y, 2 m in x (120 s each), hover 40 s (paper section 4.3)."""

    description: ClassVar[str] = (
        "2 m down in 120 s, 2 m in y in 120 s, 2 m in x in 120 s, "
        "hover 40 s, trapezoidal velocity (paper section 4.3)"
    )

    depth: Offset = Field(2.0, description=f"[m] along +z, {_OFFSET}")
    sway: Offset = Field(2.0, description=f"[m] along +y, {_OFFSET}")
    surge: Offset = Field(2.0, description=f"[m] along +x, {_OFFSET}")
    segment_time: Duration = Field(120.0, description=f"[s] per move, {_DURATION}")
    hover_time: Time = Field(40.0, description=f"[s], 0 or [{MIN_SPACING:g}, {MAX_TIME:g}]")
    accel_fraction: AccelFraction = 0.2
    dt: Step = Field(
        0.5, description=f"Suggested planning step [s], {_STEP} and at most the horizon."
    )

    def horizon(self) -> float:
        return 3 * self.segment_time + self.hover_time

    @model_validator(mode="after")
    def _hover(self) -> OdinParams:
        if 0.0 < self.hover_time < MIN_SPACING:
            raise custom_error(
                f"{HERE}.hover_time = {fmt(self.hover_time)} is out of range; allowed 0 or "
                f"[{fmt(MIN_SPACING)}, {fmt(MAX_TIME)}] s",
                ".hover_time",
            )
        return self


#: The named tasks: name -> the declared model of their parameters (in listing order).
NAMED_TASKS: dict[str, type[NamedTaskParams]] = {
    "square": SquareParams,
    "circle": CircleParams,
    "line": LineParams,
    "odin-depth-sway-surge": OdinParams,
}

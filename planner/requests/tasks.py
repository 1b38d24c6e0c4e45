"""Task specs: a named task with parameters, waypoints, or samples.

A task spec is one of

* ``"square"`` or ``{"name": "square", "params": {"ramp": true}}`` (see ``uvms-plan tasks``);
* ``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": 1.0, "dt": 0.05}}``:
  straight segments through the points with parabolic blends;
* ``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "rest", "dt": 0.05}}``:
  a cubic spline through sampled positions.

``t`` [s] strictly increasing, ``p`` [m] end-effector offsets from its start (NED),
``dt`` [s] the suggested planning step, ``blend_time`` [s].
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from models.declared import HERE, NAME_RE, Declared, Float, Int, Name, custom_error, fmt

from .arrays import matrix, vector
from .common import MAX_SAMPLES, MAX_WAYPOINTS, Params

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

Positive = Annotated[Float, Field(gt=0.0)]
NonNegative = Annotated[Float, Field(ge=0.0)]


def _times(t: np.ndarray) -> np.ndarray:
    """Task times: starting at 0 (to 1e-12 s, then set to 0) and strictly increasing."""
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
    return t


class _Path(Declared):
    """Times and points of a user path (shared by waypoints and samples)."""

    t: Any
    p: Any
    dt: Annotated[Float, Field(gt=0.0, description="Suggested planning step [s].")] = None

    @model_validator(mode="after")
    def _shapes(self) -> _Path:
        _times(self.t)
        if self.p.shape[0] != self.t.size:
            raise custom_error(
                f"{HERE}.p has {self.p.shape[0]} rows but {HERE}.t has {self.t.size}", ".p"
            )
        return self


WaypointTimes = vector(MAX_WAYPOINTS, min_rows=2, description="Waypoint times [s], increasing.")
WaypointPoints = matrix(MAX_WAYPOINTS, cols=3, description="Waypoints [m], NED offsets.")
SampleTimes = vector(MAX_SAMPLES, min_rows=2, description="Sample times [s], increasing.")
SamplePoints = matrix(MAX_SAMPLES, cols=3, description="Samples [m], NED offsets.")


class Waypoints(_Path):
    """Straight segments through ``p`` at times ``t`` with parabolic blends."""

    t: WaypointTimes
    p: WaypointPoints
    blend_time: Annotated[Float, Field(ge=0.0, description="Parabolic blend time [s].")] | None = (
        None
    )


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
        name = {"type": "string", "pattern": "^" + NAME_RE.pattern + "$"}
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

    dt: Positive = Field(0.05, description="Suggested planning step [s].")

    def horizon(self) -> float:
        """The task's length before any ramp [s] (the upper bound of ``dt``)."""
        raise NotImplementedError

    @model_validator(mode="after")
    def _dt_fits(self) -> NamedTaskParams:
        dt, horizon = self.dt, self.horizon()
        if dt > horizon:
            raise custom_error(
                f"{HERE}.dt = {fmt(dt)} is out of range; allowed (0, {fmt(horizon)}] s", ".dt"
            )
        return self


class _Periodic(NamedTaskParams):
    period: Positive
    cycles: Annotated[Int, Field(ge=1, le=_MAX_CYCLES)] = 1
    ramp: bool | NonNegative | None = Field(
        False, description="false, true (a quarter period), or the ramp time [s]."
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
            if self.ramp > self.horizon():
                raise custom_error(
                    f"{HERE}.ramp = {fmt(self.ramp)} is out of range; allowed "
                    f"[0, {fmt(self.horizon())}] s",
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

    k: Positive = Field(1.0, description="Half the side [m].")
    period: Positive = Field(10.0, description="Period 2L [s].")
    harmonics: Annotated[Int, Field(ge=1, le=_MAX_HARMONICS)] = 30


class CircleParams(_Periodic):
    """Circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)."""

    description: ClassVar[str] = (
        "circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)"
    )

    diameter: Positive = Field(2.65, description="[m]")
    period: Positive = Field(20.0, description="[s]")


AccelFraction = Annotated[Float, Field(gt=0.0, le=0.5)]


class LineParams(NamedTaskParams):
    """10 m straight line in 15 s, trapezoidal velocity with smooth ramps (section 6.2)."""

    description: ClassVar[str] = (
        "10 m straight line in 15 s, trapezoidal velocity with smooth ramps (paper section 6.2)"
    )

    length: Positive = Field(10.0, description="[m]")
    duration: Positive = Field(15.0, description="[s]")
    direction: Annotated[list[Float], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [1.0, 0.0, 0.0], description="NED direction (any length)."
    )
    accel_fraction: AccelFraction = 0.2

    def horizon(self) -> float:
        return self.duration

    @model_validator(mode="after")
    def _direction(self) -> LineParams:
        if float(np.linalg.norm(self.direction)) < 1e-12:
            raise custom_error(
                f"{HERE}.direction = {self.direction} must be non-zero", ".direction"
            )
        return self


class OdinParams(NamedTaskParams):
    """2 m down, 2 m in y, 2 m in x (120 s each), hover 40 s (paper section 4.3)."""

    description: ClassVar[str] = (
        "2 m down in 120 s, 2 m in y in 120 s, 2 m in x in 120 s, "
        "hover 40 s, trapezoidal velocity (paper section 4.3)"
    )

    depth: Float = Field(2.0, description="[m] along +z")
    sway: Float = Field(2.0, description="[m] along +y")
    surge: Float = Field(2.0, description="[m] along +x")
    segment_time: Positive = Field(120.0, description="[s] per move")
    hover_time: NonNegative = Field(40.0, description="[s]")
    accel_fraction: AccelFraction = 0.2
    dt: Positive = Field(0.5, description="Suggested planning step [s].")

    def horizon(self) -> float:
        return 3 * self.segment_time + self.hover_time


#: The named tasks: name -> the declared model of their parameters (in listing order).
NAMED_TASKS: dict[str, type[NamedTaskParams]] = {
    "square": SquareParams,
    "circle": CircleParams,
    "line": LineParams,
    "odin-depth-sway-surge": OdinParams,
}

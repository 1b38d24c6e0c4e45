"""The parameters of each named task (``task.params``), declared: :data:`NAMED_TASKS`.

A named task's ``params`` are validated by its model when the request is decoded (the
service, batch manifests and ``planner.plan`` alike); unknown parameters are errors
naming ``task.params.<key>``. The defaults are the paper's. Ranges
(:mod:`planner.requests.common`): times within ``[0, MAX_TIME]`` (one day) and periods
at least ``MIN_SPACING`` (1 ms), ``dt`` at least ``MIN_STEP`` (0.1 ms), sizes and offsets
at most ``MAX_POSITION`` (100 km); each field's description states its range.

A new named task is a model here (its entry in :data:`NAMED_TASKS`) and its builder in
:mod:`planner.tasks.named`.
"""

from __future__ import annotations

from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field, model_validator

from models.declared import HERE, Declared, Float, Int, custom_error, fmt

from .common import (
    DURATION_RANGE,
    MAX_TIME,
    MIN_SPACING,
    OFFSET_RANGE,
    SIZE_RANGE,
    STEP_RANGE,
    Duration,
    Offset,
    Size,
    Step,
    Time,
)

__all__ = [
    "NAMED_TASKS",
    "CircleParams",
    "LineParams",
    "NamedTaskParams",
    "OdinParams",
    "SquareParams",
]

_MAX_HARMONICS = 1000
_MAX_CYCLES = 1000


class NamedTaskParams(Declared):
    """Parameters of a named task (``task.params``); the defaults are the paper's."""

    where: ClassVar[str] = "task.params"
    description: ClassVar[str] = ""

    dt: Step = Field(
        0.05, description=f"Suggested planning step [s], {STEP_RANGE} and at most the horizon."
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

    k: Size = Field(1.0, description=f"Half the side [m], {SIZE_RANGE}.")
    period: Duration = Field(10.0, description=f"Period 2L [s], {DURATION_RANGE}.")
    harmonics: Annotated[Int, Field(ge=1, le=_MAX_HARMONICS)] = 30


class CircleParams(_Periodic):
    """Circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)."""

    description: ClassVar[str] = (
        "circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)"
    )

    diameter: Size = Field(2.65, description=f"[m], {SIZE_RANGE}")
    period: Duration = Field(20.0, description=f"[s], {DURATION_RANGE}")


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

    length: Size = Field(10.0, description=f"[m], {SIZE_RANGE}")
    duration: Duration = Field(15.0, description=f"[s], {DURATION_RANGE}")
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

    depth: Offset = Field(2.0, description=f"[m] along +z, {OFFSET_RANGE}")
    sway: Offset = Field(2.0, description=f"[m] along +y, {OFFSET_RANGE}")
    surge: Offset = Field(2.0, description=f"[m] along +x, {OFFSET_RANGE}")
    segment_time: Duration = Field(120.0, description=f"[s] per move, {DURATION_RANGE}")
    hover_time: Time = Field(40.0, description=f"[s], 0 or [{MIN_SPACING:g}, {MAX_TIME:g}]")
    accel_fraction: AccelFraction = 0.2
    dt: Step = Field(
        0.5, description=f"Suggested planning step [s], {STEP_RANGE} and at most the horizon."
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

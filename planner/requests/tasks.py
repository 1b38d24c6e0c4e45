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

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from models.declared import HERE, NAME_RE, Declared, Float, Name, custom_error

from .arrays import matrix, vector
from .common import MAX_SAMPLES, MAX_WAYPOINTS, Params

__all__ = ["Samples", "TaskSpec", "Waypoints"]

_KINDS = ("name", "waypoints", "samples")


def _times(t: np.ndarray) -> np.ndarray:
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.nonzero(steps <= 0.0)[0][0])
        raise custom_error(f"{HERE}.t must be strictly increasing (t[{k + 1}] <= t[{k}])", ".t")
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

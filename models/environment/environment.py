"""The environment of a request: a seabed, obstacles, the clearance to keep, a current.

``{"seabed": {"depth": 8.0}, "obstacles": [{"sphere": {"center": [3, 0, 5], "radius":
0.3}}], "clearance": 0.1, "current": [0.0, 0.3, 0.0]}``; all positions NED [m] (x north,
y east, z down), the same frame as the task and the start state.

* ``seabed``: ``{"depth": d}`` (the horizontal plane ``z = d``; bodies stay above it,
  ``z <= d``) or ``{"point": [x, y, z], "normal": [nx, ny, nz]}`` (``normal`` points into
  the seabed, e.g. ``[0, 0, 1]`` for a flat one; bodies stay on the side
  ``normal . (x - point) <= 0``).
* ``obstacles``: each ``{kind: parameters}`` for one shape of the catalogue
  (:mod:`models.environment.shapes`): spheres ``{"center", "radius"}``, capsules ``{"a",
  "b", "radius"}`` (the segment a-b inflated by the radius), boxes ``{"center",
  "half_extents", "yaw"}`` (yaw [rad] about NED z), cylinders ``{"point", "axis",
  "radius", "length"}`` (finite from ``point`` along ``axis``, or infinite without
  ``length``: a pile, a riser).
* ``clearance`` [m]: what the hull and every link keep from the seabed, the obstacles,
  the hull (links) and each other (non-adjacent links); default 0.05 m.
* ``current`` [m/s]: the water's velocity, NED (``[0, 0.3, 0]``: 0.3 m/s towards east),
  constant over the plan and uniform (irrotational), each component and the speed at
  most 5 m/s; default none (still water). Every method plans in it (hydrodynamic forces
  at the velocity relative to the water, :mod:`models.currents`), and a current the
  healthy thrusters cannot hold the robot against is refused before planning. A current
  of ``[0, 0, 0]`` is still water: the plan is the same, bit for bit.

The vehicle's hull and every link are checked (:mod:`models.geometry`); ``udmp-nlp``
keeps them clear as constraints, the closed forms report what they hit.
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import ConfigDict, Field, create_model, model_validator

from models.currents import MAX_CURRENT_SPEED
from models.declared import HERE, Declared, Float, custom_error
from models.environment.shapes import SHAPES, ObstacleShape
from models.environment.shapes.base import Direction, Position

__all__ = [
    "DEFAULT_CLEARANCE",
    "MAX_OBSTACLES",
    "Environment",
    "Obstacle",
    "Seabed",
]

#: Clearance [m] kept when an environment gives none.
DEFAULT_CLEARANCE = 0.05
#: Most obstacles of each kind in one request.
MAX_OBSTACLES = {kind: shape.max_count for kind, shape in SHAPES.items()}

#: A component of the current [m/s].
CurrentComponent = Annotated[Float, Field(ge=-MAX_CURRENT_SPEED, le=MAX_CURRENT_SPEED)]


class Seabed(Declared):
    """A plane the bodies stay above: ``depth`` [m], or ``point`` and ``normal``."""

    depth: Annotated[Float, Field(ge=-1.1e4, le=1.1e4, description="z of the plane [m]")] = None
    point: Position = None
    normal: Direction = None

    @model_validator(mode="after")
    def _one_form(self) -> Seabed:
        plane = self.point is not None or self.normal is not None
        if (self.depth is not None) == plane:
            raise custom_error(f"{HERE} must give either depth, or point and normal")
        if plane:
            if self.point is None or self.normal is None:
                raise custom_error(f"{HERE} needs both point and normal")
            if float(np.linalg.norm(self.normal)) < 1e-9:
                raise custom_error(f"{HERE}.normal must be non-zero", ".normal")
        return self

    def plane(self) -> tuple[np.ndarray, float]:
        """``(n, d)`` of the plane ``n . x = d`` (``n`` (3,) the unit normal into the
        seabed, ``d`` [m]): bodies stay on the side ``n . x <= d``."""
        if self.depth is not None:
            return np.array([0.0, 0.0, 1.0]), float(self.depth)
        n = np.asarray(self.normal, dtype=float)
        n = n / np.linalg.norm(n)
        return n, float(n @ np.asarray(self.point, dtype=float))


_KINDS = ", ".join(repr(kind) for kind in SHAPES)


class _OneShape(Declared):
    """What every obstacle is: exactly one shape of the catalogue (its fields are added
    from :data:`~models.environment.shapes.SHAPES` below)."""

    model_config = ConfigDict(json_schema_extra={"minProperties": 1, "maxProperties": 1})

    @model_validator(mode="before")
    @classmethod
    def _one_kind(cls, data: Any) -> Any:
        if isinstance(data, dict) and sum(k in data for k in SHAPES) != 1:
            raise custom_error(f"{HERE} must have exactly one of {_KINDS}")
        return data

    @property
    def kind(self) -> str:
        """The shape's kind (``"sphere"``, ...)."""
        return next(k for k in SHAPES if getattr(self, k) is not None)

    @property
    def shape(self) -> ObstacleShape:
        """The shape (its parameters)."""
        return getattr(self, self.kind)


#: One obstacle on the wire: ``{kind: parameters}`` with one field per catalogue shape.
Obstacle = create_model(
    "Obstacle",
    __base__=_OneShape,
    __doc__=f"Exactly one of {', '.join(f'``{kind}``' for kind in SHAPES)}.",
    __module__=__name__,
    **{kind: (shape, None) for kind, shape in SHAPES.items()},
)


class Environment(Declared):
    """Seabed, obstacles, clearance (NED, metres) and current (NED, m/s) of a request."""

    where: ClassVar[str] = "environment"

    seabed: Seabed = None
    obstacles: Annotated[list[Obstacle], Field(max_length=sum(MAX_OBSTACLES.values()))] = Field(
        default_factory=list
    )
    clearance: Annotated[Float, Field(ge=0.0, le=10.0, description="[m]")] = DEFAULT_CLEARANCE
    current: Annotated[
        list[CurrentComponent],
        Field(
            min_length=3,
            max_length=3,
            description=(
                f"ocean current, NED [m/s] (constant, uniform); speed at most "
                f"{MAX_CURRENT_SPEED:g} m/s"
            ),
        ),
    ] = None

    @model_validator(mode="after")
    def _speed(self) -> Environment:
        if self.current is not None:
            speed = float(np.linalg.norm(self.current))
            if speed > MAX_CURRENT_SPEED:
                raise custom_error(
                    f"{HERE}.current has a speed of {speed:.4g} m/s; at most "
                    f"{MAX_CURRENT_SPEED:g} m/s",
                    ".current",
                )
        return self

    @property
    def current_ned(self) -> np.ndarray | None:
        """The current (3,) NED [m/s], or None in still water (none given, or zero)."""
        if self.current is None or not any(self.current):
            return None
        return np.asarray(self.current, dtype=float)

    @model_validator(mode="after")
    def _counts(self) -> Environment:
        for kind, n in self.counts().items():
            if n > MAX_OBSTACLES[kind]:
                raise custom_error(
                    f"{HERE}.obstacles holds {n} {kind} obstacles; at most {MAX_OBSTACLES[kind]}",
                    ".obstacles",
                )
        return self

    def counts(self) -> dict[str, int]:
        """Obstacles per kind, every kind of the catalogue (in its order)."""
        return {k: sum(o.kind == k for o in self.obstacles) for k in SHAPES}

    def numbered(self) -> list[tuple[str, ObstacleShape]]:
        """``[(label, shape)]`` in the request's order, labelled as the clearances name
        them: ``"sphere 0"``, ``"sphere 1"``, ``"box 0"`` (the ``k``-th of its kind)."""
        seen = dict.fromkeys(SHAPES, 0)
        out = []
        for o in self.obstacles:
            out.append((f"{o.kind} {seen[o.kind]}", o.shape))
            seen[o.kind] += 1
        return out

    def as_dict(self) -> dict[str, Any]:
        """The plain dict (the request's form; what a plan file keeps)."""
        return self.model_dump(exclude_none=True)

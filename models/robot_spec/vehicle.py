"""The vehicle's tables of a robot file: ``[vehicle]``, its ``shape`` and ``collision``."""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, PlainValidator, model_validator

from models import ranges as R
from models.array_fields import array
from models.declared import HERE, Float, custom_error, unknown_key

from .common import Inertia3, Length, Matrix6, Offset, Table, inertia, symmetric

__all__ = ["CollisionSpec", "ShapeSpec", "VehicleSpec"]

_matrix6 = Matrix6.__metadata__[0].func


class ShapeSpec(Table):
    """``[vehicle.shape]``: the hull's ellipsoid, from which mass properties follow."""

    type: Literal["ellipsoid"] = "ellipsoid"
    semi_axes: array(3, lo=R.MIN_LENGTH, hi=R.MAX_LENGTH, unit=" m")
    drag_coefficients: array(3, lo=0.0, hi=R.MAX_COEFFICIENT) = Field(
        default_factory=lambda: np.array([0.2, 0.6, 0.6])
    )


_COLLISION_KEYS = {
    "ellipsoid": {"type", "semi_axes", "center"},
    "box": {"type", "half_extents", "center"},
    "capsule": {"type", "length", "radius", "center"},
}


class CollisionSpec(Table):
    """``[vehicle.collision]``: the hull's collision body (default the shape's ellipsoid)."""

    type: Literal["ellipsoid", "box", "capsule"]
    semi_axes: array(3, lo=R.MIN_LENGTH, hi=R.MAX_LENGTH, unit=" m") = None
    half_extents: array(3, lo=R.MIN_LENGTH, hi=R.MAX_LENGTH, unit=" m") = None
    length: Length = None
    radius: Length = None
    center: Offset = Field(default_factory=lambda: np.zeros(3))

    @model_validator(mode="after")
    def _fields_of_the_type(self) -> CollisionSpec:
        allowed = _COLLISION_KEYS[self.type]
        for key in sorted(self.model_fields_set - allowed):
            raise custom_error(unknown_key(f"{HERE}.{key}", allowed), f".{key}")
        for key in sorted(allowed - {"center"} - self.model_fields_set):
            raise custom_error(
                f"{HERE}.{key}: missing required key {key!r} for a {self.type}", f".{key}"
            )
        return self


def _added_mass(value: Any) -> Any:
    """``"lamb"`` (from the shape, Lamb's k-factors), or a 6x6 matrix or its diagonal."""
    if isinstance(value, str):
        if value != "lamb":
            raise custom_error(f"{HERE} must be a 6x6 matrix, a 6-vector or 'lamb', got {value!r}")
        return value
    return _matrix6(value)


class VehicleSpec(Table):
    """``[vehicle]``: mass properties, hydrodynamics and the hull's shapes."""

    mass: Annotated[Float, Field(gt=0.0, le=R.MAX_MASS, description="[kg]")]
    shape: ShapeSpec = None
    volume: Annotated[Float, Field(ge=0.0, le=R.MAX_VOLUME, description="[m^3]")] = None
    buoyancy: Annotated[Float, Field(ge=0.0, description="[N]")] = None
    center_of_gravity: Offset = Field(default_factory=lambda: np.zeros(3))
    center_of_buoyancy: Offset = Field(default_factory=lambda: np.zeros(3))
    inertia: Inertia3 = None
    added_mass: Annotated[Any, PlainValidator(_added_mass)] = None  # default "lamb" with a shape
    linear_damping: Matrix6 = Field(default_factory=lambda: np.zeros((6, 6)))
    quadratic_damping: array(6, lo=0.0, hi=R.MAX_INERTIA) = None
    collision: CollisionSpec = None

    @model_validator(mode="after")
    def _consistent(self) -> VehicleSpec:
        if self.volume is not None and self.buoyancy is not None:
            raise custom_error(
                f"{HERE}.buoyancy: give either volume [m^3] or buoyancy [N], not both", ".buoyancy"
            )
        if self.volume is None and self.buoyancy is None and self.shape is None:
            raise custom_error(
                f"{HERE}.volume: is required (displaced volume [m^3]) unless a shape is given",
                ".volume",
            )
        if self.inertia is None and self.shape is None:
            raise custom_error(
                f"{HERE}.inertia: is required (3x3 [kg m^2] about the CoG) unless a shape is given",
                ".inertia",
            )
        if self.inertia is not None:
            inertia("inertia", self.inertia)
        if isinstance(self.added_mass, str) and self.shape is None:
            raise custom_error(
                f"{HERE}.added_mass: 'lamb' needs [vehicle.shape] semi_axes", ".added_mass"
            )
        if isinstance(self.added_mass, np.ndarray):
            symmetric("added_mass", self.added_mass)
            if np.min(np.linalg.eigvalsh(self.added_mass)) < -1e-9:
                raise custom_error(
                    f"{HERE}.added_mass must be positive semi-definite (stored positive, e.g. "
                    "[0][0] = -X_udot)",
                    ".added_mass",
                )
        lin = self.linear_damping
        if np.min(np.linalg.eigvalsh(0.5 * (lin + lin.T))) < -1e-9:
            raise custom_error(
                f"{HERE}.linear_damping must be positive semi-definite (dissipative)",
                ".linear_damping",
            )
        return self

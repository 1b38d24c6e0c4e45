"""The robot file, declared: one model per TOML table (:class:`RobotSpec` and its parts).

Every key of a robot file is a field here, with its type and its physical range
(:mod:`models.ranges`); unknown keys are errors, worded as for requests, and so is
every other error: the field path (``joints[1].link.mass``), the value and the allowed
range (:mod:`models.declared`), raised as :class:`~models.errors.RobotDescriptionError`.
What depends on several values (a shape that gives the inertia, a home angle inside
the joint's limits, a symmetric positive definite inertia) is checked by the model that
holds them. :mod:`models.robot_file` builds the :class:`~models.robot.Robot` from a
validated spec (the defaults that need other tables' values, and the checks of the
whole robot: unique names, thruster authority).

Angles are in radians; a key ending in ``_deg`` gives the same angle in degrees
(``home_deg``, ``limits_deg``, ``origin_rpy_deg``, ``attitude_deg``; not both forms).
"""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from models import ranges as R
from models.array_fields import array, short_repr
from models.declared import HERE, Float, Name, custom_error, fmt
from models.thrusters.params import list_presets as thruster_presets

from .arm import JointSpec, LinkSpec
from .common import (
    ActuatorLimits,
    Angles,
    AnglesDeg,
    Direction,
    Offset,
    Table,
    either,
    unit,
    zeros3,
)
from .vehicle import CollisionSpec, ShapeSpec, VehicleSpec

__all__ = [
    "CollisionSpec",
    "EndEffectorSpec",
    "EnvironmentSpec",
    "HomeSpec",
    "JointSpec",
    "LinkSpec",
    "Meta",
    "RobotSpec",
    "ShapeSpec",
    "ThrusterSpec",
    "VehicleSpec",
]


class Meta(Table):
    name: Name
    description: Annotated[str, Field(max_length=1000)] = ""


class EnvironmentSpec(Table):
    water_density: Annotated[
        Float, Field(ge=R.DENSITY_RANGE[0], le=R.DENSITY_RANGE[1], description="[kg/m^3]")
    ] = 1025.0
    gravity: Annotated[
        Float, Field(ge=R.GRAVITY_RANGE[0], le=R.GRAVITY_RANGE[1], description="[m/s^2]")
    ] = 9.81


class ThrusterSpec(Table):
    """``[[thrusters]]``: a thruster, in the body frame."""

    name: Name
    position: Offset
    direction: Direction
    limits: ActuatorLimits
    model: str = "tecnadyne-2010"

    @model_validator(mode="after")
    def _checks(self) -> ThrusterSpec:
        unit(self, "direction")
        if self.model not in thruster_presets():
            raise custom_error(
                f"{HERE}.model must be one of {thruster_presets()}, got {short_repr(self.model)}",
                ".model",
            )
        return self


class EndEffectorSpec(Table):
    """``[end_effector]``: its offset in the last link's frame (default the link's tip)."""

    offset: Offset = None


class HomeSpec(Table):
    """``[home]``: the vehicle's default pose in NED."""

    position: array(3, lo=-R.MAX_POSITION, hi=R.MAX_POSITION, unit=" m") = Field(
        default_factory=zeros3
    )
    attitude: Angles = None
    attitude_deg: AnglesDeg = None

    @model_validator(mode="after")
    def _checks(self) -> HomeSpec:
        either(self, "attitude")
        if abs(self.attitude_rad[1]) >= math.pi / 2 - 1e-3:
            raise custom_error(
                f"{HERE}.attitude: pitch must be inside (-90, 90) deg (Euler singularity)",
                ".attitude",
            )
        return self

    @property
    def attitude_rad(self) -> np.ndarray:
        """Roll, pitch, yaw [rad] (default zeros)."""
        if self.attitude_deg is not None:
            return np.deg2rad(self.attitude_deg)
        return self.attitude if self.attitude is not None else zeros3()


class RobotSpec(Table):
    """A robot file (every table; see ``models/presets/paper-uvms.toml``)."""

    robot: Meta
    environment: EnvironmentSpec = Field(default_factory=EnvironmentSpec)
    vehicle: VehicleSpec
    thrusters: Annotated[list[ThrusterSpec], Field(min_length=1)]
    joints: list[JointSpec] = Field(default_factory=list)
    end_effector: EndEffectorSpec = None
    home: HomeSpec = Field(default_factory=HomeSpec)

    @model_validator(mode="after")
    def _whole(self) -> RobotSpec:
        rho = self.environment.water_density
        top = R.MAX_VOLUME * rho * 9.81
        if self.vehicle.buoyancy is not None and self.vehicle.buoyancy > top:
            raise custom_error(
                f"vehicle.buoyancy = {fmt(self.vehicle.buoyancy)} N is out of range; allowed "
                f"[0, {fmt(top)}] N (a volume of {fmt(R.MAX_VOLUME)} m^3 in this water)",
                "vehicle.buoyancy",
            )
        if self.joints and self.joints[0].origin_xyz is None:
            raise custom_error(
                "joints[0].origin_xyz: is required for the first joint (the arm's mounting "
                "point in the body frame [m])",
                "joints[0].origin_xyz",
            )
        names = [t.name for t in self.thrusters] + [j.name for j in self.joints]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise custom_error(
                f"thrusters/joints: actuator names must be unique, {dup[0]!r} repeats",
                "thrusters/joints",
            )
        for i, j in enumerate(self.joints):
            volume = (
                j.link.volume
                if j.link.volume is not None
                else math.pi * j.link.radius**2 * j.link.length
            )
            if volume > 0 and j.link.mass / volume > 25000:
                raise custom_error(
                    f"joints[{i}].link.mass: density above 25000 kg/m^3 is not physical",
                    f"joints[{i}].link.mass",
                )
        return self

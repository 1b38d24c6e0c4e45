"""The arm's tables of a robot file: ``[[joints]]`` and their ``[joints.link]``."""

from __future__ import annotations

import math
from typing import Annotated

import numpy as np
from pydantic import Field, model_validator

from models import ranges as R
from models.array_fields import limits_pair
from models.declared import HERE, Float, Name, custom_error

from .common import (
    ActuatorLimits,
    Angles,
    AnglesDeg,
    Coefficient,
    Direction,
    Inertia3,
    Length,
    Offset,
    Table,
    either,
    inertia,
    unit,
    zeros3,
)

__all__ = ["JointSpec", "LinkSpec"]


class LinkSpec(Table):
    """``[joints.link]``: the cylinder a joint carries, along its frame's +x axis."""

    length: Length
    radius: Length
    mass: Annotated[Float, Field(gt=0.0, le=R.MAX_LINK_MASS, description="[kg]")]
    center_of_gravity: Offset = None  # default [length / 2, 0, 0]
    center_of_buoyancy: Offset = None  # default [length / 2, 0, 0]
    inertia: Inertia3 = None  # default a solid cylinder's
    volume: Annotated[Float, Field(ge=0.0, le=R.MAX_VOLUME, description="[m^3]")] = None
    normal_drag_coefficient: Coefficient = 1.1
    axial_drag_coefficient: Coefficient = 0.1
    added_mass_coefficient: Coefficient = 1.0

    @model_validator(mode="after")
    def _checks(self) -> LinkSpec:
        if self.inertia is not None:
            inertia("inertia", self.inertia)
        return self

    @property
    def volume_m3(self) -> float:
        """The displaced volume [m^3] (default the cylinder's, ``pi R^2 L``)."""
        if self.volume is not None:
            return float(self.volume)
        return math.pi * self.radius**2 * self.length


_JOINT_ANGLE_DEG = math.degrees(R.MAX_JOINT_ANGLE)
JointAngle = Annotated[
    Float, Field(ge=-R.MAX_JOINT_ANGLE, le=R.MAX_JOINT_ANGLE, description="[rad]")
]
JointAngleDeg = Annotated[
    Float, Field(ge=-_JOINT_ANGLE_DEG, le=_JOINT_ANGLE_DEG, description="[deg]")
]


class JointSpec(Table):
    """``[[joints]]``: a revolute joint (placed in its parent's frame) and its link."""

    name: Name
    origin_xyz: Offset = None  # required for the first joint; default [parent length, 0, 0]
    origin_rpy: Angles = None
    origin_rpy_deg: AnglesDeg = None
    axis: Direction = Field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    limits: limits_pair(R.MAX_JOINT_ANGLE, unit=" rad") = None
    limits_deg: limits_pair(_JOINT_ANGLE_DEG, unit=" deg") = None
    torque_limits: ActuatorLimits
    home: JointAngle = None
    home_deg: JointAngleDeg = None
    link: LinkSpec

    @model_validator(mode="after")
    def _checks(self) -> JointSpec:
        for key in ("origin_rpy", "limits", "home"):
            either(self, key)
        unit(self, "axis")
        lo, hi = self.limits_rad
        if not lo <= self.home_rad <= hi:
            raise custom_error(
                f"{HERE}.home must lie inside the joint limits [{lo:.4g}, {hi:.4g}] rad, got "
                f"{self.home_rad:.4g}",
                ".home",
            )
        return self

    @property
    def rpy_rad(self) -> np.ndarray:
        """``origin_rpy`` [rad] (given in radians or degrees; default zeros)."""
        if self.origin_rpy_deg is not None:
            return np.deg2rad(self.origin_rpy_deg)
        return self.origin_rpy if self.origin_rpy is not None else zeros3()

    @property
    def limits_rad(self) -> np.ndarray:
        """The joint limits [rad] (default +-pi)."""
        if self.limits_deg is not None:
            return np.deg2rad(self.limits_deg)
        return self.limits if self.limits is not None else np.array([-math.pi, math.pi])

    @property
    def home_rad(self) -> float:
        """The home angle [rad] (default 0)."""
        if self.home_deg is not None:
            return math.radians(self.home_deg)
        return 0.0 if self.home is None else float(self.home)

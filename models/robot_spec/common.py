"""What the tables of a robot file share: the table base, field types and checks."""

from __future__ import annotations

import math
from typing import Annotated, ClassVar

import numpy as np
from pydantic import Field

from models import ranges as R
from models.array_fields import array, limits_pair
from models.declared import HERE, Declared, Float, custom_error
from models.errors import RobotDescriptionError

__all__ = [
    "UNIT_TOL",
    "ActuatorLimits",
    "Angles",
    "AnglesDeg",
    "Coefficient",
    "Direction",
    "Inertia3",
    "Length",
    "Matrix6",
    "Offset",
    "Table",
    "either",
    "inertia",
    "symmetric",
    "unit",
    "zeros3",
]

#: How far from 1 the norm of a unit vector may be.
UNIT_TOL = 1e-6


def unit(model: Declared, name: str) -> None:
    """Refuse a vector field of ``model`` whose norm is not 1."""
    norm = float(np.linalg.norm(getattr(model, name)))
    if abs(norm - 1.0) > UNIT_TOL:
        raise custom_error(
            f"{HERE}.{name} must be a unit vector (norm 1), got norm {norm:.6g}", f".{name}"
        )


Length = Annotated[Float, Field(ge=R.MIN_LENGTH, le=R.MAX_LENGTH, description="[m]")]
Coefficient = Annotated[Float, Field(ge=0.0, le=R.MAX_COEFFICIENT)]
Offset = array(3, lo=-R.MAX_LENGTH, hi=R.MAX_LENGTH, unit=" m")
Direction = array(3, lo=-2.0, hi=2.0)
Angles = array(3, lo=-2 * math.pi, hi=2 * math.pi, unit=" rad")
AnglesDeg = array(3, lo=-360.0, hi=360.0, unit=" deg")
ActuatorLimits = limits_pair(R.MAX_ACTUATOR_LIMIT, R.MIN_LIMIT_SPAN, " N or N m")


class Table(Declared):
    """A table of the robot file: errors are :class:`RobotDescriptionError`."""

    root: ClassVar[str] = "the robot file"
    error: ClassVar[type[RobotDescriptionError]] = RobotDescriptionError


def either(model: Declared, key: str) -> None:
    """Refuse ``key`` given both in radians and in degrees (``key_deg``)."""
    if getattr(model, key) is not None and getattr(model, key + "_deg") is not None:
        raise custom_error(
            f"{HERE}.{key}_deg: give either {key!r} (rad) or '{key}_deg', not both", f".{key}_deg"
        )


def symmetric(name: str, m: np.ndarray) -> None:
    if not np.allclose(m, m.T, atol=1e-9):
        raise custom_error(f"{HERE}.{name} must be symmetric", f".{name}")


def inertia(name: str, m: np.ndarray) -> None:
    """A rigid-body inertia: symmetric, positive definite, principal moments a triangle."""
    symmetric(name, m)
    ev = np.linalg.eigvalsh(m)
    if ev[0] <= 0:
        raise custom_error(
            f"{HERE}.{name} must be positive definite, eigenvalues {ev.tolist()}", f".{name}"
        )
    if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
        raise custom_error(
            f"{HERE}.{name} violates the triangle inequality of principal moments {ev.tolist()}",
            f".{name}",
        )


Inertia3 = array(3, 3, lo=-R.MAX_INERTIA, hi=R.MAX_INERTIA, diagonal=True)
Matrix6 = array(6, 6, lo=-R.MAX_INERTIA, hi=R.MAX_INERTIA, diagonal=True)


def zeros3() -> np.ndarray:
    return np.zeros(3)

"""The environment of a request (seabed, obstacles, clearance, current): declared in
:mod:`models.environment`, where the collision geometry that reads it lives, and re-exported
here with the other request models (the wire format is that module's). The obstacle
shapes are the catalogue :data:`models.environment.SHAPES`; the first three's classes keep
their names here for the scripts that import them."""

from __future__ import annotations

from models.environment import (
    DEFAULT_CLEARANCE,
    MAX_OBSTACLES,
    SHAPES,
    Environment,
    Obstacle,
    Position,
    Seabed,
)
from models.environment.shapes.box import BoxObstacle
from models.environment.shapes.capsule import CapsuleObstacle
from models.environment.shapes.sphere import SphereObstacle

__all__ = [
    "DEFAULT_CLEARANCE",
    "MAX_OBSTACLES",
    "SHAPES",
    "BoxObstacle",
    "CapsuleObstacle",
    "Environment",
    "Obstacle",
    "Position",
    "Seabed",
    "SphereObstacle",
]

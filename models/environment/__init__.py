"""The environment a plan is made in, and the catalogue of obstacle shapes.

=================  ====================================================================
module             holds
=================  ====================================================================
``environment``    the declared :class:`Environment` (seabed, obstacles, clearance,
                   current) with :class:`Seabed` and :class:`Obstacle` (one field per
                   catalogue shape): the request's form, validated once
``shapes``         the catalogue :data:`SHAPES` (``{kind: shape class}``), one module a
                   shape (parameters and ranges, encoding, CasADi distances, drawing),
                   one base
``layout``         :class:`EnvironmentLayout`: the environment as the numeric vector a
                   built NLP or collision model reads; :class:`ObstacleSlots`, the slot
                   counts as declared build options
=================  ====================================================================

>>> from models.environment import Environment, EnvironmentLayout
>>> env = Environment.parse({"obstacles": [{"sphere": {"center": [3, 0, 5], "radius": 0.5}}]})
>>> EnvironmentLayout.fitting(env).encode(env).shape
(11,)
>>> from models.environment import SHAPES
>>> SHAPES["sphere"].kind, SHAPES["sphere"].n_params
('sphere', 4)
"""

from models.environment.environment import (
    DEFAULT_CLEARANCE,
    MAX_OBSTACLES,
    Environment,
    Obstacle,
    Seabed,
)
from models.environment.layout import EnvironmentLayout, ObstacleSlots
from models.environment.shapes import SHAPES, ObstacleShape
from models.environment.shapes.base import Body, Position

__all__ = [
    "DEFAULT_CLEARANCE",
    "MAX_OBSTACLES",
    "SHAPES",
    "Body",
    "Environment",
    "EnvironmentLayout",
    "Obstacle",
    "ObstacleShape",
    "ObstacleSlots",
    "Position",
    "Seabed",
]

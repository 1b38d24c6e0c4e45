"""A sphere: ``{"sphere": {"center": [x, y, z], "radius": r}}`` (NED [m]).

Its gap to a body is the body's distance to the centre minus the radius: exact for a link
capsule (the clamped projection on its axis), and the hull's exact point distance in the
reports or its conservative bound in the NLP's rows (:mod:`models.bodies`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from models.environment.shapes.base import Body, ObstacleShape, Position, Size
from models.meshes import ellipsoid_mesh

__all__ = ["SphereObstacle"]


class SphereObstacle(ObstacleShape):
    """A sphere of ``radius`` [m] about ``center`` (NED [m])."""

    kind: ClassVar[str] = "sphere"
    order: ClassVar[int] = 0
    max_count: ClassVar[int] = 8
    default_slots: ClassVar[int] = 4
    n_params: ClassVar[int] = 4

    center: Position
    radius: Size

    def encode(self) -> list[float]:
        """``[c (3), R]``."""
        return [*self.center, self.radius]

    @classmethod
    def gaps(cls, p: Any, bodies: Sequence[Body]) -> list[Any]:
        """``d_body(c) - R``."""
        c, R = p[0:3], p[3]
        return [body.distance(c) - R for body in bodies]

    def extent(self) -> tuple[np.ndarray, float]:
        return np.asarray(self.center, dtype=float), float(self.radius)

    def surface(self, lo: np.ndarray, hi: np.ndarray, n: int = 16) -> dict[str, Any]:
        return {"grid": ellipsoid_mesh(self.center, np.eye(3), np.full(3, self.radius), n)}

"""A capsule: ``{"capsule": {"a": [x, y, z], "b": [x, y, z], "radius": r}}`` (NED [m]), the
segment ``a``-``b`` inflated by the radius (a pipe or a tether with rounded ends).

Its gap to a body is the distance between the body and the segment minus the radius, at
the body's samples: along the link's axis against the segment for a link, along the
segment against the hull's point distance for the hull (:mod:`models.bodies`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from models.environment.shapes.base import Body, ObstacleShape, Position, Size
from models.meshes import capsule_mesh

__all__ = ["CapsuleObstacle"]


class CapsuleObstacle(ObstacleShape):
    """The points within ``radius`` [m] of the segment ``a``-``b`` (NED [m])."""

    kind: ClassVar[str] = "capsule"
    order: ClassVar[int] = 1
    max_count: ClassVar[int] = 4
    default_slots: ClassVar[int] = 2
    n_params: ClassVar[int] = 7

    a: Position
    b: Position
    radius: Size

    def encode(self) -> list[float]:
        """``[a (3), b (3), R]``."""
        return [*self.a, *self.b, self.radius]

    @classmethod
    def gaps(cls, p: Any, bodies: Sequence[Body]) -> list[Any]:
        """``d_body(segment a-b) - R``."""
        a, b, R = p[0:3], p[3:6], p[6]
        return [body.segment_distance(a, b) - R for body in bodies]

    def extent(self) -> tuple[np.ndarray, float]:
        a, b = np.asarray(self.a, dtype=float), np.asarray(self.b, dtype=float)
        return 0.5 * (a + b), 0.5 * float(np.linalg.norm(b - a)) + float(self.radius)

    def surface(self, lo: np.ndarray, hi: np.ndarray, n: int = 16) -> dict[str, Any]:
        return {"grid": capsule_mesh(self.a, self.b, self.radius, n)}

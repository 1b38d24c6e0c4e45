"""A box: ``{"box": {"center": [x, y, z], "half_extents": [hx, hy, hz], "yaw": psi}}``
(NED [m]; ``yaw`` [rad] about NED z, default 0): a block, a wall, a frame's footprint.

Its gap to a body is the separating-axis gap along the box's six face normals ``u``, the
body's lowest extent along ``u`` minus the box's highest, combined by a smooth maximum
shifted down by its largest error (:func:`models.distances.softmax_lower`): never above
the true distance, and equal to it (less the shift, ``log(6) / beta``) when a face is the
closest feature of the box. Used as is by the reports too.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, ClassVar

import casadi as ca
import numpy as np
from pydantic import Field

from models.declared import Float
from models.distances import softmax_lower
from models.environment.shapes.base import Body, ObstacleShape, Position, Size
from models.meshes import box_faces, yaw_matrix
from models.spatial import rpy_matrix

__all__ = ["BoxObstacle"]


class BoxObstacle(ObstacleShape):
    """The box ``center + Rz(yaw) diag(half_extents) [-1, 1]^3`` (NED [m], [rad])."""

    kind: ClassVar[str] = "box"
    order: ClassVar[int] = 2
    max_count: ClassVar[int] = 4
    default_slots: ClassVar[int] = 2
    n_params: ClassVar[int] = 7

    center: Position
    half_extents: Annotated[list[Size], Field(min_length=3, max_length=3)]
    yaw: Annotated[Float, Field(ge=-2 * np.pi, le=2 * np.pi, description="[rad]")] = 0.0

    def encode(self) -> list[float]:
        """``[c (3), h (3), yaw]``."""
        return [*self.center, *self.half_extents, float(self.yaw)]

    @classmethod
    def gaps(cls, p: Any, bodies: Sequence[Body]) -> list[Any]:
        """``softmax_lower_u (lowest_body(u) - c . u - h_u)`` over the face normals."""
        c, hh, yaw = p[0:3], p[3:6], p[6]
        Rb = rpy_matrix(0, 0, yaw)
        normals = [sg * Rb[:, i] for i in range(3) for sg in (1, -1)]
        extents = [hh[i] for i in range(3) for _ in (1, -1)]
        out = []
        for body in bodies:
            # gap along u: the body's lowest extent along u minus the box's highest
            gaps = [body.lowest(u) - ca.dot(c, u) - e for u, e in zip(normals, extents)]
            out.append(softmax_lower(gaps))
        return out

    def extent(self) -> tuple[np.ndarray, float]:
        return np.asarray(self.center, dtype=float), float(np.linalg.norm(self.half_extents))

    def surface(self, lo: np.ndarray, hi: np.ndarray, n: int = 16) -> dict[str, Any]:
        return {"faces": box_faces(self.center, yaw_matrix(self.yaw), self.half_extents)}

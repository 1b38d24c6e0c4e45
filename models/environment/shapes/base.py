"""The base of every obstacle shape, and what a shape's distances are computed against.

A shape is a declared model (:class:`~models.declared.Declared`: its parameters with their
ranges, validated on the wire) that also carries, as class-level knowledge of its kind:

* ``kind`` (the key on the wire, ``{"sphere": {...}}``), ``order`` (where its slots sit
  in the environment vector: the existing shapes keep theirs, a new one takes the next),
  ``max_count`` (most of it in one request, and most slots of a build),
  ``default_slots`` and ``n_params`` (numbers per slot after its active flag);
* :meth:`~ObstacleShape.encode`: its numbers in the NLP's parameter vector;
* :meth:`~ObstacleShape.gaps`: its CasADi distances to the robot's bodies, from the
  numbers of one slot (symbols: a new obstacle is new numbers, never a rebuild);
* :meth:`~ObstacleShape.extent` and :meth:`~ObstacleShape.surface`: its drawing.

The robot's bodies (:mod:`models.bodies`) are convex: the hull and one capsule per link.
A shape sees them through :class:`Body`; every gap it returns is a signed distance [m]
(negative: overlap) that never exceeds the true one at the points it checks, so the
NLP's rows ``gap - clearance >= 0`` keep at least the clearance there.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Sequence
from typing import Annotated, Any, ClassVar, Protocol

import numpy as np
from pydantic import Field

from models.declared import Declared, Float
from models.ranges import MAX_POSITION

__all__ = ["Body", "Coordinate", "Direction", "ObstacleShape", "Position", "Size"]

#: A NED coordinate [m]: within 100 km of the origin.
Coordinate = Annotated[Float, Field(ge=-MAX_POSITION, le=MAX_POSITION)]
#: A NED point [m].
Position = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
#: A size [m]: a radius, a half extent.
Size = Annotated[Float, Field(gt=0.0, le=1e3)]
#: A direction (any non-zero length; shapes normalise it).
Direction = Annotated[
    list[Annotated[Float, Field(ge=-1e3, le=1e3)]],
    Field(min_length=3, max_length=3, description="a direction (normalised here)"),
]


class Body(Protocol):
    """One of the robot's convex bodies at a symbolic configuration (CasADi SX, NED [m])."""

    #: Its label in the clearance names: ``"hull"``, ``"J1 link"``.
    name: str
    #: A point inside it (3,): the hull's centre, a link's midpoint.
    center: Any
    #: Radius [m] of a ball about ``center`` that holds it.
    reach: float
    #: Fractions (K,) in ``[0, 1]`` of a segment where it is checked (the model's samples).
    samples: np.ndarray
    #: The reports' exact distances (else the NLP's rows: conservative bounds).
    exact: bool

    def distance(self, X: Any) -> Any:
        """Signed distances (1, K) of the points ``X`` (3, K) to the body (never above
        the true ones)."""
        ...

    def segment_distance(self, a: Any, b: Any) -> Any:
        """Distances (1, K) between the body and the segment ``a``-``b``, at the body's
        samples (each never above the distance between the body and that sample's
        point, or the segment)."""
        ...

    def lowest(self, u: Any) -> Any:
        """``min u . x`` over the body for a unit vector ``u`` (3,) (its support along
        ``-u``, negated)."""
        ...

    def core(self) -> tuple[Any, float, float] | None:
        """``(P (3, K), r, h)`` for a capsule body (a link): samples of its axis, its
        radius (every point of the body is within ``r`` of the axis) and the samples'
        largest spacing [m]; None otherwise."""
        ...


class ObstacleShape(Declared):
    """Base of the obstacle shapes (module docstring); one subclass per file of
    :mod:`models.environment.shapes`, found there by :data:`~models.environment.shapes.SHAPES`.
    """

    kind: ClassVar[str] = ""
    order: ClassVar[int] = 0
    max_count: ClassVar[int] = 0
    default_slots: ClassVar[int] = 0
    n_params: ClassVar[int] = 0

    @abstractmethod
    def encode(self) -> list[float]:
        """The shape's ``n_params`` numbers in its slot of the environment vector (NED
        [m], [rad]; after the slot's active flag)."""

    @classmethod
    @abstractmethod
    def gaps(cls, p: Any, bodies: Sequence[Body]) -> list[Any]:
        """Per body, the signed distances (1, K) [m] between it and the obstacle whose
        numbers are ``p`` (``n_params`` SX symbols): never above the true distance at the
        points checked."""

    @abstractmethod
    def extent(self) -> tuple[np.ndarray, float] | None:
        """``(center (3,), radius)`` [m] of a ball holding the obstacle (what a drawing
        must show), or None when it is unbounded."""

    @abstractmethod
    def surface(self, lo: np.ndarray, hi: np.ndarray, n: int = 16) -> dict[str, Any]:
        """The drawing of the obstacle within the NED box ``lo``-``hi`` [m]: ``{"grid":
        (X, Y, Z)}`` or ``{"faces": (m, 4, 3)}`` (:mod:`models.meshes`), ``{}`` when
        nothing of it is inside (an unbounded shape is cut to the box)."""

"""The environment as one numeric vector: what a built NLP or collision model reads.

``env = [clearance, seabed (active, n (3), d), then for every shape of the catalogue, in
its order, its slots (active, its n_params numbers)]`` (NED, metres, radians). A new
obstacle, or one moved, is new numbers, never a rebuild; unused slots are inactive (their
rows read a large positive value). :class:`ObstacleSlots` declares the slot counts of a
build, one ``<kind>_slots`` field per catalogue shape.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
from pydantic import Field, create_model

from models.declared import DeclaredRoot, Int
from models.environment.environment import Environment
from models.environment.shapes import SHAPES
from models.errors import InvalidRequestError

__all__ = ["EnvironmentLayout", "ObstacleSlots"]

#: Numbers of the vector before the obstacles: the clearance, the seabed's 5.
_HEAD = 6


@dataclass(frozen=True)
class EnvironmentLayout:
    """Where each number of an environment lives in the vector ``env`` (module docstring).

    Attributes
    ----------
    slots : tuple of (kind, count)
        Obstacle slots per catalogue shape, in the catalogue's order (every kind).

    Build one with :meth:`of` (counts by kind), :meth:`default` or :meth:`fitting` (the
    counts of an environment).
    """

    slots: tuple[tuple[str, int], ...]

    @classmethod
    def of(cls, counts: Mapping[str, int] | None = None) -> EnvironmentLayout:
        """Slots ``{kind: count}`` (kinds left out: none).

        Raises
        ------
        ValueError
            A kind that is not in the catalogue, or a negative count.
        """
        counts = dict(counts or {})
        unknown = sorted(set(counts) - set(SHAPES))
        if unknown or any(int(n) < 0 for n in counts.values()):
            raise ValueError(f"slots {counts}: kinds from {list(SHAPES)}, counts >= 0")
        return cls(tuple((kind, int(counts.get(kind, 0))) for kind in SHAPES))

    @classmethod
    def default(cls) -> EnvironmentLayout:
        """Every shape's ``default_slots``."""
        return cls.of({kind: shape.default_slots for kind, shape in SHAPES.items()})

    @classmethod
    def fitting(cls, environment: Environment) -> EnvironmentLayout:
        """Exactly the obstacles of ``environment`` (what the checks and drawings use)."""
        return cls.of(environment.counts())

    @property
    def size(self) -> int:
        """Length of the vector."""
        return _HEAD + sum((1 + SHAPES[k].n_params) * n for k, n in self.slots)

    def offsets(self) -> dict[str, int]:
        """Index of ``"clearance"``, ``"seabed"`` (its active flag) and of every kind's
        first slot."""
        out, o = {"clearance": 0, "seabed": 1}, _HEAD
        for kind, n in self.slots:
            out[kind] = o
            o += (1 + SHAPES[kind].n_params) * n
        return out

    def encode(
        self, environment: Environment | Mapping[str, Any] | None, clearance: float | None = None
    ) -> np.ndarray:
        """The vector of an environment (an :class:`Environment`, or its dict form, which
        is validated here, or None: none), keeping ``clearance`` [m] (default: the
        environment's).

        Raises
        ------
        InvalidRequestError
            An invalid environment dict (naming ``environment.<field>``), or more obstacles
            of a kind than this layout has slots (``environment.obstacles[i]``).
        """
        env = Environment.parse(environment, "environment")
        v = np.zeros(self.size)
        off = self.offsets()
        v[0] = env.clearance if clearance is None else float(clearance)
        if env.seabed is not None:
            n, d = env.seabed.plane()
            v[1:6] = [1.0, *n, d]
        seen = dict.fromkeys(SHAPES, 0)
        slots = dict(self.slots)
        for i, obstacle in enumerate(env.obstacles):
            kind, shape = obstacle.kind, obstacle.shape
            k = seen[kind]
            if k >= slots[kind]:
                raise InvalidRequestError(
                    f"environment.obstacles[{i}]: more than {slots[kind]} {kind} obstacles; "
                    f"this planner holds at most {slots[kind]}",
                    field=f"environment.obstacles[{i}]",
                )
            seen[kind] += 1
            o = off[kind] + (1 + shape.n_params) * k
            v[o : o + 1 + shape.n_params] = [1.0, *shape.encode()]
        return v


def _slot_field(kind: str) -> Any:
    shape = SHAPES[kind]
    return (
        Annotated[
            Int,
            Field(
                ge=0,
                le=shape.max_count,
                description=f"obstacle slots for {kind}s (rows exist for every slot)",
            ),
        ],
        0,
    )


class _SlotCounts(DeclaredRoot):
    """Slot counts as declared fields (added from the catalogue below)."""

    def obstacle_slots(self) -> dict[str, int]:
        """``{kind: slots}`` for every catalogue shape."""
        return {kind: int(getattr(self, f"{kind}_slots")) for kind in SHAPES}

    def environment_layout(self) -> EnvironmentLayout:
        """The :class:`EnvironmentLayout` of these slots."""
        return EnvironmentLayout.of(self.obstacle_slots())


#: Declared build options ``<kind>_slots`` (``sphere_slots``, ...; each in ``[0,
#: max_count]``, default 0), one per catalogue shape: the base of
#: :class:`problems.trajectory.options.NLPOptions`.
ObstacleSlots = create_model(
    "ObstacleSlots",
    __base__=_SlotCounts,
    __doc__="How many obstacles of each shape a build holds (``<kind>_slots``).",
    __module__=__name__,
    **{f"{kind}_slots": _slot_field(kind) for kind in SHAPES},
)

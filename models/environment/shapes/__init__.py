"""The catalogue of obstacle shapes: one module a shape, one :class:`ObstacleShape` base.

Every public module of this package (other than ``base``) is imported, and each
:class:`~models.environment.shapes.base.ObstacleShape` subclass with a ``kind`` it
defines is registered, in the order of its ``order`` (where its slots sit in the
environment vector). The request's ``obstacles`` (the wire format and its JSON Schema),
the environment vector and its NLP rows, the plan checks, the build options' slot counts
and the drawings all read :data:`SHAPES`, so adding a shape is adding one module (with its
test): its class carries its parameters and their ranges, its numbers in the vector, its
CasADi distances and its drawing (:mod:`models.environment.shapes.base`).
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from models.environment.shapes.base import ObstacleShape

__all__ = ["SHAPES", "ObstacleShape"]


def _discover() -> Mapping[str, type[ObstacleShape]]:
    """``{kind: shape class}`` in slot order (read-only)."""
    found: list[type[ObstacleShape]] = []
    for info in pkgutil.iter_modules([str(Path(__file__).parent)]):
        if info.name.startswith("_") or info.name == "base":
            continue
        module = importlib.import_module(f"{__package__}.{info.name}")
        found += [
            obj
            for obj in vars(module).values()
            if isinstance(obj, type)
            and issubclass(obj, ObstacleShape)
            and obj.__module__ == module.__name__
            and obj.kind
        ]
    found.sort(key=lambda cls: cls.order)
    kinds = [cls.kind for cls in found]
    orders = [cls.order for cls in found]
    if len(set(kinds)) != len(kinds) or len(set(orders)) != len(orders):
        raise RuntimeError(f"obstacle shapes share a kind or an order: {kinds}, {orders}")
    return MappingProxyType({cls.kind: cls for cls in found})


#: ``{kind: shape class}``, in the order of their slots in the environment vector.
SHAPES: Mapping[str, type[ObstacleShape]] = _discover()

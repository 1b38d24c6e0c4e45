"""The registry of planning methods: the one list of what ``method`` may name.

Every public module of :mod:`planner.methods` (a name without a leading underscore,
other than ``base``, ``context`` and ``registry``) is imported on first use, and each
:class:`~planner.methods.base.PlanningMethod` subclass with a ``name`` it defines is
registered. The wire schema's ``method`` enum, the CLI's ``--method`` choices, the
service's ``tasks`` reply and ``uvms-plan tasks`` read this registry, so adding a method
is adding one module.

This module imports no method itself (so the request declarations may ask it for the
method names without an import cycle); the discovery happens at the first call.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil
from collections.abc import Iterator, Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

from models.errors import UnknownNameError

__all__ = ["METHODS", "get_method", "method_names"]

_INFRASTRUCTURE = frozenset({"base", "context", "registry"})


@functools.cache
def _discover() -> Mapping[str, Any]:
    """``{name: method instance}``, sorted by name, built once per process (read-only)."""
    from planner.methods.base import PlanningMethod

    found: dict[str, Any] = {}
    for info in pkgutil.iter_modules([str(Path(__file__).parent)]):
        if info.name.startswith("_") or info.name in _INFRASTRUCTURE:
            continue
        module = importlib.import_module(f"{__package__}.{info.name}")
        for obj in vars(module).values():
            if (
                isinstance(obj, type)
                and issubclass(obj, PlanningMethod)
                and obj.__module__ == module.__name__
                and obj.name
            ):
                if obj.name in found:
                    raise RuntimeError(f"two planning methods are named {obj.name!r}")
                found[obj.name] = obj()
    return MappingProxyType(dict(sorted(found.items())))


def method_names() -> tuple[str, ...]:
    """The registered method names, sorted."""
    return tuple(_discover())


def get_method(name: str) -> Any:
    """The :class:`~planner.methods.base.PlanningMethod` registered under ``name``.

    Raises
    ------
    UnknownNameError
        ``field="method"``; the message lists the registered names.
    """
    methods = _discover()
    if name not in methods:
        raise UnknownNameError(
            f"method: unknown method {name!r}; available: {list(methods)}", field="method"
        )
    return methods[name]


class _Descriptions(Mapping[str, str]):
    """Read-only ``{name: one-line description}`` of the registered methods."""

    def __getitem__(self, name: str) -> str:
        return _discover()[name].description

    def __iter__(self) -> Iterator[str]:
        return iter(_discover())

    def __len__(self) -> int:
        return len(_discover())

    def __repr__(self) -> str:
        return repr(dict(self))


#: ``{name: description}`` of every registered method (``planner.METHODS``).
METHODS: Mapping[str, str] = _Descriptions()

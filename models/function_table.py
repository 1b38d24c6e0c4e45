"""A read-only table of named CasADi Functions, some of them built on first use.

:class:`models.Dynamics` keeps its still-water Functions built at once and those that take
an ocean current (``*_in_current``) in a group built the first time one of them is asked
for: most users never need them, and they would add about 40 ms to every build
(paper-uvms, measured). The group is built once per table, under a lock (a dynamics
object is shared by the threads of a service).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator, Mapping

import casadi as ca

__all__ = ["FunctionTable"]


class FunctionTable(Mapping[str, ca.Function]):
    """``{name: casadi.Function}`` with the names of ``lazy`` built by ``build()`` on first
    use (``build`` returns a dict holding at least those names)."""

    def __init__(
        self,
        eager: Mapping[str, ca.Function],
        lazy: tuple[str, ...],
        build: Callable[[], Mapping[str, ca.Function]],
    ) -> None:
        self._eager = dict(eager)
        self._lazy_names = tuple(n for n in lazy if n not in self._eager)
        self._build = build
        self._lazy: Mapping[str, ca.Function] | None = None
        self._lock = threading.Lock()

    def __getitem__(self, name: str) -> ca.Function:
        found = self._eager.get(name)
        if found is not None:
            return found
        if name not in self._lazy_names:
            raise KeyError(name)
        if self._lazy is None:
            with self._lock:
                if self._lazy is None:
                    self._lazy = dict(self._build())
        return self._lazy[name]

    def __iter__(self) -> Iterator[str]:
        yield from self._eager
        yield from self._lazy_names

    def __len__(self) -> int:
        return len(self._eager) + len(self._lazy_names)

    def __contains__(self, name: object) -> bool:
        return name in self._eager or name in self._lazy_names

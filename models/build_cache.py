"""A small thread-safe least-recently-used cache of built objects (:class:`BuildCache`)."""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["BuildCache"]

V = TypeVar("V")


class BuildCache(Generic[V]):
    """The last ``size`` objects built, by key, for every thread of the process.

    :meth:`get` returns the object kept for ``key`` or builds it with ``build()``
    *outside* the lock (a long build does not block other keys; two threads that miss the
    same key at once may both build, and the first one kept is returned to both).
    """

    def __init__(self, size: int) -> None:
        self.size = int(size)
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, build: Callable[[], V]) -> V:
        """The object of ``key``, built on a miss; the least recently used beyond
        ``size`` are dropped."""
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
                return hit
        made = build()
        with self._lock:
            kept = self._items.setdefault(key, made)
            self._items.move_to_end(key)
            while len(self._items) > self.size:
                self._items.popitem(last=False)
        return kept

    def peek(self, key: Hashable) -> V | None:
        """The object kept for ``key`` (marked most recently used), or None; never builds."""
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
            return hit

    def __len__(self) -> int:
        with self._lock:
            return len(self._items)

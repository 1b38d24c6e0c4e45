"""The project's one cache: a small thread-safe least-recently-used store (:class:`BuildCache`).

Every cache of built or received objects (dynamics, collision models, named tasks, the
plans a service keeps for re-plans, the requests a client remembers) is a
:class:`BuildCache`; ``tests/test_structure.py`` keeps it the only one.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

__all__ = ["BuildCache"]

V = TypeVar("V")


class BuildCache(Generic[V]):
    """The last ``size`` objects built or kept, by key, for every thread of the process.

    :meth:`get` returns the object kept for ``key`` or builds it with ``build()``
    *outside* the cache's lock, so a long build does not block other keys; threads that
    miss the same key at once wait for one build (a lock per key being built).
    :meth:`put` keeps a given object. Both drop the least recently used objects until at
    most ``size`` are kept and, with a ``weight`` function, their total weight is at most
    ``max_weight`` (an object heavier than that alone is not kept).

    Parameters
    ----------
    size
        Most objects kept, ``>= 0`` (0 keeps none).
    max_weight
        Most total weight kept (e.g. bytes; default no bound).
    weight
        The weight of an object (default: none counted).
    """

    def __init__(
        self,
        size: int,
        *,
        max_weight: float = math.inf,
        weight: Callable[[V], float] | None = None,
    ) -> None:
        self.size = int(size)
        self.max_weight = float(max_weight)
        self._weight = weight
        self._items: OrderedDict[Hashable, V] = OrderedDict()
        self._total = 0.0
        self._lock = threading.Lock()
        self._building: dict[Hashable, threading.Lock] = {}

    def get(self, key: Hashable, build: Callable[[], V]) -> V:
        """The object of ``key``, built on a miss (one build per key at a time)."""
        hit = self.find(key)
        if hit is not None:
            return hit
        with self._lock:
            key_lock = self._building.setdefault(key, threading.Lock())
        try:
            with key_lock:
                hit = self.find(key)
                if hit is None:
                    hit = build()
                    self.put(key, hit)
        finally:
            with self._lock:
                self._building.pop(key, None)
        return hit

    def find(self, key: Hashable) -> V | None:
        """The object kept for ``key`` (now the most recently used), or None."""
        with self._lock:
            hit = self._items.get(key)
            if hit is not None:
                self._items.move_to_end(key)
            return hit

    def put(self, key: Hashable, value: V) -> None:
        """Keep ``value`` under ``key`` (replacing what was kept there), then drop the least
        recently used objects until both bounds hold."""
        w = self._weigh(value)
        with self._lock:
            old = self._items.pop(key, None)
            if old is not None:
                self._total -= self._weigh(old)
            if self.size <= 0 or w > self.max_weight:
                return
            self._items[key] = value
            self._total += w
            while len(self._items) > self.size or self._total > self.max_weight:
                _, dropped = self._items.popitem(last=False)
                self._total -= self._weigh(dropped)

    def _weigh(self, value: V) -> float:
        return 0.0 if self._weight is None else float(self._weight(value))

    @property
    def weight(self) -> float:
        """Total weight kept."""
        with self._lock:
            return self._total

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

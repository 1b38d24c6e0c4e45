"""The CasADi Functions of one solver-cache key, served at once: compiled when the disk
cache has them, else interpreted while they compile in the background.

:func:`load_stage_functions` is the one way builds get their Functions (the NLP's stage
functions, the closed forms' step functions):

* **on disk** (a complete entry under the key): the shared libraries are loaded;
* **missing**, with a C compiler and ``cache.compile_mode == "background"`` (the
  default): ``make()`` runs now (the symbolic Functions: a tenth of a second for the
  NLP), they are returned as they are, run by CasADi's virtual machine, and a separate
  process compiles them (:mod:`problems.trajectory.background`). When it has published
  the entry, the Functions are swapped for the compiled ones in place and every
  subscriber (each assembled NLP of the key) is told, so the next solve runs compiled;
* missing, with ``compile_mode == "wait"`` or without a compiler: compiled (or serialised
  for the interpreter) and published before returning, as before.

The VM runs the very same expressions: same iterates, same plan (measured: identical
iterations and objective to the last digit at ``N = 200``), at about 2.2 times the CPU
time of a solve (the evaluations go from 7 % of it to about 60 %).
"""

from __future__ import annotations

import threading
import time
import warnings
import weakref
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca

from problems.trajectory.compile import load_functions, store_functions

if TYPE_CHECKING:
    from problems.trajectory.cache import SolverCache

__all__ = ["StageFunctions", "load_stage_functions"]


class StageFunctions:
    """The Functions of one cache key (see the module docstring).

    Attributes
    ----------
    key
        The solver-cache key.
    hit
        ``"disk"`` (compiled code loaded) or ``"miss"`` (made in this process).
    meta
        The entry's metadata (before a background compile: what it will be published
        with, ``files`` empty).
    error
        Why a background compile failed (the Functions then stay interpreted), or None.
    """

    def __init__(
        self, key: str, functions: Mapping[str, ca.Function], compiled: bool, meta: dict, hit: str
    ) -> None:
        self.key = key
        self.hit = hit
        self.meta = dict(meta)
        self.error: str | None = None
        self._functions = dict(functions)
        self._compiled = bool(compiled)
        self._generation = 0
        self._lock = threading.Lock()
        self._done = threading.Event()
        self._subscribers: list[weakref.WeakMethod] = []
        if compiled or not meta.get("pending"):
            self._done.set()

    @property
    def functions(self) -> dict[str, ca.Function]:
        """The Functions by name (one dict, updated in place by the swap)."""
        return self._functions

    @property
    def compiled(self) -> bool:
        """True once the Functions run as compiled code."""
        return self._compiled

    @property
    def pending(self) -> bool:
        """True while a background compile has not finished."""
        return not self._done.is_set()

    def snapshot(self) -> tuple[dict[str, ca.Function], bool, int]:
        """``(functions, compiled, generation)``, consistent with one another."""
        with self._lock:
            return dict(self._functions), self._compiled, self._generation

    def subscribe(self, callback: Callable[[StageFunctions], None], generation: int) -> None:
        """Call the bound method ``callback(self)`` after the swap (held weakly: a
        subscriber that is gone is skipped). If the swap already happened after
        ``generation`` (of :meth:`snapshot`), it is called now."""
        with self._lock:
            self._subscribers.append(weakref.WeakMethod(callback))
            late = self._generation > generation
        if late:
            callback(self)

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for a pending background compile; True when none is pending."""
        return self._done.wait(timeout)

    def swap(self, functions: Mapping[str, ca.Function], meta: Mapping[str, Any]) -> None:
        """Replace the Functions by their compiled versions and tell the subscribers
        (called by the background compile's watcher)."""
        with self._lock:
            self._functions.update(functions)
            self._compiled = True
            self._generation += 1
            self.meta = dict(meta)
            subscribers = [ref() for ref in self._subscribers]
        for callback in subscribers:
            if callback is not None:
                callback(self)
        self._done.set()

    def failed(self, message: str) -> None:
        """A background compile failed: keep the interpreted Functions, warn once."""
        self.error = message
        self._done.set()
        warnings.warn(
            f"{message}; the interpreted (slower) CasADi functions stay in use",
            RuntimeWarning,
            stacklevel=2,
        )

    def __repr__(self) -> str:
        state = "compiled" if self._compiled else ("compiling" if self.pending else "interpreted")
        return f"StageFunctions(key={self.key[:12]!r}, {len(self._functions)} functions, {state})"


def load_stage_functions(
    cache: SolverCache,
    key: str,
    make: Callable[[], list[ca.Function]],
    *,
    compile: bool,
    compiler: str = "gcc",
    flags: tuple[str, ...] = ("-O1",),
    meta: Mapping[str, Any] | None = None,
) -> StageFunctions:
    """The Functions of ``key`` (module docstring): from memory, from disk, or made by
    ``make()`` now (compiled in the background, or before returning).

    Parameters
    ----------
    cache
        Where the entry lives (its ``compile_mode`` says whether to wait for a compile).
    key
        The entry's key (:meth:`SolverCache.make_key`).
    make
        Builds the symbolic Functions (names unique within the entry).
    compile
        Compile them with ``compiler`` and ``flags`` (else they are serialised for the
        interpreter).
    meta
        JSON-able metadata stored with the entry (``compiled``, ``files`` and the
        timings are added).
    """
    with cache.key_lock(key):
        return cache.stages.get(
            key, lambda: _load(cache, key, make, compile, compiler, flags, dict(meta or {}))
        )


def _load(
    cache: SolverCache,
    key: str,
    make: Callable[[], list[ca.Function]],
    compile: bool,
    compiler: str,
    flags: tuple[str, ...],
    meta: dict,
) -> StageFunctions:
    found = cache.entry(key)
    if found is not None:
        folder, stored = found
        return StageFunctions(
            key, _load_files(folder, stored), bool(stored["compiled"]), stored, "disk"
        )
    t0 = time.perf_counter()
    funcs = make()
    meta["symbolic_seconds"] = time.perf_counter() - t0
    meta["instructions"] = {f.name(): f.n_instructions() for f in funcs}
    if compile and cache.compile_mode == "background":
        from problems.trajectory.background import start_background_compile

        meta.update(compiled=False, files={}, pending=True)  # the job publishes compiled
        stage = StageFunctions(key, {f.name(): f for f in funcs}, False, meta, "miss")
        start_background_compile(cache, key, funcs, compiler, flags, meta, stage)
        return stage

    def build(folder: Path) -> dict:
        t1 = time.perf_counter()
        files = store_functions(funcs, folder, compile=compile, compiler=compiler, flags=flags)
        return {
            **meta,
            "compiled": compile,
            "files": files,
            "compile_seconds": time.perf_counter() - t1,
        }

    folder, stored = cache.publish(key, build)
    return StageFunctions(
        key, _load_files(folder, stored), bool(stored["compiled"]), stored, "miss"
    )


def _load_files(folder: Path, meta: Mapping[str, Any]) -> dict[str, ca.Function]:
    return load_functions(folder, meta["files"])

"""Persistent cache of built solvers: in-process objects and on-disk compiled code.

Building a trajectory NLP means generating C code for its stage functions and
compiling it (seconds to tens of seconds); a second process must not pay that again.
A :class:`SolverCache` keeps

* **on disk**, one folder per key under :attr:`SolverCache.directory` (default
  ``~/.cache/uvms-planner``, overridable with the environment variable
  ``UVMS_PLANNER_CACHE``): the compiled shared libraries (or serialised CasADi
  Functions) plus a ``meta.json`` written last. Entries are published atomically (built
  in a temporary folder, then renamed), so concurrent builders never see half an entry;
  if two processes build the same key, the first rename wins and the other's copy is
  discarded.
* **in memory**, :attr:`SolverCache.memory`, a :class:`models.build_cache.BuildCache`
  of ready objects (assembled NLPs with their IPOPT instances), least recently used
  evicted first, and :attr:`SolverCache.stages`, the Functions of each entry
  (:class:`~problems.trajectory.stage_functions.StageFunctions`).

A build that misses the disk compiles **in the background** by default
(``compile_mode = "background"``, or ``$UVMS_PLANNER_COMPILE``): its first solves run the
interpreted Functions while a separate process compiles them, then swap
(:mod:`problems.trajectory.stage_functions`, :mod:`problems.trajectory.background`: one
compile per key across processes sharing the folder, none lost). ``"wait"`` compiles
before the build returns, as before.

The on-disk cache has a size cap: ``max_disk_mb`` (default ``$UVMS_PLANNER_CACHE_MAX_MB``,
else :data:`DEFAULT_MAX_MB` = 512 MiB; an entry of the paper robot is about 0.6 MB). After
each publication the least recently used entries (last found by :meth:`SolverCache.entry`
or published) are deleted until the entries fit, with these guarantees for processes
sharing the folder: the entry just published is kept; an entry used in the last
``eviction_grace`` seconds (default 60) is kept, so a process that has just found an entry
can load it; an evicted entry is first renamed away atomically, so a reader sees a whole
entry or none (then it rebuilds); evictions are serialised by an advisory lock on
``.lock`` (POSIX). Build folders left by a crashed builder are removed after an hour.

Keys are the SHA-256 of a canonical JSON of what determines the built object (robot
fingerprint, options, source-code version) plus the CasADi version and the platform.

There is no module-level mutable state: :func:`default_cache` is an ``lru_cache``'d
factory that creates the shared default instance on first use; pass a
:class:`SolverCache` explicitly to isolate (tests use a temporary folder).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import platform
import shutil
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import casadi as ca

from models import json_codec
from models.build_cache import BuildCache
from models.errors import InvalidRequestError
from problems.trajectory.eviction import DEFAULT_MAX_MB, MAX_MB_ENV_VAR, evict, size_cap

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no background compiles
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "COMPILE_MODES",
    "COMPILE_MODE_ENV",
    "DEFAULT_MAX_MB",
    "ENV_VAR",
    "MAX_MB_ENV_VAR",
    "SolverCache",
    "default_cache",
]

ENV_VAR = "UVMS_PLANNER_CACHE"
#: Environment variable of the default ``compile_mode``.
COMPILE_MODE_ENV = "UVMS_PLANNER_COMPILE"
#: ``"background"``: a miss is served interpreted while it compiles; ``"wait"``: a miss
#: compiles before the build returns.
COMPILE_MODES = ("background", "wait")
#: Sets of Functions kept in memory (each one entry's; an assembled NLP holds its own).
_STAGE_ENTRIES = 32
_META = "meta.json"


class SolverCache:
    """In-memory and on-disk cache of built solvers.

    Parameters
    ----------
    directory
        Root folder of the on-disk entries (created on demand). ``None``: the value of
        ``$UVMS_PLANNER_CACHE``, else ``~/.cache/uvms-planner``.
    persistent
        ``False`` keeps everything in memory (builds still write to a temporary folder
        that lives as long as this object).
    max_memory_entries
        Number of ready objects kept in memory (least recently used evicted).
    max_disk_mb
        Size cap of the on-disk entries [MiB] (least recently used evicted after each
        publication); ``None``: ``$UVMS_PLANNER_CACHE_MAX_MB``, else :data:`DEFAULT_MAX_MB`.
    eviction_grace
        An entry used less than this long ago [s] is never evicted.
    compile_mode
        ``"background"`` or ``"wait"`` (module docstring); ``None``:
        ``$UVMS_PLANNER_COMPILE``, else ``"background"`` (``"wait"`` for a cache that is
        not persistent, or where the platform has no advisory locks).
    """

    def __init__(
        self,
        directory: str | os.PathLike | None = None,
        *,
        persistent: bool = True,
        max_memory_entries: int = 8,
        max_disk_mb: float | None = None,
        eviction_grace: float = 60.0,
        compile_mode: str | None = None,
    ) -> None:
        if (
            isinstance(max_memory_entries, bool)
            or not isinstance(max_memory_entries, int)
            or (max_memory_entries < 1)
        ):
            raise InvalidRequestError(
                f"max_memory_entries: must be an integer >= 1, got {max_memory_entries!r}",
                field="max_memory_entries",
            )
        self.persistent = bool(persistent)
        if not self.persistent:
            self._tmp = tempfile.TemporaryDirectory(prefix="uvms-planner-cache-")
            root = Path(self._tmp.name)
        else:
            root = Path(directory) if directory is not None else self.default_directory()
        self._directory = root.expanduser()
        self._max = max_memory_entries
        self.max_disk_bytes = int(size_cap(max_disk_mb) * 2**20)
        if not (isinstance(eviction_grace, int | float) and eviction_grace >= 0.0):
            raise InvalidRequestError(
                f"eviction_grace: must be a number of seconds >= 0, got {eviction_grace!r}",
                field="eviction_grace",
            )
        self.eviction_grace = float(eviction_grace)
        self.compile_mode = _compile_mode(compile_mode, self.persistent)
        self.memory: BuildCache[Any] = BuildCache(max_memory_entries)
        self.stages: BuildCache[Any] = BuildCache(_STAGE_ENTRIES)  # StageFunctions
        self._lock = threading.RLock()
        self._key_locks: dict[str, threading.Lock] = {}
        self._jobs: list[tuple[Any, subprocess.Popen]] = []  # (StageFunctions, job)

    # -- locations ----------------------------------------------------------------------
    @staticmethod
    def default_directory() -> Path:
        """``$UVMS_PLANNER_CACHE`` if set, else ``~/.cache/uvms-planner``."""
        env = os.environ.get(ENV_VAR)
        return Path(env).expanduser() if env else Path.home() / ".cache" / "uvms-planner"

    @property
    def directory(self) -> Path:
        return self._directory

    # -- keys ---------------------------------------------------------------------------
    @staticmethod
    def make_key(parts: Mapping[str, Any]) -> str:
        """SHA-256 hex digest of ``parts`` (JSON-able) plus CasADi version and platform."""
        doc = {
            "parts": parts,
            "casadi": ca.__version__,
            "machine": platform.machine(),
            "system": platform.system(),
        }
        blob = json_codec.canonical(doc)
        return hashlib.sha256(blob.encode()).hexdigest()

    # -- in memory ----------------------------------------------------------------------
    def get(self, key: str) -> Any | None:
        """The in-memory object for ``key`` or ``None``."""
        return self.memory.peek(key)

    def put(self, key: str, value: Any) -> Any:
        """Keep ``value`` in memory under ``key`` unless an object is kept there already
        (evicting the least recently used); returns the one kept."""
        return self.memory.get(key, lambda: value)

    def key_lock(self, key: str) -> threading.Lock:
        """A lock per key, so two threads of one process do not build the same entry."""
        with self._lock:
            return self._key_locks.setdefault(key, threading.Lock())

    # -- background compiles ----------------------------------------------------------------
    def track(self, stage: Any, proc: subprocess.Popen) -> None:
        """Record a background compile started for this cache (see :meth:`wait_compiles`)."""
        with self._lock:
            self._jobs = [(s, p) for s, p in self._jobs if s.pending] + [(stage, proc)]

    def pending_compiles(self) -> list[str]:
        """Keys whose background compile started here has not finished."""
        with self._lock:
            return [stage.key for stage, _ in self._jobs if stage.pending]

    def wait_compiles(self, timeout: float | None = None) -> bool:
        """Wait until the background compiles started here have finished and been
        swapped in; False if ``timeout`` [s] ran out first."""
        deadline = None if timeout is None else time.monotonic() + timeout
        with self._lock:
            jobs = list(self._jobs)
        for stage, _ in jobs:
            left = None if deadline is None else max(deadline - time.monotonic(), 0.0)
            if not stage.wait(left):
                return False
        return True

    # -- on disk ------------------------------------------------------------------------
    def entry(self, key: str) -> tuple[Path, dict] | None:
        """``(folder, meta)`` of a complete on-disk entry, or ``None``; marks it used (the
        eviction order)."""
        folder = self._directory / key
        try:
            meta = json.loads((folder / _META).read_text())
        except (OSError, ValueError):
            return None
        with contextlib.suppress(OSError):  # a read-only cache is still a cache
            os.utime(folder / _META)
        return folder, meta

    def publish(self, key: str, build: Callable[[Path], Mapping[str, Any]]) -> tuple[Path, dict]:
        """Build an entry with ``build(tmp_folder) -> meta`` and publish it atomically.

        ``build`` writes its files into the folder it is given and returns the metadata
        (JSON-able) stored as ``meta.json``. Returns the published ``(folder, meta)``
        (another process's, if it published the same key first).
        """
        self._directory.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{key[:16]}-", dir=self._directory))
        try:
            t0 = time.perf_counter()
            meta = dict(build(tmp))
            meta.setdefault("key", key)
            meta.setdefault("created", time.time())
            meta.setdefault("build_seconds", time.perf_counter() - t0)
            (tmp / _META).write_text(json_codec.dumps(meta, indent=1, sort_keys=True))
            final = self._directory / key
            try:
                os.rename(tmp, final)
            except OSError:
                # Someone else published first (non-empty target): use theirs.
                shutil.rmtree(tmp, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        found = self.entry(key)
        if found is None:  # pragma: no cover - only if the folder vanished meanwhile
            raise OSError(f"solver cache entry {final} disappeared after publishing")
        self.evict(keep=key)
        return found

    def evict(self, keep: str | None = None) -> list[str]:
        """Delete least recently used entries until the rest fit in ``max_disk_bytes``.

        ``keep`` and entries used within ``eviction_grace`` seconds are never deleted (the
        cap may then be exceeded until they age). Returns the evicted keys
        (:func:`problems.trajectory.eviction.evict`).
        """
        return evict(self._directory, self.max_disk_bytes, self.eviction_grace, keep)

    def entries(self) -> list[dict]:
        """Metadata of every complete on-disk entry (with ``size_bytes``)."""
        out = []
        if not self._directory.is_dir():
            return out
        for folder in sorted(self._directory.iterdir()):
            if folder.name.startswith(".") or not folder.is_dir():
                continue
            found = self.entry(folder.name)
            if found is None:
                continue
            meta = dict(found[1])
            meta["size_bytes"] = sum(f.stat().st_size for f in folder.iterdir() if f.is_file())
            out.append(meta)
        return out

    def clear(self, *, memory: bool = True, disk: bool = False) -> None:
        """Drop the in-memory objects and/or delete the on-disk entries."""
        if memory:
            self.memory = BuildCache(self._max)
            self.stages = BuildCache(_STAGE_ENTRIES)
        if disk and self._directory.is_dir():
            for folder in self._directory.iterdir():
                ours = (folder / _META).exists() or folder.name.startswith(".")
                if folder.is_dir() and ours:
                    shutil.rmtree(folder, ignore_errors=True)

    def __repr__(self) -> str:
        return (
            f"SolverCache(directory={str(self._directory)!r}, persistent={self.persistent}, "
            f"in_memory={len(self.memory)}, compile_mode={self.compile_mode!r})"
        )


def _compile_mode(mode: str | None, persistent: bool) -> str:
    """The compile mode: the argument, else ``$UVMS_PLANNER_COMPILE``, else
    ``"background"`` (``"wait"`` when not persistent or without advisory locks)."""
    where, value = "compile_mode", mode
    if value is None:
        where, value = COMPILE_MODE_ENV, os.environ.get(COMPILE_MODE_ENV, "").strip() or None
    if value is None:
        return "background" if persistent and fcntl is not None else "wait"
    if value not in COMPILE_MODES:
        raise InvalidRequestError(
            f"{where}: must be one of {list(COMPILE_MODES)}, got {value!r}", field=where
        )
    return value if fcntl is not None else "wait"


@functools.lru_cache(maxsize=1)
def default_cache() -> SolverCache:
    """The process-wide default :class:`SolverCache` (created on first use)."""
    return SolverCache()

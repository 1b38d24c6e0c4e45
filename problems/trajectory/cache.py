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
* **in memory**, a small dict of ready objects (assembled NLPs with their IPOPT
  instances), least recently used evicted first.

Keys are the SHA-256 of a canonical JSON of what determines the built object (robot
fingerprint, options, source-code version) plus the CasADi version and the platform.

There is no module-level mutable state: :func:`default_cache` is an ``lru_cache``'d
factory that creates the shared default instance on first use; pass a
:class:`SolverCache` explicitly to isolate (tests use a temporary folder).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import shutil
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import casadi as ca

from models.errors import InvalidRequestError

__all__ = ["ENV_VAR", "SolverCache", "default_cache"]

ENV_VAR = "UVMS_PLANNER_CACHE"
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
    """

    def __init__(
        self,
        directory: str | os.PathLike | None = None,
        *,
        persistent: bool = True,
        max_memory_entries: int = 8,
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
        self._memory: OrderedDict[str, Any] = OrderedDict()
        self._lock = threading.RLock()
        self._key_locks: dict[str, threading.Lock] = {}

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
        blob = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(blob.encode()).hexdigest()

    # -- in memory ----------------------------------------------------------------------
    def get(self, key: str) -> Any | None:
        """The in-memory object for ``key`` or ``None``."""
        with self._lock:
            if key in self._memory:
                self._memory.move_to_end(key)
                return self._memory[key]
        return None

    def put(self, key: str, value: Any) -> None:
        """Keep ``value`` in memory under ``key`` (evicting the least recently used)."""
        with self._lock:
            self._memory[key] = value
            self._memory.move_to_end(key)
            while len(self._memory) > self._max:
                self._memory.popitem(last=False)

    def key_lock(self, key: str) -> threading.Lock:
        """A lock per key, so two threads of one process do not build the same entry."""
        with self._lock:
            return self._key_locks.setdefault(key, threading.Lock())

    # -- on disk ------------------------------------------------------------------------
    def entry(self, key: str) -> tuple[Path, dict] | None:
        """``(folder, meta)`` of a complete on-disk entry, or ``None``."""
        folder = self._directory / key
        try:
            meta = json.loads((folder / _META).read_text())
        except (OSError, ValueError):
            return None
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
            (tmp / _META).write_text(json.dumps(meta, indent=1, sort_keys=True, default=str))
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
        return found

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
            with self._lock:
                self._memory.clear()
        if disk and self._directory.is_dir():
            for folder in self._directory.iterdir():
                ours = (folder / _META).exists() or folder.name.startswith(".")
                if folder.is_dir() and ours:
                    shutil.rmtree(folder, ignore_errors=True)

    def __repr__(self) -> str:
        return (
            f"SolverCache(directory={str(self._directory)!r}, persistent={self.persistent}, "
            f"in_memory={len(self._memory)})"
        )


@functools.lru_cache(maxsize=1)
def default_cache() -> SolverCache:
    """The process-wide default :class:`SolverCache` (created on first use)."""
    return SolverCache()

"""The on-disk size cap of the solver cache: least-recently-used eviction, safe across
processes sharing the folder (see :mod:`problems.trajectory.cache` for the guarantees).

An entry's last use is the modification time of its ``meta.json`` (touched by
:meth:`SolverCache.entry`). Evictions are serialised by an advisory lock on ``.lock``
(POSIX) and rename an entry away atomically before deleting it, so a reader sees a whole
entry or none.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: evictions are not serialised
    fcntl = None  # type: ignore[assignment]

from models.errors import InvalidRequestError

__all__ = ["DEFAULT_MAX_MB", "MAX_MB_ENV_VAR", "evict", "size_cap"]

#: Environment variable of the on-disk size cap [MiB].
MAX_MB_ENV_VAR = "UVMS_PLANNER_CACHE_MAX_MB"
#: Default on-disk size cap [MiB].
DEFAULT_MAX_MB = 512.0
_META = "meta.json"
_LOCK = ".lock"
_EVICTED = ".evicted-"
#: A hidden build or job folder older than this [s] was left by a process that died.
_STALE_BUILD_SECONDS = 3600.0


def _usage(directory: Path) -> list[tuple[float, int, str]]:
    """``(last use, size in bytes, key)`` of every complete entry, oldest first."""
    out = []
    for folder in directory.iterdir():
        if folder.name.startswith(".") or not folder.is_dir():
            continue
        try:
            used = (folder / _META).stat().st_mtime
            size = sum(f.stat().st_size for f in folder.iterdir() if f.is_file())
        except OSError:  # incomplete, or being evicted by another process
            continue
        out.append((used, size, folder.name))
    return sorted(out)


def _remove_leftovers(directory: Path, now: float) -> None:
    """Folders of evictions, builds and compile jobs that a dead process left behind."""
    for folder in directory.iterdir():
        if not folder.name.startswith(".") or not folder.is_dir():
            continue
        with contextlib.suppress(OSError):
            evicted = folder.name.startswith(_EVICTED)
            if evicted or now - folder.stat().st_mtime > _STALE_BUILD_SECONDS:
                shutil.rmtree(folder, ignore_errors=True)


def evict(directory: Path, max_bytes: int, grace: float, keep: str | None = None) -> list[str]:
    """Delete least recently used entries of ``directory`` until the rest fit in
    ``max_bytes``.

    ``keep`` and entries used within ``grace`` seconds are never deleted (the cap may then
    be exceeded until they age). Returns the evicted keys.
    """
    if not directory.is_dir():
        return []
    _remove_leftovers(directory, time.time())
    if sum(size for _, size, _ in _usage(directory)) <= max_bytes:
        return []  # the common case: no lock taken, no lock file made
    removed: list[str] = []
    with _eviction_lock(directory):
        now = time.time()
        usage = _usage(directory)
        total = sum(size for _, size, _ in usage)
        for _, size, key in usage:
            if total <= max_bytes:
                break
            folder = directory / key
            try:  # the mark may have moved since it was listed: look again
                recent = now - (folder / _META).stat().st_mtime < grace
            except OSError:
                continue
            if key == keep or recent:
                continue
            gone = directory / f"{_EVICTED}{key[:16]}-{os.getpid()}-{time.time_ns()}"
            try:
                os.rename(folder, gone)  # atomic: readers see the whole entry or none
            except OSError:
                continue
            shutil.rmtree(gone, ignore_errors=True)
            total -= size
            removed.append(key)
    return removed


@contextlib.contextmanager
def _eviction_lock(directory: Path) -> Iterator[None]:
    """An exclusive advisory lock on ``<directory>/.lock`` (no-op where unsupported)."""
    if fcntl is None:  # pragma: no cover
        yield
        return
    with open(directory / _LOCK, "a+b") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def size_cap(max_disk_mb: float | None) -> float:
    """The on-disk size cap [MiB]: the argument, else ``$UVMS_PLANNER_CACHE_MAX_MB``, else
    :data:`DEFAULT_MAX_MB`."""
    where = "max_disk_mb"
    value: Any = max_disk_mb
    if value is None:
        text = os.environ.get(MAX_MB_ENV_VAR)
        if not text:
            return DEFAULT_MAX_MB
        where = MAX_MB_ENV_VAR
        try:
            value = float(text)
        except ValueError:
            value = text
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0.0):
        raise InvalidRequestError(
            f"{where}: the solver cache's size cap must be a number of MiB > 0, got {value!r}",
            field=where,
        )
    return float(value)

"""Compiling an entry of the solver cache in a separate process, without a request waiting.

:func:`start_background_compile` serialises the symbolic Functions into a job folder in
the cache directory (``.job-<key>-...``, hidden, so eviction and listings skip it),
starts ``python -m problems.trajectory.compile_job <folder>`` in its own session (it
outlives a command-line run that has answered and exits), and watches it from a daemon
thread: when it ends, the published entry is loaded and swapped into the
:class:`~problems.trajectory.stage_functions.StageFunctions`.

Across processes sharing the cache folder, a compile is neither duplicated nor lost:

* the job takes an exclusive advisory lock on ``.compile-<key>.lock`` (POSIX ``flock``)
  before compiling and looks for the entry again once it holds it: of two processes that
  missed the same key, one compiles and the other's job finds the entry and exits;
* the kernel releases the lock of a job that dies, so a job waiting on it compiles
  itself; a process that misses later starts its own job (the entry is published
  atomically, :meth:`SolverCache.publish`, so a reader never sees half of one).

Job folders of jobs that died are removed with the other leftovers (an hour old,
:meth:`SolverCache.evict`).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca

from models import json_codec
from problems.trajectory.compile import load_functions

if TYPE_CHECKING:
    from problems.trajectory.cache import SolverCache

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: the cache compiles before returning
    fcntl = None  # type: ignore[assignment]

__all__ = ["JOB_FILE", "compile_lock", "lock_path", "start_background_compile"]

#: The job description inside a job folder.
JOB_FILE = "job.json"
_LOG = "compile.log"


def lock_path(directory: Path, key: str) -> Path:
    """The lock file of ``key``'s compile in the cache ``directory``."""
    return directory / f".compile-{key[:32]}.lock"


@contextlib.contextmanager
def compile_lock(directory: Path, key: str) -> Iterator[None]:
    """Hold the exclusive lock of ``key``'s compile (blocks while another process holds
    it; released by the kernel if this process dies)."""
    directory.mkdir(parents=True, exist_ok=True)
    with open(lock_path(directory, key), "a+b") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def start_background_compile(
    cache: SolverCache,
    key: str,
    functions: list[ca.Function],
    compiler: str,
    flags: tuple[str, ...],
    meta: dict[str, Any],
    stage: Any,
) -> subprocess.Popen:
    """Start the job compiling ``functions`` into the entry ``key`` of ``cache`` and the
    thread that swaps them into ``stage`` (a
    :class:`~problems.trajectory.stage_functions.StageFunctions`: ``swap``, ``failed``)
    when it is done (module docstring)."""
    cache.directory.mkdir(parents=True, exist_ok=True)
    job = Path(tempfile.mkdtemp(prefix=f".job-{key[:16]}-", dir=cache.directory))
    for fn in functions:
        fn.save(str(job / f"{fn.name()}.casadi"))
    spec = {
        "cache": str(cache.directory),
        "key": key,
        "names": [fn.name() for fn in functions],
        "compiler": compiler,
        "flags": list(flags),
        "meta": {k: v for k, v in meta.items() if k != "pending"},
    }
    (job / JOB_FILE).write_text(json_codec.dumps(spec))
    root = str(Path(__file__).resolve().parents[2])  # the folder holding ``problems``
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    with open(job / _LOG, "wb") as log:
        proc = subprocess.Popen(
            [sys.executable, "-m", "problems.trajectory.compile_job", str(job)],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,  # survives the end of this process
        )
    watcher = threading.Thread(
        target=_watch,
        args=(cache, key, proc, job, stage),
        name=f"uvms-compile-{key[:8]}",
        daemon=True,
    )
    cache.track(stage, proc)
    watcher.start()
    return proc


def _watch(cache: SolverCache, key: str, proc: subprocess.Popen, job: Path, stage: Any) -> None:
    """Wait for the job, then swap the compiled Functions in (or report the failure)."""
    code = proc.wait()
    tail = ""
    with contextlib.suppress(OSError):
        tail = " | ".join((job / _LOG).read_text(errors="replace").splitlines()[-3:])
    shutil.rmtree(job, ignore_errors=True)  # before the stage says it is done
    try:
        found = cache.entry(key)
        if found is not None and found[1].get("compiled"):
            folder, meta = found
            stage.swap(load_functions(folder, meta["files"]), meta)
            return
        stage.failed(f"compiling solver-cache entry {key[:16]} failed (exit {code}): {tail}")
    except Exception as exc:  # a watcher must not die silently
        stage.failed(f"loading compiled solver-cache entry {key[:16]} failed: {exc}")

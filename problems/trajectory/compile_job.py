"""The background compile job: ``python -m problems.trajectory.compile_job JOB_FOLDER``.

Started by :func:`problems.trajectory.background.start_background_compile`. It reads
``job.json`` and the serialised Functions of the folder, takes the key's compile lock,
and, unless the entry exists by then (another process compiled it), compiles the
Functions and publishes the entry. Exit status 0 when the entry exists at the end.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import casadi as ca

from problems.trajectory.background import JOB_FILE, compile_lock
from problems.trajectory.cache import SolverCache
from problems.trajectory.compile import store_functions

__all__ = ["main", "run_job"]


def run_job(job: Path) -> str:
    """Compile and publish the entry of ``job``; ``"compiled"`` or ``"found"`` (another
    process had published it)."""
    spec = json.loads((job / JOB_FILE).read_text())
    cache = SolverCache(spec["cache"])
    key = spec["key"]
    with compile_lock(cache.directory, key):
        if cache.entry(key) is not None:
            return "found"
        funcs = [ca.Function.load(str(job / f"{name}.casadi")) for name in spec["names"]]

        def build(folder: Path) -> dict:
            t0 = time.perf_counter()
            files = store_functions(
                funcs, folder, compile=True, compiler=spec["compiler"], flags=tuple(spec["flags"])
            )
            return {
                **spec["meta"],
                "compiled": True,
                "files": files,
                "compile_seconds": time.perf_counter() - t0,
                "compiled_in_background": True,
            }

        cache.publish(key, build)
    return "compiled"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m problems.trajectory.compile_job JOB_FOLDER", file=sys.stderr)
        return 2
    print(run_job(Path(args[0])), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

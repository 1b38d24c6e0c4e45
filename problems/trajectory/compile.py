"""Compile CasADi SX Functions to shared libraries, or store them for the interpreter.

Each Function is generated into its own C file (``CodeGenerator``) and compiled with the
system compiler (``gcc -O1 -fPIC -shared`` by default), the files in parallel, one job
per core. The result is loaded back with ``casadi.external``. Compiling the *stage*
functions (not the whole NLP) keeps every C file small enough for ``-O1`` (a whole-NLP
jit ran out of time and memory in earlier measurements).

Where no compiler is found, :func:`store_functions` serialises the SX Functions instead
(``Function.save``) and the CasADi virtual machine runs them (slower, same results).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca

from models.errors import InvalidRequestError, SolverError

__all__ = [
    "COMPILE_JOBS_ENV",
    "compile_jobs",
    "compiler_available",
    "load_functions",
    "store_functions",
]


def compiler_available(compiler: str) -> bool:
    """True if ``compiler`` is an executable on ``PATH`` (or an absolute path)."""
    return shutil.which(compiler) is not None


def _generate(fn: ca.Function, directory: Path) -> Path:
    name = fn.name()
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    cg.add(fn)
    cg.generate(str(directory) + os.sep)
    return directory / f"{name}.c"


#: Environment variable: how many compiler processes run at once (default: one per CPU).
COMPILE_JOBS_ENV = "UVMS_PLANNER_COMPILE_JOBS"


def compile_jobs() -> int:
    """Compiler processes to run at once: ``$UVMS_PLANNER_COMPILE_JOBS`` when it is a
    positive integer (e.g. 1 on a machine shared with latency-sensitive work), else one
    per CPU.

    Raises
    ------
    InvalidRequestError
        The variable is set but is not a positive integer.
    """
    raw = os.environ.get(COMPILE_JOBS_ENV, "").strip()
    if not raw:
        return max(1, os.cpu_count() or 1)
    if not raw.isdigit() or int(raw) < 1:
        raise InvalidRequestError(
            f"{COMPILE_JOBS_ENV} = {raw!r}: must be a positive integer", field=COMPILE_JOBS_ENV
        )
    return int(raw)


def store_functions(
    functions: list[ca.Function],
    directory: Path,
    *,
    compile: bool,
    compiler: str = "gcc",
    flags: tuple[str, ...] = ("-O1",),
    jobs: int | None = None,
) -> dict[str, str]:
    """Write ``functions`` into ``directory``; return ``{name: file name}``.

    With ``compile`` each becomes ``<name>.so`` (C sources are removed afterwards);
    without, ``<name>.casadi`` (serialised SX).

    Raises
    ------
    SolverError
        If the compiler fails (its last output lines are in the message).
    """
    directory.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    if not compile:
        for fn in functions:
            path = directory / f"{fn.name()}.casadi"
            fn.save(str(path))
            files[fn.name()] = path.name
        return files
    jobs = jobs or compile_jobs()
    # Largest first: the Hessians dominate the compile time and should start early.
    order = sorted(functions, key=lambda f: -f.n_instructions())
    sources = [(fn.name(), _generate(fn, directory)) for fn in order]

    def run(item: tuple[str, Path]) -> str | None:
        name, src = item
        cmd = [
            compiler,
            *flags,
            "-fPIC",
            "-shared",
            str(src),
            "-o",
            str(directory / f"{name}.so"),
            "-lm",
        ]
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, check=False)
        src.unlink(missing_ok=True)
        if proc.returncode != 0:
            tail = " | ".join(proc.stdout.decode(errors="replace").splitlines()[-3:])
            return f"{name}: {tail}"
        files[name] = f"{name}.so"
        return None

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        errors = [e for e in pool.map(run, sources) if e]
    if errors:
        raise SolverError(
            f"compiling the NLP stage functions with {compiler!r} failed: " + "; ".join(errors),
            field="options.compiler",
        )
    return files


def load_functions(directory: Path, files: dict[str, str]) -> dict[str, ca.Function]:
    """Load what :func:`store_functions` wrote (``.so`` as externals, ``.casadi`` as SX)."""
    out: dict[str, ca.Function] = {}
    for name, fname in files.items():
        path = directory / fname
        if fname.endswith(".so"):
            out[name] = ca.external(name, str(path))
        else:
            out[name] = ca.Function.load(str(path))
    return out

"""The closed forms' CasADi Functions, compiled once and cached on disk like the NLP's.

The closed-form planners call a few Functions per plan with numbers only (the resolution
step over a block of steps, the node rates, the feedforward scan). Each set is built from
the robot's :class:`models.Dynamics` for one configuration, compiled with the system
``gcc`` (:mod:`problems.trajectory.compile`) and published in the NLP's
:class:`~problems.trajectory.cache.SolverCache` (``~/.cache/uvms-planner`` or
``$UVMS_PLANNER_CACHE``), keyed by what determines the code: the robot's numbers apart
from its actuator limits (those are inputs), the dynamics' switches, the configuration and
the source version. A second plan of the same configuration finds the loaded Functions in
memory; a second process loads the shared libraries from disk. A set missing from the
disk is served interpreted while it compiles in the background
(:func:`problems.trajectory.stage_functions.load_stage_functions`). Without a C compiler
the serialised (interpreted, slower) Functions are stored instead, with a one-line
warning.
In memory the loaded Functions are kept with their :class:`~models.Dynamics` object (a
weak mapping: they go when it goes), so a plan finds them without hashing the robot again,
and they never take a place in the solver cache's in-memory LRU (which holds assembled
NLPs: a service planning with both kinds of method used to evict those).
"""

from __future__ import annotations

import functools
import hashlib
import sys
import threading
import warnings
import weakref
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

import problems.allocation.symbolic as symbolic
from models.dynamics import Dynamics
from models.errors import SolverError
from models.json_codec import canonical
from problems.trajectory.build import code_sources
from problems.trajectory.cache import SolverCache, default_cache
from problems.trajectory.compile import compiler_available
from problems.trajectory.stage_functions import load_stage_functions

__all__ = [
    "COMPILER",
    "COMPILER_FLAGS",
    "block_function",
    "closed_form_functions",
    "dynamics_key",
    "padded_length",
    "scan_blocks",
]

#: The C compiler and its flags: ``-O1`` compiles a step library in a few seconds, and no
#: contraction into fused multiply-adds, so every platform rounds like the interpreter.
COMPILER = "gcc"
COMPILER_FLAGS = ("-O1", "-ffp-contract=off")

_KIND = "closed-form/functions"

# The loaded Functions per Dynamics object, by configuration (see the module docstring).
_LOADED: weakref.WeakKeyDictionary[Dynamics, dict[str, dict[str, ca.Function]]] = (
    weakref.WeakKeyDictionary()
)
_LOADED_LOCK = threading.Lock()


@functools.lru_cache(maxsize=8)
def _code_version(sources: tuple[str, ...]) -> str:
    """Hash of the files of the modules named in ``sources``, this module, the symbolic
    pseudoinverses and the dynamics (with the modules the NLP's cache key lists for them;
    a change there also recompiles these, which is harmless)."""
    mods = {m.__name__: m for m in code_sources()}
    for name in (*sources, __name__, symbolic.__name__):
        mods[name] = sys.modules[name]
    h = hashlib.sha256()
    for name in sorted(mods):
        h.update(Path(mods[name].__file__).read_bytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=4)
def _compiler_found(compiler: str) -> bool:
    """:func:`~problems.trajectory.compile.compiler_available`, looked up once per name."""
    return compiler_available(compiler)


def dynamics_key(dyn: Dynamics) -> dict[str, Any]:
    """What of ``dyn`` enters the compiled code: the robot's numbers with its actuator
    limits left out (they are inputs), and the dynamics' switches."""
    return {
        "robot": dyn.robot.fingerprint(actuator_limits=False),
        "added_mass": dyn.with_added_mass,
        "drag": dyn.with_drag,
        "restoring": dyn.with_restoring,
        "drag_smoothing": dyn.drag_smoothing,
    }


def closed_form_functions(
    dyn: Dynamics,
    config: Mapping[str, Any],
    build: Callable[[], list[ca.Function]],
    sources: tuple[str, ...],
    cache: SolverCache | None = None,
) -> dict[str, ca.Function]:
    """The Functions ``build()`` makes for ``dyn`` and ``config`` (JSON-able), by name:
    from memory (for this ``dyn`` object), from disk (for its content), or built, compiled
    and published now.

    ``sources`` names the modules (imported) whose code defines them: a change of their
    files gives a new cache key."""
    cache = cache if cache is not None else default_cache()
    compile_code = _compiler_found(COMPILER)
    # In memory with the Dynamics object: the content key below costs a robot
    # fingerprint, a few hundred microseconds.
    config = dict(config)
    fast = canonical([config, compile_code, list(sources)])
    with _LOADED_LOCK:
        held = _LOADED.get(dyn, {}).get(fast)
    if held is not None:
        return held
    if not compile_code:
        warnings.warn(
            f"closed-form planners: C compiler {COMPILER!r} not found; using the "
            "interpreted (slower) CasADi functions",
            RuntimeWarning,
            stacklevel=3,
        )
    key = cache.make_key(
        {
            "kind": _KIND,
            "dynamics": dynamics_key(dyn),
            "config": config,
            "compiled": compile_code,
            "code": _code_version(tuple(sources)),
        }
    )
    found = load_stage_functions(  # compiled in the background on a miss: no plan waits
        cache,
        key,
        build,
        compile=compile_code,
        compiler=COMPILER,
        flags=COMPILER_FLAGS,
        meta={"kind": _KIND, "robot": dyn.robot.name, "config": config, "casadi": ca.__version__},
    ).functions
    with _LOADED_LOCK:
        return _LOADED.setdefault(dyn, {}).setdefault(fast, found)


def block_function(step: ca.Function, block: int) -> ca.Function:
    """``block`` steps of ``step: (x, u, p) -> (x_next, y)`` as one Function
    ``(x0, U, p) -> (X, Y)`` named ``<step>_block<block>`` (a ``mapaccum``: U is (nu, block),
    ``p`` the same for every step); run it with :func:`scan_blocks`."""
    acc = step.mapaccum(f"{step.name()}_acc", block)
    x0 = ca.MX.sym("x0", step.size1_in(0))
    U = ca.MX.sym("U", step.size1_in(1), block)
    p = ca.MX.sym("p", step.size1_in(2))
    X, Y = acc(x0, U, ca.repmat(p, 1, block))
    name = f"{step.name()}_block{block}"
    return ca.Function(name, [x0, U, p], [X, Y], ["x0", "U", "p"], ["X", "Y"])


def padded_length(n: int, block: int) -> int:
    """``n`` rounded up to a multiple of ``block``."""
    return -(-n // block) * block


def scan_blocks(
    fn: ca.Function,
    x0: np.ndarray,
    U: np.ndarray,
    p: np.ndarray,
    before_block: Callable[[int], None] | None = None,
    after_block: Callable[[int, np.ndarray], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Run a block function ``(x0, U, p) -> (X, Y)`` (a ``mapaccum`` over ``K`` steps)
    along the rows of ``U``, each block starting from the last state of the one before.

    Parameters
    ----------
    fn
        Inputs ``x0`` (nx,), ``U`` (nu, K), ``p``; outputs ``X`` (nx, K) (the state after
        each step) and ``Y`` (ny, K).
    U
        (n, nu), one row per step, ``n`` a multiple of ``K`` (:func:`padded_length`).
    before_block, after_block
        Called as ``before_block(first_row)`` before and ``after_block(first_row, X_rows)``
        after every block (checks that may raise: a deadline, divergence).

    Returns
    -------
    X, Y
        (n, nx) and (n, ny), one row per step.

    The arrays are handed to the compiled code as buffers (a ``FunctionBuffer``, no
    conversion): a (K, nu) block of rows in C order is the (nu, K) input in CasADi's
    column-major order.
    """
    K = fn.size2_in(1)
    n = U.shape[0]
    U = np.ascontiguousarray(U, dtype=float)
    p = np.ascontiguousarray(p, dtype=float)
    x = np.ascontiguousarray(x0, dtype=float)
    X = np.empty((n, fn.size1_out(0)))
    Y = np.empty((n, fn.size1_out(1)))
    buffer, evaluate = fn.buffer()
    buffer.set_arg(2, memoryview(p))
    for start in range(0, n, K):
        if before_block is not None:
            before_block(start)
        buffer.set_arg(0, memoryview(x))
        buffer.set_arg(1, memoryview(U[start : start + K].reshape(-1)))
        buffer.set_res(0, memoryview(X[start : start + K].reshape(-1)))
        buffer.set_res(1, memoryview(Y[start : start + K].reshape(-1)))
        evaluate()
        if buffer.ret() != 0:
            raise SolverError(f"{fn.name()}: evaluation failed (return code {buffer.ret()})")
        x = X[start + K - 1]
        if after_block is not None:
            after_block(start, X[start : start + K])
    return X, Y

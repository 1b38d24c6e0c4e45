"""Building the trajectory NLP: transcribe, compile, publish in the cache, load, assemble.

The compiled stage functions do not depend on ``N``, so one on-disk entry (key: robot
fingerprint without its actuator limits, build options, compiler found, source version)
serves every horizon and every set of actuator limits (they are bounds and scalings in
the numbers of a solve); the assembled NLP is kept in memory per ``N``.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import time
import warnings
from collections.abc import Mapping
from pathlib import Path
from types import ModuleType

import casadi as ca

import models.dynamics as _dynamics_module
import models.geometry as _geometry_module
import problems.trajectory.compile as _compile_module
import problems.trajectory.layout as _layout_module
import problems.trajectory.transcription as _transcription_module
from models.dynamics import Dynamics
from models.geometry import CollisionModel
from models.robot import Robot
from problems.trajectory.built import BuiltNLP
from problems.trajectory.cache import SolverCache
from problems.trajectory.compile import compiler_available, load_functions, store_functions
from problems.trajectory.layout import NLPLayout
from problems.trajectory.options import NLPOptions
from problems.trajectory.transcription import transcribe

__all__ = ["build_nlp", "code_sources", "code_version", "collision_model"]

_KIND = "trajectory-nlp/stage-functions"


#: ``models`` modules that never reach an expression (validation, error messages): left
#: out of the key, so that a new message does not recompile every build.
_NOT_CODE = frozenset({"models.declared", "models.errors"})


def code_sources() -> list[ModuleType]:
    """The modules whose change alters the compiled stage functions: the transcription,
    the layout it indexes and the compiler driver, plus the dynamics, the collision
    geometry and every ``models`` module they take names from, transitively (found from
    the modules' namespaces, the classes of a registry such as the obstacle shapes'
    included, so a split of ``models`` stays covered), but those of ``_NOT_CODE``."""
    mods = {m.__name__: m for m in (_transcription_module, _layout_module, _compile_module)}
    todo = [_dynamics_module, _geometry_module]
    while todo:
        source = todo.pop()
        if source.__name__ in mods or source.__name__ in _NOT_CODE:
            continue
        mods[source.__name__] = source
        for obj in vars(source).values():
            for item in obj.values() if isinstance(obj, Mapping) else (obj,):
                mod = inspect.getmodule(item)
                if mod is not None and mod.__name__.partition(".")[0] == "models":
                    todo.append(mod)
    return [mods[name] for name in sorted(mods)]


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """Hash of the sources that define the compiled functions (cache invalidation)."""
    h = hashlib.sha256()
    for mod in code_sources():
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()[:16]


def build_nlp(
    robot: Robot, N: int, options: NLPOptions, cache: SolverCache
) -> tuple[BuiltNLP, str]:
    """The built NLP for ``robot``, ``N`` intervals and ``options``, and where it came
    from: ``"memory"``, ``"disk"`` (compiled code loaded) or ``"miss"`` (compiled now)."""
    compile_code = options.jit and compiler_available(options.compiler)
    if options.jit and not compile_code:
        warnings.warn(
            f"TrajectoryNLP: C compiler {options.compiler!r} not found; using the "
            "interpreted (slower) CasADi functions",
            RuntimeWarning,
            stacklevel=3,
        )
    fkey = cache.make_key(
        {
            "kind": _KIND,
            "robot": robot.fingerprint(actuator_limits=False),
            "options": options.key(),
            "compiled": compile_code,
            "code": code_version(),
        }
    )
    mkey = f"{fkey}:N={N}"
    core = cache.get(mkey)
    if core is not None:
        return core, "memory"
    with cache.key_lock(fkey):
        core = cache.get(mkey)
        if core is not None:
            return core, "memory"
        dyn = Dynamics(robot)
        collision = collision_model(robot, options)
        layout = NLPLayout(
            robot.n_dof,
            robot.n_actuators,
            N,
            options.integrator == "hermite-simpson",
            options.rate_constraints,
            n_clear=collision.n_rows if collision is not None else 0,
            n_env=collision.layout.size if collision is not None else 0,
            current=options.current,
        )
        found = cache.entry(fkey)
        hit = "disk"
        if found is None:
            hit = "miss"
            builder = _entry_builder(robot, dyn, layout, options, compile_code, collision)
            found = cache.publish(fkey, builder)
        folder, meta = found
        functions = load_functions(folder, meta["files"])
        core = BuiltNLP(
            robot, dyn, layout, options, functions, bool(meta["compiled"]), meta, collision
        )
        cache.put(mkey, core)
    return core, hit


def collision_model(robot: Robot, options: NLPOptions) -> CollisionModel | None:
    """The clearance rows' model of a build (None when ``options.collisions`` is off)."""
    if not options.collisions:
        return None
    return CollisionModel(
        robot,
        samples=options.collision_samples,
        layout=options.environment_layout(),
        fine_samples=2,
        exact=False,
        seabed=options.seabed_rows,
    )


def _entry_builder(
    robot: Robot,
    dyn: Dynamics,
    layout: NLPLayout,
    options: NLPOptions,
    compile_code: bool,
    collision: CollisionModel | None,
):
    """``build(folder) -> meta`` for :meth:`SolverCache.publish`: transcribe, then compile
    (or serialise) the stage functions into ``folder``."""

    def build_entry(folder: Path) -> dict:
        t1 = time.perf_counter()
        tr = transcribe(dyn, layout, collision)
        funcs = [f for b in tr.blocks() for f in b.functions()]
        t_sym = time.perf_counter() - t1
        files = store_functions(
            funcs,
            folder,
            compile=compile_code,
            compiler=options.compiler,
            flags=options.compiler_flags,
        )
        return {
            "kind": _KIND,
            "robot": robot.name,
            "fingerprint": robot.fingerprint(actuator_limits=False),
            "options": options.key(),
            "compiled": compile_code,
            "files": files,
            "instructions": {f.name(): f.n_instructions() for f in funcs},
            "symbolic_seconds": t_sym,
            "compile_seconds": time.perf_counter() - t1 - t_sym,
            "casadi": ca.__version__,
        }

    return build_entry

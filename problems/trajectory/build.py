"""Building the trajectory NLP: transcribe, compile, publish in the cache, load, assemble.

The compiled stage functions do not depend on ``N``, so one on-disk entry (key: robot
fingerprint without its actuator limits, build options, compiler found, source version)
serves every horizon and every set of actuator limits (they are bounds and scalings in
the numbers of a solve); the assembled NLP is kept in memory per ``N``. An entry missing
from the disk is served by the interpreted stage functions while it compiles in the
background (:mod:`problems.trajectory.stage_functions`): no build waits for the compiler.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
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
from problems.trajectory.compile import compiler_available
from problems.trajectory.layout import NLPLayout
from problems.trajectory.options import NLPOptions
from problems.trajectory.stage_functions import load_stage_functions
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
    from: ``"memory"``, ``"disk"`` (compiled code loaded) or ``"miss"`` (made now; the
    stage functions are interpreted until their compile, in the background, swaps in)."""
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
    made: list[str] = []

    def build() -> BuiltNLP:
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
        known = cache.stages.peek(fkey) is not None  # loaded for another N before
        stage = load_stage_functions(
            cache,
            fkey,
            lambda: [f for b in transcribe(dyn, layout, collision).blocks() for f in b.functions()],
            compile=compile_code,
            compiler=options.compiler,
            flags=options.compiler_flags,
            meta={
                "kind": _KIND,
                "robot": robot.name,
                "fingerprint": robot.fingerprint(actuator_limits=False),
                "options": options.key(),
                "casadi": ca.__version__,
            },
        )
        made.append("disk" if stage.compiled and (known or stage.hit == "disk") else "miss")
        return BuiltNLP(robot, dyn, layout, options, stage, collision)

    with cache.key_lock(mkey):  # one build per (entry, N) at a time
        core = cache.memory.get(mkey, build)
    return core, made[0] if made else "memory"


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

"""Options of the trajectory NLP: what is fixed at build time, and what a solve may change.

Three declared models (:mod:`models.declared`: frozen, unknown keys refused, errors as
:class:`~models.errors.InvalidRequestError` naming ``options.<key>`` / ``settings.<key>``):

* :class:`NLPOptions` -- **build time**. They change the symbolic problem or the compiled
  code, so they are part of the solver-cache key: the transcription scheme, whether the
  thrust-rate rows exist, and how the stage functions are compiled.
* :class:`NLPSettings` -- **solve time**. Everything else: tolerances, bounds, objective
  weights, IPOPT settings. Changing them never rebuilds (bounds and weights are
  numbers passed to the built solver; IPOPT instances are cheap wrappers around the
  compiled functions and are made per setting).

:class:`NLPWeights` holds the objective weights (dimensionless multipliers of the
normalised terms documented in :mod:`problems.trajectory.transcription`). The planner's
``udmp-nlp`` options (:class:`planner.requests.NLPMethodOptions`) extend
:class:`NLPSettings`, so the settings are declared once.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal, TypeVar

from pydantic import AfterValidator, Field, Strict, field_validator

from models.declared import HERE, Declared, DeclaredRoot, Float, Int, custom_error, fmt, full_match
from models.environment import ObstacleSlots

__all__ = [
    "HSL_LIBRARY_ENV",
    "INTEGRATORS",
    "LINEAR_SOLVERS",
    "SOLVERS",
    "NLPOptions",
    "NLPSettings",
    "NLPWeights",
]

INTEGRATORS = ("trapezoidal", "hermite-simpson")
SOLVERS = ("ipopt",)
MU_STRATEGIES = ("monotone", "adaptive")
# IPOPT's sparse symmetric indefinite solvers: MUMPS (bundled with CasADi, the default)
# and the HSL codes (need a licensed HSL library, see HSL_LIBRARY_ENV). SPRAL, also
# bundled, is left out: it was 10x slower than MUMPS on this NLP (2-core machine).
LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97")
# where the operator points IPOPT at libhsl.so / libcoinhsl.so (never taken from a request:
# IPOPT loads that file into the planner's process)
HSL_LIBRARY_ENV = "UVMS_PLANNER_HSLLIB"

S = TypeVar("S", bound=Declared)

#: A positive number of seconds, or infinity for "no limit" (NaN refused).
Budget = Annotated[float, Strict(), Field(gt=0.0)]
#: An IPOPT tolerance (scaled NLP error or constraint violation).
Tolerance = Annotated[Float, Field(ge=1e-14, le=1e3, description="[1e-14, 1e3]")]
#: A barrier parameter or bound push.
Barrier = Annotated[Float, Field(ge=1e-20, le=1e3, description="[1e-20, 1e3]")]
#: An objective weight (dimensionless).
Weight = Annotated[Float, Field(ge=0.0, le=1e6, description="[0, 1e6]")]

# The compiler is a command the planner runs and its flags reach that command: refused
# unless they look like a C compiler (a name on PATH containing "cc" or "clang", no path)
# and optimisation / code-generation flags (no -o, -wrapper, -fplugin, @file, ...).
COMPILER_RE = r"[A-Za-z0-9_.+-]*(?:cc|clang)[A-Za-z0-9_.+-]*"
COMPILER_FLAG_RE = (
    r"-O[0-3sgz]?|-g0?|-ffast-math|-fno-math-errno|-fno-trapping-math|-funroll-loops"
    r"|-fomit-frame-pointer|-m(?:arch|tune|cpu)=[A-Za-z0-9_.-]{1,32}"
)


def _matching(regex: str, what: str) -> Any:
    def check(value: str) -> str:
        if len(value) > 64 or not re.fullmatch(regex, value):
            raise custom_error(f"{HERE} = {fmt(value)} is not {what}")
        return value

    return AfterValidator(check)


Compiler = Annotated[
    str,
    Strict(),
    _matching(COMPILER_RE, "a C compiler name (a command on PATH containing 'cc' or 'clang')"),
    Field(
        json_schema_extra={"pattern": full_match(COMPILER_RE), "maxLength": 64},
        description="A C compiler on PATH.",
    ),
]
CompilerFlag = Annotated[
    str,
    Strict(),
    _matching(COMPILER_FLAG_RE, "an allowed compiler flag (-O*, -g, -march=, -ffast-math, ...)"),
    Field(json_schema_extra={"pattern": full_match(COMPILER_FLAG_RE)}),
]


class NLPOptions(ObstacleSlots):
    """Build-time options (part of the cache key).

    Attributes
    ----------
    integrator
        ``"trapezoidal"`` (default; states, accelerations and forces at the nodes, second
        order) or ``"hermite-simpson"`` (a collocation midpoint per interval, fourth
        order). Measured on the ramped square with faults: Hermite-Simpson costs about
        2.5x the time per iteration at the same ``N`` but its open-loop replay error is
        about 100x smaller (N = 40, first 2.5 s: 0.1 mm vs 9 mm; N = 100 over 12.5 s:
        1.1 mm vs 16 mm), so HS at N = 100 is more accurate than trapezoidal at N = 200.
    rate_constraints
        Build the thrust-rate rows ``|F_k+1 - F_k| <= rate h`` (their bounds are given per
        solve; infinite bounds make them inactive).
    jit
        Compile the stage functions to C with the system compiler (falls back to the
        interpreted CasADi virtual machine, with a one-line warning, if none is found).
    compiler, compiler_flags
        The C compiler command and its flags (default ``gcc -O1``): a command name on
        ``PATH`` containing ``cc`` or ``clang`` (never a path), and at most 16 flags from
        ``-O*``, ``-g``, ``-march=``/``-mtune=``/``-mcpu=``, ``-ffast-math``,
        ``-fno-math-errno``, ``-fno-trapping-math``, ``-funroll-loops``,
        ``-fomit-frame-pointer`` (the compiler is run by the planner: nothing else may reach
        its command line).
    solver
        NLP solver plugin (``"ipopt"``).
    collisions
        Build the clearance rows (:class:`models.geometry.CollisionModel`: links against
        the hull and each other, every body against the seabed and the obstacles).
    collision_samples
        Points per link axis of those rows.
    seabed_rows
        Build the seabed rows too (a planner sets it when a request gives a seabed).
    <kind>_slots
        How many obstacles of each kind a request may hold (rows exist for every slot; a
        planner picks the smallest build that fits a request): one field per shape of the
        catalogue (``sphere_slots``, ...), declared by
        :class:`models.environment.ObstacleSlots`.
    current
        Build with an ocean current as a parameter (three numbers of ``P``, given per
        solve: a new current never rebuilds): the hydrodynamic terms of the dynamics rows
        and of the drag objective act on the velocity relative to the water
        (:mod:`models.currents`). Off, the build is the still-water one (a planner sets it
        when a request gives a non-zero current).
    """

    where: ClassVar[str] = "options"

    integrator: Literal["trapezoidal", "hermite-simpson"] = "trapezoidal"
    rate_constraints: bool = True
    jit: bool = True
    compiler: Compiler = "gcc"
    compiler_flags: Annotated[
        tuple[CompilerFlag, ...],
        Field(max_length=16, description="Optimisation and code-generation flags."),
    ] = ("-O1",)
    solver: Literal["ipopt"] = "ipopt"
    collisions: bool = True
    collision_samples: Annotated[Int, Field(ge=2, le=33)] = 5
    seabed_rows: bool = False
    current: bool = False

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | NLPOptions | None) -> NLPOptions:
        """Options from a mapping (unknown keys are errors), an instance, or ``None``."""
        return cls.parse(data)

    def key(self) -> dict[str, Any]:
        """JSON-able description used in the cache key."""
        d = self.model_dump()
        d["compiler_flags"] = list(self.compiler_flags)
        return d


class NLPWeights(Declared):
    """Objective weights (dimensionless; each term is normalised, see the transcription).

    Attributes
    ----------
    acceleration
        Frequency-weighted acceleration of every coordinate (the frequency split recast):
        ``sum_i (a_i / omega_i^2)^2`` with ``omega_i`` the vehicle or arm bandwidth.
    jerk
        Vehicle jerk ``sum_{i<6} (j_i / omega_v^3)^2`` (finite differences of ``w_dot``).
    drag
        ``D^T W_D D`` with ``D = D(q, w) w`` and ``W_D = diag(1 / D_ref^2)``, ``D_ref,i`` the
        drag of coordinate ``i`` moving alone at 0.5 m/s or 0.5 rad/s (home pose): one
        unit per second of motion at that speed.
    effort
        ``F^T R F`` with ``R = diag(1 / F_max^2)``.
    smoothness
        Thrust rate ``sum_i (F_i' / (F_max,i / 1 s))^2``.
    velocity
        Frequency-weighted velocity ``sum_i (w_i / omega_i)^2`` (opposes slow drifts that
        the acceleration term does not see; default 0, off).
    """

    where: ClassVar[str] = "weights"

    acceleration: Weight = 1.0
    jerk: Weight = 0.01
    drag: Weight = 1.0
    effort: Weight = 1.0
    smoothness: Weight = 0.01
    velocity: Weight = 0.0

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | NLPWeights | None) -> NLPWeights:
        return cls.parse(data)


class NLPSettings(DeclaredRoot):
    """Solve-time settings (never rebuild).

    Attributes
    ----------
    ee_tolerance
        Radius ``tol`` [m] of the end-effector ball ``|p_ee(q_k) - p_ref,k| <= tol`` at
        every node (Euclidean), in ``[1e-6, 10]`` m.
    thrust_reserve
        Share of every healthy actuator's range kept free for the controller: the plan
        stays within ``(1 - thrust_reserve)`` times each limit, in ``[0, 0.9]`` (default
        10 %).
    heading_band
        ``|yaw - yaw_0| <= heading_band`` [rad] at every node, ``> 0`` (default 45 deg;
        ``inf``: no band).
    heading_center
        ``yaw_0`` [rad] of the band, within ``+-1000`` rad (default None: the start yaw
        ``q0[5]``); the band is centred on its equivalent (modulo ``2 pi``) nearest the
        start yaw, and a start outside the band is planned back into it
        (:class:`problems.trajectory.bounds.HeadingBand`). A re-plan keeps the band of
        the plan it replaces (``planner.replan`` sets the first plan's start yaw), so
        that the vehicle's heading stays where the mission put it.
    roll_pitch_limit
        ``|roll|, |pitch| <= limit`` [rad], in ``[0.001, pi/2)`` (keeps away from the ZYX
        Euler singularity).
    terminal_rest
        Impose ``w_N = 0`` and ``w_dot_N = 0``.
    weights
        :class:`NLPWeights`.
    tol, acceptable_tol, constr_viol_tol
        IPOPT tolerances (scaled NLP error; absolute constraint violation of the scaled
        rows), in ``[1e-14, 1e3]``.
    max_iter
        IPOPT iteration limit, in ``[0, 100000]``.
    max_wall_time
        IPOPT wall-time limit [s] (``inf``: none). Exceeding it raises
        :class:`~models.errors.PlanningTimeout`.
    mu_strategy
        IPOPT barrier update (``"monotone"`` or ``"adaptive"``).
    linear_solver
        IPOPT's KKT solver, one of ``LINEAR_SOLVERS``. Most of a solve is spent in it
        (``NLPResult.eval_time`` is the rest). ``"mumps"`` ships with CasADi; the HSL
        solvers (``"ma27"``, ``"ma57"``, ...) need a licensed HSL library, named by the
        operator in the ``UVMS_PLANNER_HSLLIB`` environment variable (otherwise IPOPT's
        default name on the loader path); a missing library is a ``SolverError`` naming
        this field.
    mu_min
        Smallest barrier parameter, in ``[1e-20, 1e3]``. Raised from IPOPT's 1e-11 to
        1e-9: a primal-dual warm start at a converged point otherwise lets the adaptive
        update drop to the floor at once and crawl (31 instead of 12 iterations measured
        at N = 200).
    warm_mu_init, warm_bound_push
        Barrier parameter and bound pushes of a primal-dual warm start, in ``[1e-20, 1e3]``.
    mu_init, bound_push
        IPOPT's initial barrier parameter and its bound push (``bound_push`` and
        ``bound_frac``) for every other start, in ``[1e-20, 1e3]`` (default None: IPOPT's
        0.1 and 0.01). A re-plan from a primal warm start sets ``1e-3`` for both with the
        ``"monotone"`` barrier update (``planner.replan``, measured there); a cold plan
        from the closed form ``2e-3`` and ``1e-3`` (:mod:`planner.methods._nlp_start`).
    guess_thrust
        The actuator forces of a primal start (a trajectory or the kinematic guess; not a
        primal-dual one): ``"given"`` (default: the guess's own, clipped to the bounds) or
        ``"centre"`` (the centre of every actuator's bounds, ``(F_lo + F_hi) / 2`` after
        the reserve and the faults: zero for symmetric limits). A guess whose kinematics
        need more thrust than the limits (the closed forms on the ramped square need 2-6
        times them) leaves its forces on their bounds, and the fraction-to-boundary rule
        then cuts IPOPT's first 20 steps to 1e-3..1e-1 of their length; from the centre
        the same start took 31 iterations instead of 45 (N = 200, T1 + T5; measured
        in :mod:`planner.methods._nlp_start`).
    print_level
        IPOPT verbosity, 0 (silent) to 12.
    """

    where: ClassVar[str] = "settings"

    ee_tolerance: Annotated[Float, Field(ge=1e-6, le=10.0, description="[m], [1e-6, 10]")] = 1e-3
    thrust_reserve: Annotated[Float, Field(ge=0.0, le=0.9, description="[0, 0.9]")] = 0.10
    heading_band: Annotated[
        float, Strict(), Field(gt=0.0, description="[rad], > 0 (inf: no band)")
    ] = math.radians(45.0)
    heading_center: (
        Annotated[Float, Field(ge=-1e3, le=1e3, description="[rad], [-1000, 1000]")] | None
    ) = None
    roll_pitch_limit: Annotated[
        Float, Field(ge=1e-3, lt=math.pi / 2, description="[rad], [0.001, pi/2)")
    ] = math.radians(30.0)
    terminal_rest: bool = False
    weights: NLPWeights = Field(default_factory=NLPWeights)
    tol: Tolerance = 1e-6
    acceptable_tol: Tolerance = 1e-4
    constr_viol_tol: Tolerance = 1e-6
    max_iter: Annotated[Int, Field(ge=0, le=100_000, description="[0, 100000]")] = 500
    max_wall_time: Budget = math.inf
    mu_strategy: Literal["monotone", "adaptive"] = "adaptive"
    linear_solver: Literal["mumps", "ma27", "ma57", "ma77", "ma86", "ma97"] = "mumps"
    mu_min: Barrier = 1e-9
    warm_mu_init: Barrier = 1e-4
    warm_bound_push: Barrier = 1e-6
    mu_init: Barrier | None = None
    bound_push: Barrier | None = None
    guess_thrust: Literal["given", "centre"] = "given"
    print_level: Annotated[Int, Field(ge=0, le=12, description="[0, 12]")] = 0

    @field_validator("weights", mode="before")
    @classmethod
    def _weights(cls, value: Any) -> Any:
        return NLPWeights() if value is None else value

    @classmethod
    def from_mapping(cls: type[S], data: Mapping[str, Any] | S | None) -> S:
        """Settings from a mapping (unknown keys are errors), an instance, or ``None``."""
        return cls.parse(data)

    def updated(self: S, **changes: Any) -> S:
        """A validated copy with some fields changed (``None`` values are ignored)."""
        changes = {k: v for k, v in changes.items() if v is not None}
        return self.replaced(**changes) if changes else self

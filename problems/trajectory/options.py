"""Options of the trajectory NLP: what is fixed at build time, and what a solve may change.

Two frozen dataclasses, validated in their constructors (unknown keys are errors when
built from a mapping):

* :class:`NLPOptions` -- **build time**. They change the symbolic problem or the compiled
  code, so they are part of the solver-cache key: the transcription scheme, whether the
  thrust-rate rows exist, and how the stage functions are compiled.
* :class:`NLPSettings` -- **solve time**. Everything else: tolerances, bounds, objective
  weights, IPOPT settings. Changing them never rebuilds (bounds and weights are
  numbers passed to the built solver; IPOPT instances are cheap wrappers around the
  compiled functions and are made per setting).

:class:`NLPWeights` holds the objective weights (dimensionless multipliers of the
normalised terms documented in :mod:`problems.trajectory.transcription`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from models.errors import InvalidRequestError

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


def _from_mapping(cls: type, data: Mapping[str, Any], field_name: str) -> Any:
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InvalidRequestError(
            f"{field_name}: unknown key {unknown[0]!r}; allowed: {', '.join(sorted(names))}",
            field=f"{field_name}.{unknown[0]}",
        )
    return cls(**dict(data))


def _positive(value: Any, name: str, allow_zero: bool = False, allow_inf: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidRequestError(f"{name}: must be a number, got {value!r}", field=name)
    v = float(value)
    ok = (v >= 0.0 if allow_zero else v > 0.0) and (allow_inf or math.isfinite(v))
    if math.isnan(v) or not ok:
        rng = "[0, inf)" if allow_zero else "(0, inf)"
        raise InvalidRequestError(f"{name}: must be in {rng}, got {value!r}", field=name)
    return v


@dataclass(frozen=True)
class NLPOptions:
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
        The C compiler command and its flags (default ``gcc -O1``).
    solver
        NLP solver plugin (``"ipopt"``).
    """

    integrator: str = "trapezoidal"
    rate_constraints: bool = True
    jit: bool = True
    compiler: str = "gcc"
    compiler_flags: tuple[str, ...] = ("-O1",)
    solver: str = "ipopt"

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise InvalidRequestError(
                f"options.integrator: {self.integrator!r} is not one of {list(INTEGRATORS)}",
                field="options.integrator",
            )
        if self.solver not in SOLVERS:
            raise InvalidRequestError(
                f"options.solver: {self.solver!r} is not one of {list(SOLVERS)}",
                field="options.solver",
            )
        for name in ("rate_constraints", "jit"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidRequestError(
                    f"options.{name}: must be true or false, got {getattr(self, name)!r}",
                    field=f"options.{name}",
                )
        if not isinstance(self.compiler, str) or not self.compiler:
            raise InvalidRequestError(
                f"options.compiler: must be a command name, got {self.compiler!r}",
                field="options.compiler",
            )
        flags = self.compiler_flags
        if isinstance(flags, str) or not all(isinstance(f, str) for f in flags):
            raise InvalidRequestError(
                f"options.compiler_flags: must be a list of strings, got {flags!r}",
                field="options.compiler_flags",
            )
        object.__setattr__(self, "compiler_flags", tuple(flags))

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | NLPOptions | None) -> NLPOptions:
        """Options from a mapping (unknown keys are errors), an instance, or ``None``."""
        if data is None:
            return cls()
        if isinstance(data, NLPOptions):
            return data
        return _from_mapping(cls, data, "options")

    def key(self) -> dict[str, Any]:
        """JSON-able description used in the cache key."""
        d = asdict(self)
        d["compiler_flags"] = list(self.compiler_flags)
        return d


@dataclass(frozen=True)
class NLPWeights:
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

    acceleration: float = 1.0
    jerk: float = 0.01
    drag: float = 1.0
    effort: float = 1.0
    smoothness: float = 0.01
    velocity: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(
                self, f.name, _positive(getattr(self, f.name), f"weights.{f.name}", True)
            )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | NLPWeights | None) -> NLPWeights:
        if data is None:
            return cls()
        if isinstance(data, NLPWeights):
            return data
        return _from_mapping(cls, data, "weights")


@dataclass(frozen=True)
class NLPSettings:
    """Solve-time settings (never rebuild).

    Attributes
    ----------
    ee_tolerance
        Half-width ``tol`` [m] of the end-effector band ``|p_ee(q_k) - p_ref,k| <= tol`` at
        every node (per axis).
    roll_pitch_limit
        ``|roll|, |pitch| <= limit`` [rad] (keeps away from the ZYX Euler singularity).
    terminal_rest
        Impose ``w_N = 0`` and ``w_dot_N = 0``.
    weights
        :class:`NLPWeights`.
    tol, acceptable_tol, constr_viol_tol
        IPOPT tolerances (scaled NLP error; absolute constraint violation of the scaled
        rows).
    max_iter
        IPOPT iteration limit.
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
        Smallest barrier parameter. Raised from IPOPT's 1e-11 to 1e-9: a primal-dual
        warm start at a converged point otherwise lets the adaptive update drop to the
        floor at once and crawl (31 instead of 12 iterations measured at N = 200).
    warm_mu_init, warm_bound_push
        Barrier parameter and bound pushes of a primal-dual warm start.
    print_level
        IPOPT verbosity (0 silent).
    """

    ee_tolerance: float = 1e-3
    roll_pitch_limit: float = math.radians(30.0)
    terminal_rest: bool = False
    weights: NLPWeights = field(default_factory=NLPWeights)
    tol: float = 1e-6
    acceptable_tol: float = 1e-4
    constr_viol_tol: float = 1e-6
    max_iter: int = 500
    max_wall_time: float = math.inf
    mu_strategy: str = "adaptive"
    linear_solver: str = "mumps"
    mu_min: float = 1e-9
    warm_mu_init: float = 1e-4
    warm_bound_push: float = 1e-6
    print_level: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "ee_tolerance", _positive(self.ee_tolerance, "settings.ee_tolerance")
        )
        lim = _positive(self.roll_pitch_limit, "settings.roll_pitch_limit")
        if lim >= math.pi / 2:
            raise InvalidRequestError(
                f"settings.roll_pitch_limit: must be in (0, pi/2) rad, got {lim!r}",
                field="settings.roll_pitch_limit",
            )
        object.__setattr__(self, "roll_pitch_limit", lim)
        if not isinstance(self.terminal_rest, bool):
            raise InvalidRequestError(
                f"settings.terminal_rest: must be true or false, got {self.terminal_rest!r}",
                field="settings.terminal_rest",
            )
        object.__setattr__(self, "weights", NLPWeights.from_mapping(self.weights))
        for name in (
            "tol",
            "acceptable_tol",
            "constr_viol_tol",
            "mu_min",
            "warm_mu_init",
            "warm_bound_push",
        ):
            object.__setattr__(self, name, _positive(getattr(self, name), f"settings.{name}"))
        object.__setattr__(
            self,
            "max_wall_time",
            _positive(self.max_wall_time, "settings.max_wall_time", allow_inf=True),
        )
        for name in ("max_iter", "print_level"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < 0:
                raise InvalidRequestError(
                    f"settings.{name}: must be an integer >= 0, got {val!r}",
                    field=f"settings.{name}",
                )
        if self.linear_solver not in LINEAR_SOLVERS:
            raise InvalidRequestError(
                f"settings.linear_solver: {self.linear_solver!r} is not one of "
                f"{list(LINEAR_SOLVERS)}",
                field="settings.linear_solver",
            )
        if self.mu_strategy not in MU_STRATEGIES:
            raise InvalidRequestError(
                f"settings.mu_strategy: {self.mu_strategy!r} is not one of {list(MU_STRATEGIES)}",
                field="settings.mu_strategy",
            )

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | NLPSettings | None) -> NLPSettings:
        if data is None:
            return cls()
        if isinstance(data, NLPSettings):
            return data
        return _from_mapping(cls, data, "settings")

    def updated(self, **changes: Any) -> NLPSettings:
        """A copy with some fields changed (``None`` values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

"""``TrajectoryNLP``: the multiple-shooting trajectory optimisation ("udmp-nlp").

Build once per (robot, N, options), solve many times::

    nlp = TrajectoryNLP.build(robot, N=200)                  # cached in memory and on disk
    res = nlp.solve(t, ee_ref, q0, w0, masks=masks, limits=limits)
    res2 = nlp.solve(t, ee_ref2, q0, w0, masks=masks, warm_start=res)   # primal-dual warm start

What is decided where
---------------------
* :mod:`problems._nlp_transcription` -- the discretisation (node-based collocation with
  lifted accelerations and inverse-dynamics residuals; thrust continuous and piecewise
  linear, i.e. thrust *rate* piecewise constant) and the objective terms.
* :mod:`problems._nlp_layout` -- where each number lives in ``z``, ``g`` and ``P``
  (stage-wise ordering).
* :mod:`problems._nlp_assembly` -- the mapped stage functions and the hand-assembled
  exact gradient, Jacobian and Hessian given to IPOPT.
* :mod:`problems._nlp_compile` and :mod:`problems.solver_cache` -- compiled stage code,
  cached on disk (a second process loads it in well under a second).
* :mod:`problems._nlp_guess` and :mod:`problems._nlp_diagnosis` -- initial guesses, and
  the sentences explaining infeasible requests.

Everything that varies between requests is numbers: the reference (constraint bounds),
the initial state (fixed variables), fault masks and actuator limits (variable bounds),
the thrust-rate limits (row bounds), ``h`` and the objective weights (the parameter
vector). A new request never rebuilds; only a new ``N`` re-assembles (no recompiling:
the compiled stage functions do not depend on ``N``).

Conventions (``/work/shared/DESIGN.md``): ``q`` (N+1, 6+n), ``w`` body-frame
quasi-velocities, ``tau = E F``, SI units. ``F`` in the result is given per interval
``[t_k, t_k+1)`` as the interval mean of the piecewise-linear thrust (its exact impulse);
the node values are in ``F_nodes``.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
import threading
import time
import warnings
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

import models.dynamics as _dynamics_module
from models.dynamics import Dynamics
from models.errors import (
    InfeasibleProblemError,
    InvalidRequestError,
    PlanningTimeout,
    SolverError,
)
from models.modal import modal_analysis
from models.robot import Robot
from problems import _nlp_layout, _nlp_transcription
from problems._nlp_assembly import AssembledNLP, Block, assemble, make_ipopt
from problems._nlp_compile import compiler_available, load_functions, store_functions
from problems._nlp_diagnosis import Violation, check_authority, describe, violations
from problems._nlp_guess import NodeGuess, ik_guess, resample_guess
from problems._nlp_layout import NLPLayout
from problems._nlp_options import HSL_LIBRARY_ENV, NLPOptions, NLPSettings, NLPWeights
from problems._nlp_transcription import TERM_NAMES, scales, transcribe
from problems.solver_cache import SolverCache, default_cache

__all__ = [
    "NLPOptions",
    "NLPResult",
    "NLPSettings",
    "NLPWeights",
    "TrajectoryNLP",
    "interval_masks",
    "ipopt_options",
]

_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_TIMEOUT = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")
# IPOPT ended before (or outside) its iterations: never a statement about the request
_SETUP_FAILURES = (
    "Invalid_Option",
    "Invalid_Problem_Definition",
    "Not_Enough_Degrees_Of_Freedom",
    "Insufficient_Memory",
    "Internal_Error",
    "Unrecoverable_Exception",
    "NonIpopt_Exception_Thrown",
)
_EVAL_STATS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
_MAX_SOLVERS = 6  # distinct IPOPT settings whose idle instances are kept per built NLP


@functools.lru_cache(maxsize=1)
def _code_version() -> str:
    """Hash of the sources that define the compiled functions (cache invalidation)."""
    h = hashlib.sha256()
    for mod in (_nlp_transcription, _nlp_layout, _dynamics_module):
        h.update(Path(mod.__file__).read_bytes())
    return h.hexdigest()[:16]


def interval_masks(robot: Robot, faults: Any, t: np.ndarray) -> np.ndarray:
    """(N, p) health of every actuator over every whole interval ``[t_k, t_k+1)``.

    An actuator failing at ``t_f`` is 0 on every interval that ends after ``t_f``
    (``t_k+1 > t_f``), so the planned force is exactly zero from ``t_f`` on.
    """
    tt = np.asarray(t, dtype=float).ravel()
    mask = np.ones((tt.shape[0] - 1, robot.n_actuators))
    for idx, tf in robot.normalize_faults(faults):
        mask[tt[1:] > tf, idx] = 0.0
    return mask


@dataclass(frozen=True)
class NLPResult:
    """The outcome of :meth:`TrajectoryNLP.solve`.

    Attributes
    ----------
    status : IPOPT return status (``"Solve_Succeeded"``, ...).
    success : the solver converged (optimal or to its acceptable level).
    iterations : IPOPT iterations.
    build_time : seconds spent building or loading the NLP this result came from.
    solve_time : wall seconds of :meth:`TrajectoryNLP.solve` (guess + IPOPT + checks).
    ipopt_time : wall seconds inside IPOPT.
    eval_time : of ``ipopt_time``, the wall seconds spent evaluating the NLP's functions
        and derivatives (the rest is IPOPT's own work, mostly sparse factorisations).
    constraint_violation : largest violation of a constraint row (the rows are scaled:
        dynamics residuals by the generalised force capacity, positions in m).
    max_violations : per constraint group, the largest violation in physical units
        (``dynamics`` [N, N m], ``ee`` [m], ``defect`` [m, rad, m/s], ``rate`` [N/s]).
    objective : total objective; objective_terms : its weighted terms by name.
    t : (N+1,) [s]; q, w, w_dot : (N+1, 6+n); F : (N, p) interval means [N, N m];
    F_nodes : (N+1, p) node values of the piecewise-linear thrust; ee : (N+1, 3) NED [m];
    ee_error : (N+1, 3) ``ee - ee_ref`` [m].
    z, lam_x, lam_g : primal and dual vectors (for a warm start of the same NLP).
    warm_start : ``"primal-dual"``, ``"primal"`` or ``"none"`` (kinematic guess).
    diagnosis : worst violations at the returned point (empty when feasible).
    """

    status: str
    success: bool
    iterations: int
    build_time: float
    solve_time: float
    ipopt_time: float
    constraint_violation: float
    max_violations: dict
    objective: float
    objective_terms: dict
    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    F: np.ndarray
    F_nodes: np.ndarray
    ee: np.ndarray
    ee_error: np.ndarray
    z: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    warm_start: str = "none"
    diagnosis: tuple[Violation, ...] = ()
    n_z: int = 0
    n_g: int = 0
    layout_key: str = ""
    eval_time: float = 0.0

    def __post_init__(self) -> None:
        for name in (
            "t",
            "q",
            "w",
            "w_dot",
            "F",
            "F_nodes",
            "ee",
            "ee_error",
            "z",
            "lam_x",
            "lam_g",
        ):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def is_optimal(self) -> bool:
        """True if IPOPT reports an optimal solution (not just acceptable)."""
        return self.status == "Solve_Succeeded"

    def stats(self) -> dict:
        """JSON-able diagnostics (for ``Plan.stats``)."""
        return {
            "solver": "ipopt",
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "ipopt_time": self.ipopt_time,
            "eval_time": self.eval_time,
            "constraint_violation": self.constraint_violation,
            "max_violations": dict(self.max_violations),
            "objective": self.objective,
            "objective_terms": dict(self.objective_terms),
            "warm_start": self.warm_start,
            "max_ee_error": float(np.max(np.abs(self.ee_error))),
        }


def ipopt_options(
    settings: NLPSettings, *, warm: bool = False, remaining: float = math.inf
) -> dict:
    """The IPOPT options a solve uses (``warm``: primal-dual warm start; ``remaining``:
    wall-time budget [s]). Public so that benchmarks can give a reference the same."""
    st = settings
    opts: dict[str, Any] = {
        "print_level": st.print_level,
        "sb": "yes",
        "tol": st.tol,
        "acceptable_tol": st.acceptable_tol,
        "constr_viol_tol": st.constr_viol_tol,
        "max_iter": st.max_iter,
        "mu_strategy": st.mu_strategy,
        "mu_min": st.mu_min,
        "linear_solver": st.linear_solver,
    }
    if st.linear_solver == "mumps":
        opts.update(
            mumps_scaling=0,
            mumps_permuting_scaling=0,
            mumps_pivot_order=2,  # AMF: about 15 % faster factorisations than auto here
        )
    elif st.linear_solver.startswith("ma") and os.environ.get(HSL_LIBRARY_ENV):
        opts["hsllib"] = os.environ[HSL_LIBRARY_ENV]
    if math.isfinite(remaining):
        # two significant digits: a handful of IPOPT instances, not one per call
        opts["max_wall_time"] = float(f"{max(remaining, 1e-3):.2g}")
    if warm:
        opts.update(
            warm_start_init_point="yes",
            warm_start_bound_push=st.warm_bound_push,
            warm_start_bound_frac=st.warm_bound_push,
            warm_start_slack_bound_push=st.warm_bound_push,
            warm_start_slack_bound_frac=st.warm_bound_push,
            warm_start_mult_bound_push=st.warm_bound_push,
            mu_init=st.warm_mu_init,
        )
    return opts


class _Core:
    """What a build produces (kept in the solver cache): functions, layout, solvers."""

    def __init__(
        self,
        robot: Robot,
        dyn: Dynamics,
        layout: NLPLayout,
        options: NLPOptions,
        functions: dict[str, ca.Function],
        compiled: bool,
        meta: dict,
    ) -> None:
        self.robot = robot
        self.dyn = dyn
        self.layout = layout
        self.options = options
        self.compiled = compiled
        self.meta = meta
        self.F_scale, self.tau_scale = scales(robot)
        N = layout.N
        blocks = [
            Block(
                functions["node_value"],
                functions["node_jac"],
                functions["node_hess"],
                layout.node_block_index(),
                layout.node_row0(),
                layout.node_weights(),
            ),
            Block(
                functions["interval_value"],
                functions["interval_jac"],
                functions["interval_hess"],
                layout.interval_block_index(),
                layout.interval_row0(),
            ),
        ]
        self.nlp: AssembledNLP = assemble(layout.n_z, layout.n_p, layout.n_g, blocks)
        # drag normalisation: |D_i| of a motion of coordinate i alone at 0.5 m/s or rad/s
        q_home = np.asarray(robot.home_q, dtype=float)
        self.D_ref = np.array(
            [
                max(abs(float(dyn.drag_vector(q_home, 0.5 * np.eye(robot.n_dof)[i])[i])), 1e-6)
                for i in range(robot.n_dof)
            ]
        )
        modal = modal_analysis(robot)
        self.omega = np.full(robot.n_dof, modal.arm_frequency)
        self.omega[:6] = modal.vehicle_frequency
        self.lock = threading.Lock()
        self._solvers: OrderedDict[tuple, list[ca.Function]] = OrderedDict()  # idle
        self.layout_key = f"{meta.get('key', '')}:{N}"

    def checkout(self, ipopt_options: dict) -> tuple[tuple, ca.Function]:
        """An idle IPOPT instance for these options (made in milliseconds if none is idle).

        Instances are not shared between concurrent solves: each solve checks one out and
        :meth:`checkin` returns it, so requests to one built NLP solve in parallel (IPOPT
        releases the GIL) and the lock is held only for this bookkeeping.
        """
        key = tuple(sorted(ipopt_options.items()))
        with self.lock:
            idle = self._solvers.get(key)
            if idle:
                self._solvers.move_to_end(key)
                return key, idle.pop()
        return key, make_ipopt(self.nlp, ipopt_options)

    def checkin(self, key: tuple, solver: ca.Function) -> None:
        with self.lock:
            self._solvers.setdefault(key, []).append(solver)
            self._solvers.move_to_end(key)
            while len(self._solvers) > _MAX_SOLVERS:
                self._solvers.popitem(last=False)


def _as_array(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidRequestError(f"{name}: must be numeric, got {value!r}", field=name) from None
    if arr.shape != shape:
        raise InvalidRequestError(
            f"{name}: must have shape {list(shape)}, got {list(arr.shape)}", field=name
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidRequestError(f"{name}: has non-finite entries", field=name)
    return arr


class TrajectoryNLP:
    """A built multiple-shooting trajectory NLP for one robot and horizon ``N``.

    Use :meth:`build` (cached), then :meth:`solve` as often as needed. Solves on one
    instance are serialised by a lock (IPOPT and MUMPS are not re-entrant); use one
    process per concurrent solve.
    """

    def __init__(self, core: _Core, build_time: float, cache_hit: str) -> None:
        self._core = core
        self.build_time = float(build_time)
        self.cache_hit = cache_hit

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(
        cls,
        robot: Robot,
        N: int,
        options: NLPOptions | Mapping[str, Any] | None = None,
        *,
        cache: SolverCache | None = None,
    ) -> TrajectoryNLP:
        """Build (or fetch from the cache) the NLP for ``robot`` with ``N`` intervals.

        Parameters
        ----------
        robot
            The robot description (its fingerprint is part of the cache key).
        N
            Number of intervals (nodes ``0..N``), ``2 <= N <= 20000``.
        options
            :class:`NLPOptions` or a mapping of them (build-time options only).
        cache
            Where to look for and store the build; default :func:`default_cache`.

        The returned object's ``cache_hit`` is ``"memory"``, ``"disk"`` or ``"miss"`` and
        ``build_time`` the seconds this call took.
        """
        t0 = time.perf_counter()
        if isinstance(N, bool) or not isinstance(N, int | np.integer) or not 2 <= N <= 20000:
            raise InvalidRequestError(f"N: must be an integer in [2, 20000], got {N!r}", field="N")
        N = int(N)
        options = NLPOptions.from_mapping(options)
        cache = cache if cache is not None else default_cache()
        compile_code = options.jit and compiler_available(options.compiler)
        if options.jit and not compile_code:
            warnings.warn(
                f"TrajectoryNLP: C compiler {options.compiler!r} not found; using the "
                "interpreted (slower) CasADi functions",
                RuntimeWarning,
                stacklevel=2,
            )
        fkey = cache.make_key(
            {
                "kind": "trajectory-nlp/stage-functions",
                "robot": robot.fingerprint(),
                "options": options.key(),
                "compiled": compile_code,
                "code": _code_version(),
            }
        )
        mkey = f"{fkey}:N={N}"
        core = cache.get(mkey)
        if core is not None:
            return cls(core, time.perf_counter() - t0, "memory")
        with cache.key_lock(fkey):
            core = cache.get(mkey)
            if core is not None:
                return cls(core, time.perf_counter() - t0, "memory")
            dyn = Dynamics(robot)
            layout = NLPLayout(
                robot.n_dof,
                robot.n_actuators,
                N,
                options.integrator == "hermite-simpson",
                options.rate_constraints,
            )
            found = cache.entry(fkey)
            hit = "disk"
            if found is None:
                hit = "miss"

                def build_entry(folder: Path) -> dict:
                    t1 = time.perf_counter()
                    tr = transcribe(dyn, layout)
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
                        "kind": "trajectory-nlp/stage-functions",
                        "robot": robot.name,
                        "fingerprint": robot.fingerprint(),
                        "options": options.key(),
                        "compiled": compile_code,
                        "files": files,
                        "instructions": {f.name(): f.n_instructions() for f in funcs},
                        "symbolic_seconds": t_sym,
                        "compile_seconds": time.perf_counter() - t1 - t_sym,
                        "casadi": ca.__version__,
                    }

                found = cache.publish(fkey, build_entry)
            folder, meta = found
            functions = load_functions(folder, meta["files"])
            core = _Core(robot, dyn, layout, options, functions, bool(meta["compiled"]), meta)
            cache.put(mkey, core)
        return cls(core, time.perf_counter() - t0, hit)

    # ------------------------------------------------------------------ properties
    @property
    def robot(self) -> Robot:
        return self._core.robot

    @property
    def N(self) -> int:
        return self._core.layout.N

    @property
    def options(self) -> NLPOptions:
        return self._core.options

    @property
    def layout(self) -> NLPLayout:
        return self._core.layout

    @property
    def compiled(self) -> bool:
        """True if the stage functions run as compiled C code."""
        return self._core.compiled

    @property
    def dynamics(self) -> Dynamics:
        return self._core.dyn

    def __repr__(self) -> str:
        c = self._core
        return (
            f"TrajectoryNLP(robot={c.robot.name!r}, N={c.layout.N}, "
            f"integrator={c.options.integrator!r}, n_z={c.layout.n_z}, n_g={c.layout.n_g}, "
            f"compiled={c.compiled}, cache_hit={self.cache_hit!r})"
        )

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        t: np.ndarray,
        ee_ref: np.ndarray,
        q0: np.ndarray,
        w0: np.ndarray | None = None,
        masks: np.ndarray | None = None,
        limits: np.ndarray | Mapping[str, Any] | None = None,
        *,
        warm_start: Any = None,
        max_wall_time: float | None = None,
        max_iter: int | None = None,
        settings: NLPSettings | Mapping[str, Any] | None = None,
        rate_limits: np.ndarray | None = None,
        F_prev: np.ndarray | None = None,
    ) -> NLPResult:
        """Plan one trajectory.

        Parameters
        ----------
        t
            (N+1,) uniformly spaced node times [s].
        ee_ref
            (N+1, 3) end-effector reference at the nodes, NED [m]; ``ee_ref[0]`` must be
            within the tolerance of ``ee_position(q0)``.
        q0, w0
            Initial coordinates and quasi-velocities (6+n,) [m, rad, m/s, rad/s]
            (``w0`` default rest).
        masks
            (N, p) 0/1 health of each actuator per interval (see :func:`interval_masks`);
            default all healthy. Failed actuators are exactly zero on masked intervals.
        limits
            (p, 2) ``[min, max]`` per actuator [N, N m] or ``{name: [min, max]}``;
            default ``robot.actuator_limits``.
        warm_start
            ``None`` (kinematic guess), an :class:`NLPResult` of this NLP (primal-dual
            warm start), or any trajectory with ``t, q, w, w_dot, F`` (attributes or
            keys, e.g. a closed-form ``Plan``; primal only, resampled onto ``t``).
        max_wall_time
            Time budget [s] for this call (IPOPT gets what is left after the set-up);
            exceeding it raises :class:`~models.errors.PlanningTimeout`.
        max_iter
            IPOPT iteration limit (then ``success`` is False unless the point is
            infeasible, which raises).
        settings
            :class:`NLPSettings` (tolerance, roll/pitch limit, terminal rest, weights,
            IPOPT settings).
        rate_limits
            (p,) thrust-rate limits [N/s, N m/s] (``inf``: none; default none). Ignored
            at a fault transition (a failure is not a commanded change).
        F_prev
            (p,) actuator forces at ``t[0]`` (fixes the first node's thrust).

        Raises
        ------
        InvalidRequestError
            Malformed inputs (shapes, non-uniform ``t``, start state outside its bounds).
        InfeasibleProblemError
            The faults leave a direction without authority, or the solver ends at an
            infeasible point (the message names the worst constraints, the actuators at
            their bounds and the times).
        PlanningTimeout
            ``max_wall_time`` ran out (the partial result is in ``err.result``).
        SolverError
            IPOPT failed for another reason.
        """
        t_start = time.perf_counter()
        c = self._core
        lay, robot = c.layout, c.robot
        N, n, p = lay.N, robot.n_dof, robot.n_actuators
        st = NLPSettings.from_mapping(settings)
        st = st.updated(max_iter=max_iter)
        if max_wall_time is not None:
            st = st.updated(max_wall_time=float(max_wall_time))

        # ---- inputs
        t = _as_array(t, (N + 1,), "t")
        h = float(t[1] - t[0])
        if h <= 0 or np.max(np.abs(np.diff(t) - h)) > 1e-6 * max(1.0, abs(h)):
            raise InvalidRequestError(
                f"t: must be increasing with uniform spacing (h = {h:.6g} s), got spacing "
                f"in [{np.min(np.diff(t)):.6g}, {np.max(np.diff(t)):.6g}] s",
                field="t",
            )
        ee_ref = _as_array(ee_ref, (N + 1, 3), "ee_ref")
        q0 = _as_array(q0, (n,), "q0")
        w0 = np.zeros(n) if w0 is None else _as_array(w0, (n,), "w0")
        masks = np.ones((N, p)) if masks is None else _as_array(masks, (N, p), "masks")
        if np.any((masks != 0.0) & (masks != 1.0)):
            raise InvalidRequestError("masks: entries must be 0 or 1", field="masks")
        lim = self._limits(limits)
        rates = np.full(p, np.inf) if rate_limits is None else np.asarray(rate_limits, float)
        if rates.shape != (p,) or np.any(np.isnan(rates)) or np.any(rates <= 0):
            raise InvalidRequestError(
                f"rate_limits: must be {p} values in (0, inf] N/s, got {rate_limits!r}",
                field="rate_limits",
            )
        if np.any(np.isfinite(rates)) and not lay.rate_rows:
            raise InvalidRequestError(
                "rate_limits: this NLP was built with rate_constraints=False", field="rate_limits"
            )
        self._check_start(q0, ee_ref, st)
        check_authority(robot, masks, t)

        # ---- bounds, parameters, guess
        node_masks = np.ones((N + 1, p))
        node_masks[:-1] *= masks
        node_masks[1:] *= masks
        F_lo = lim[:, 0][None, :] * node_masks
        F_hi = lim[:, 1][None, :] * node_masks
        lbx, ubx = self._variable_bounds(q0, w0, F_lo, F_hi, st, F_prev)
        lbg, ubg = self._row_bounds(ee_ref, st, node_masks, rates, h)
        P = self._parameters(h, lim, st.weights)
        z0, lam_x0, lam_g0, kind = self._initial_point(
            warm_start, t, ee_ref, q0, w0, node_masks, F_lo, F_hi, st
        )
        z0 = np.clip(z0, lbx, ubx)

        # ---- IPOPT
        remaining = st.max_wall_time - (time.perf_counter() - t_start)
        if remaining <= 0:
            raise PlanningTimeout(
                f"max_wall_time: {st.max_wall_time:.3g} s spent before the solver started",
                field="max_wall_time",
            )
        ipopt = self._ipopt_options(st, warm=kind == "primal-dual", remaining=remaining)
        try:
            key, S = c.checkout(ipopt)
        except RuntimeError as exc:  # IPOPT refused its options while being made
            raise SolverError(
                f"IPOPT could not be set up: {str(exc).strip().splitlines()[-1]}", field="solver"
            ) from exc
        try:
            args = {"x0": z0, "p": P, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}
            if kind == "primal-dual":
                args.update(lam_x0=lam_x0, lam_g0=lam_g0)
            t_ip = time.perf_counter()
            sol = S(**args)
            ipopt_time = time.perf_counter() - t_ip
            stats = S.stats()
        finally:
            c.checkin(key, S)
        status = str(stats.get("return_status", "unknown"))
        iters = int(stats.get("iter_count", -1))
        if not 0 <= iters <= st.max_iter:
            iters = 0  # IPOPT stopped before its first iteration (the count is unset)
        if status == "Invalid_Option" and st.linear_solver != "mumps":
            where = os.environ.get(HSL_LIBRARY_ENV) or "IPOPT's default library name"
            raise SolverError(
                f"settings.linear_solver: IPOPT could not load {st.linear_solver!r} (HSL "
                f"solvers need a licensed HSL library; tried {where}, set {HSL_LIBRARY_ENV} "
                "to libhsl.so); 'mumps' always works",
                field="settings.linear_solver",
            )
        if status in _SETUP_FAILURES:
            raise SolverError(
                f"IPOPT could not start: {status} (a solver set-up problem, not a statement "
                "about the request)",
                field="solver",
            )
        z = np.asarray(sol["x"], dtype=float).ravel()
        eval_time = sum(float(stats.get(f"t_wall_{k}", 0.0)) for k in _EVAL_STATS)
        times = (ipopt_time, min(eval_time, ipopt_time), t_start)
        res = self._result(z, sol, P, t, ee_ref, lbg, ubg, F_lo, F_hi, status, iters, times, kind)

        # ---- outcome
        feasible = res.constraint_violation <= max(10 * st.constr_viol_tol, 1e-5)
        if status in _SUCCESS:
            return res
        if status in _TIMEOUT:
            err = PlanningTimeout(
                f"max_wall_time: IPOPT stopped after {iters} iterations and {ipopt_time:.3g} s "
                f"(budget {st.max_wall_time:.3g} s); constraint violation "
                f"{res.constraint_violation:.3g}",
                field="max_wall_time",
            )
            err.result = res  # type: ignore[attr-defined]
            raise err
        if status == "Maximum_Iterations_Exceeded":
            if feasible:
                return res
            err = SolverError(
                f"max_iter: IPOPT reached its iteration limit ({iters}) at an infeasible point: "
                f"{describe(list(res.diagnosis))}",
                field="max_iter",
            )
            err.result = res  # type: ignore[attr-defined]
            raise err
        if not feasible:
            worst = res.diagnosis[0] if res.diagnosis else None
            fld = "request"
            if worst is not None:
                fld = {"ee": "ee_ref", "rate": "rate_limits"}.get(worst.group, fld)
                if worst.group in ("id", "id_mid") or (worst.saturated and fld == "request"):
                    fld = "actuator_limits"
            err = InfeasibleProblemError(
                f"the request cannot be met (IPOPT: {status} after {iters} iterations): "
                f"{describe(list(res.diagnosis))}",
                field=fld,
            )
            err.result = res  # type: ignore[attr-defined]
            raise err
        err = SolverError(f"IPOPT failed: {status} after {iters} iterations", field="solver")
        err.result = res  # type: ignore[attr-defined]
        raise err

    # ------------------------------------------------------------------ helpers
    def _limits(self, limits: Any) -> np.ndarray:
        robot = self._core.robot
        if limits is None:
            return np.array(robot.actuator_limits, dtype=float)
        if isinstance(limits, Mapping):
            return np.array(robot.with_actuator_limits(limits).actuator_limits, dtype=float)
        lim = _as_array(limits, (robot.n_actuators, 2), "limits")
        bad = np.flatnonzero(lim[:, 0] > lim[:, 1])
        if bad.size:
            j = int(bad[0])
            raise InvalidRequestError(
                f"limits[{j}] ({robot.actuator_names[j]}): min {lim[j, 0]:g} > max {lim[j, 1]:g}",
                field=f"limits[{j}]",
            )
        return lim

    def _check_start(self, q0: np.ndarray, ee_ref: np.ndarray, st: NLPSettings) -> None:
        robot, dyn = self._core.robot, self._core.dyn
        jl = np.asarray(robot.joint_limits)
        for i in range(robot.n_joints):
            if not jl[i, 0] <= q0[6 + i] <= jl[i, 1]:
                raise InvalidRequestError(
                    f"q0[{6 + i}] ({robot.dof_names[6 + i]}): {q0[6 + i]:.4g} rad is outside "
                    f"the joint limits [{jl[i, 0]:.4g}, {jl[i, 1]:.4g}] rad",
                    field=f"q0[{6 + i}]",
                )
        for i, name in ((3, "roll"), (4, "pitch")):
            if abs(q0[i]) > st.roll_pitch_limit:
                raise InvalidRequestError(
                    f"q0[{i}] ({name}): {q0[i]:.4g} rad is outside [-{st.roll_pitch_limit:.4g}, "
                    f"{st.roll_pitch_limit:.4g}] rad (settings.roll_pitch_limit)",
                    field=f"q0[{i}]",
                )
        err = float(np.max(np.abs(dyn.ee_position(q0) - ee_ref[0])))
        if err > st.ee_tolerance:
            raise InvalidRequestError(
                f"ee_ref[0]: is {err:.4g} m from the end-effector position of q0, more than "
                f"the tolerance {st.ee_tolerance:.3g} m (anchor the task at "
                f"dynamics.ee_position(q0))",
                field="ee_ref",
            )

    def _variable_bounds(self, q0, w0, F_lo, F_hi, st: NLPSettings, F_prev):
        c = self._core
        lay, robot = c.layout, c.robot
        lbx = np.full(lay.n_z, -np.inf)
        ubx = np.full(lay.n_z, np.inf)
        jl = np.asarray(robot.joint_limits)
        qs = [lay.node_index("q")] + ([lay.mid_index("q")] if lay.midpoints else [])
        for Q in qs:
            lbx[Q[:, 3:5]], ubx[Q[:, 3:5]] = -st.roll_pitch_limit, st.roll_pitch_limit
            lbx[Q[:, 6:]], ubx[Q[:, 6:]] = jl[:, 0], jl[:, 1]
        Fi = lay.node_index("f")
        lbx[Fi] = F_lo / c.F_scale
        ubx[Fi] = F_hi / c.F_scale
        Q, W, A = lay.node_index("q"), lay.node_index("w"), lay.node_index("a")
        lbx[Q[0]] = ubx[Q[0]] = q0
        lbx[W[0]] = ubx[W[0]] = w0
        if F_prev is not None:
            Fp = _as_array(F_prev, (robot.n_actuators,), "F_prev")
            f0 = np.clip(Fp, F_lo[0], F_hi[0]) / c.F_scale
            lbx[Fi[0]] = ubx[Fi[0]] = f0
        if st.terminal_rest:
            lbx[W[-1]] = ubx[W[-1]] = 0.0
            lbx[A[-1]] = ubx[A[-1]] = 0.0
        return lbx, ubx

    def _row_bounds(self, ee_ref, st: NLPSettings, node_masks, rates, h):
        c = self._core
        lay = c.layout
        lbg = np.zeros(lay.n_g)
        ubg = np.zeros(lay.n_g)
        EE = lay.node_rows("ee")
        lbg[EE] = ee_ref - st.ee_tolerance
        ubg[EE] = ee_ref + st.ee_tolerance
        lbg[EE[0]], ubg[EE[0]] = -np.inf, np.inf  # q0 is fixed (checked beforehand)
        if lay.rate_rows:
            R = lay.interval_rows("rate")
            bound = np.broadcast_to(rates * h / c.F_scale, R.shape).copy()
            bound[node_masks[1:] != node_masks[:-1]] = np.inf  # fault transitions
            lbg[R], ubg[R] = -bound, bound
        return lbg, ubg

    def _parameters(self, h: float, lim: np.ndarray, wt: NLPWeights) -> np.ndarray:
        c = self._core
        sl = c.layout.p_slices
        P = np.zeros(c.layout.n_p)
        F_max = np.maximum(np.abs(lim).max(axis=1), 1e-9)
        ratio2 = (c.F_scale / F_max) ** 2
        P[sl["h"]] = h
        P[sl["c_acc"]] = wt.acceleration / c.omega**4
        P[sl["c_jerk"]] = wt.jerk / c.omega[:6] ** 6
        P[sl["c_drag"]] = wt.drag * (c.tau_scale / c.D_ref) ** 2
        P[sl["c_effort"]] = wt.effort * ratio2
        P[sl["c_smooth"]] = wt.smoothness * ratio2  # times (1 s)^2
        P[sl["c_vel"]] = wt.velocity / c.omega**2
        return P

    def _initial_point(self, warm, t, ee_ref, q0, w0, node_masks, F_lo, F_hi, st: NLPSettings):
        c = self._core
        lay = c.layout
        if (
            isinstance(warm, NLPResult)
            and warm.layout_key == c.layout_key
            and (warm.z.shape == (lay.n_z,))
        ):
            return np.array(warm.z), np.array(warm.lam_x), np.array(warm.lam_g), "primal-dual"
        if warm is None:
            guess = ik_guess(c.dyn, t, ee_ref, q0, w0, node_masks, F_lo, F_hi, st.roll_pitch_limit)
            kind = "none"
        else:
            if isinstance(warm, NLPResult):
                src = {
                    "t": warm.t,
                    "q": warm.q,
                    "w": warm.w,
                    "w_dot": warm.w_dot,
                    "F": warm.F_nodes,
                }
            elif isinstance(warm, Mapping):
                src = warm
            else:
                src = {k: getattr(warm, k, None) for k in ("t", "q", "w", "w_dot", "F")}
            missing = [k for k in ("t", "q", "w", "w_dot", "F") if src.get(k) is None]
            if missing:
                raise InvalidRequestError(
                    f"warm_start: needs t, q, w, w_dot and F; missing {missing}", field="warm_start"
                )
            guess = resample_guess(t, src["t"], src["q"], src["w"], src["w_dot"], src["F"])
            kind = "primal"
        return self._pack(guess), None, None, kind

    def _pack(self, g: NodeGuess) -> np.ndarray:
        c = self._core
        lay = c.layout
        z = np.zeros(lay.n_z)
        z[lay.node_index("q")] = g.q
        z[lay.node_index("w")] = g.w
        z[lay.node_index("a")] = g.a
        z[lay.node_index("f")] = g.F / c.F_scale
        if lay.midpoints:
            z[lay.mid_index("q")] = 0.5 * (g.q[:-1] + g.q[1:])
            z[lay.mid_index("w")] = 0.5 * (g.w[:-1] + g.w[1:])
            z[lay.mid_index("a")] = 0.5 * (g.a[:-1] + g.a[1:])
        return z

    def _ipopt_options(self, st: NLPSettings, warm: bool, remaining: float) -> dict:
        return ipopt_options(st, warm=warm, remaining=remaining)

    def _result(
        self, z, sol, P, t, ee_ref, lbg, ubg, F_lo, F_hi, status, iters, times, kind
    ) -> NLPResult:
        """``times`` = (IPOPT wall time, of it evaluations, ``perf_counter`` at the start) [s]."""
        ipopt_time, eval_time, t_start = times
        c = self._core
        lay, robot = c.layout, c.robot
        q = z[lay.node_index("q")]
        w = z[lay.node_index("w")]
        a = z[lay.node_index("a")]
        F_nodes = np.clip(z[lay.node_index("f")] * c.F_scale, F_lo, F_hi)
        F = 0.5 * (F_nodes[:-1] + F_nodes[1:])
        f_val, g_val = c.nlp.nlp(z, P)
        g = np.asarray(g_val, dtype=float).ravel()
        terms = np.asarray(c.nlp.terms(z, P), dtype=float).ravel()
        over = np.maximum(g - ubg, 0.0) + np.maximum(lbg - g, 0.0)
        over[~np.isfinite(over)] = 0.0
        groups = {
            "dynamics": ["id"] + (["id_mid"] if lay.midpoints else []),
            "ee": ["ee"],
            "defect": ["defect_q", "defect_w"]
            + (["interp_q", "interp_w"] if lay.midpoints else []),
            "rate": ["rate"] if lay.rate_rows else [],
        }
        max_v = {}
        for gname, names in groups.items():
            vals = [0.0]
            for nm in names:
                rows = lay.node_rows(nm) if nm in ("id", "ee") else lay.interval_rows(nm)
                v = over[rows]
                if nm in ("id", "id_mid"):
                    v = v * c.tau_scale[None, :]
                elif nm == "rate":
                    v = v * c.F_scale[None, :] / float(t[1] - t[0])
                vals.append(float(np.max(v)) if v.size else 0.0)
            max_v[gname] = max(vals)
        viol = violations(robot, lay, t, g, lbg, ubg, F_nodes, F_lo, F_hi, c.tau_scale, c.F_scale)
        ee = c.dyn.ee_position(q)
        return NLPResult(
            status=status,
            success=status in _SUCCESS,
            iterations=iters,
            build_time=self.build_time,
            solve_time=time.perf_counter() - t_start,
            ipopt_time=ipopt_time,
            constraint_violation=float(np.max(over)) if over.size else 0.0,
            max_violations=max_v,
            objective=float(f_val),
            objective_terms={k: float(v) for k, v in zip(TERM_NAMES, terms)},
            t=t,
            q=q,
            w=w,
            w_dot=a,
            F=F,
            F_nodes=F_nodes,
            ee=ee,
            ee_error=ee - ee_ref,
            z=z,
            lam_x=np.asarray(sol["lam_x"], dtype=float).ravel(),
            lam_g=np.asarray(sol["lam_g"], dtype=float).ravel(),
            warm_start=kind,
            diagnosis=tuple(viol),
            n_z=lay.n_z,
            n_g=lay.n_g,
            layout_key=c.layout_key,
            eval_time=eval_time,
        )

"""IPOPT for the trajectory NLP: its options, and one call.

* :func:`ipopt_options` -- the options a solve uses (public: benchmarks give a
  reference NLP the very same ones).
* :func:`run_ipopt` -- one call of a checked-out IPOPT instance; failures to set IPOPT
  up (bad options, a missing HSL library) are :class:`~models.errors.SolverError`\\ s
  naming the setting, never statements about the request. What the other statuses mean
  for the request is decided in :mod:`problems.trajectory.outcome`.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from models.errors import SolverError
from problems.trajectory.options import HSL_LIBRARY_ENV, NLPSettings

if TYPE_CHECKING:
    from problems.trajectory.bounds import Bounds
    from problems.trajectory.built import BuiltNLP

__all__ = ["MUMPS_MEM_PERCENT", "SUCCESS", "TIMEOUT", "IpoptRun", "ipopt_options", "run_ipopt"]

SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: MUMPS's workspace above its own estimate [%] (IPOPT's default is 1000). Every
#: factorisation allocates the workspace afresh, and glibc hands a block that large back
#: to the system when it is freed, so the next factorisation faults it in again,
#: zero-filled. Measured on the paper robot at N = 200 (cold, no faults): 570,000 minor
#: page faults and 1.5 s of system time at 1000 %, 37,000 and 0.24 s at 100 %; cold
#: solves 13-28 % faster (``benchmarks/nlp.py``, N = 200) with the same iterates. Should
#: MUMPS run short (pivoting beyond its estimate), IPOPT doubles the percentage and
#: factorises again.
MUMPS_MEM_PERCENT = 100
TIMEOUT = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")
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
            mumps_mem_percent=MUMPS_MEM_PERCENT,
        )
    elif st.linear_solver.startswith("ma") and os.environ.get(HSL_LIBRARY_ENV):
        opts["hsllib"] = os.environ[HSL_LIBRARY_ENV]
    if math.isfinite(remaining):
        # two significant digits: a handful of IPOPT instances, not one per call
        opts["max_wall_time"] = float(f"{max(remaining, 1e-3):.2g}")
    if not warm and st.mu_init is not None:
        opts["mu_init"] = st.mu_init
    if not warm and st.bound_push is not None:
        opts.update(bound_push=st.bound_push, bound_frac=st.bound_push)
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


@dataclass(frozen=True)
class IpoptRun:
    """What one IPOPT call returned.

    ``z, lam_x, lam_g`` primal and dual vectors; ``status`` IPOPT's return status;
    ``iterations``; ``ipopt_time`` wall seconds inside IPOPT and ``eval_time`` the part
    of it spent evaluating the NLP's functions and derivatives [s].
    """

    z: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    status: str
    iterations: int
    ipopt_time: float
    eval_time: float


def run_ipopt(
    core: BuiltNLP,
    options: dict,
    z0: np.ndarray,
    bounds: Bounds,
    settings: NLPSettings,
    duals: tuple[np.ndarray, np.ndarray] | None = None,
) -> IpoptRun:
    """Solve once from ``z0`` (and ``duals = (lam_x, lam_g)`` for a primal-dual warm
    start) with an IPOPT instance for ``options`` checked out of ``core``.

    Raises
    ------
    SolverError
        IPOPT could not be set up or could not start (``field`` names the setting:
        ``settings.linear_solver`` for a missing HSL library, else ``solver``).
    """
    try:
        engine, key, S = core.checkout(options)
    except RuntimeError as exc:  # IPOPT refused its options while being made
        raise SolverError(
            f"IPOPT could not be set up: {str(exc).strip().splitlines()[-1]}", field="solver"
        ) from exc
    try:
        b = bounds
        args = {"x0": z0, "p": b.P, "lbx": b.lbx, "ubx": b.ubx, "lbg": b.lbg, "ubg": b.ubg}
        if duals is not None:
            args.update(lam_x0=duals[0], lam_g0=duals[1])
        t_ip = time.perf_counter()
        sol = S(**args)
        ipopt_time = time.perf_counter() - t_ip
        stats = S.stats()
    finally:
        core.checkin(engine, key, S)
    status = str(stats.get("return_status", "unknown"))
    iters = int(stats.get("iter_count", -1))
    if not 0 <= iters <= settings.max_iter:
        iters = 0  # IPOPT stopped before its first iteration (the count is unset)
    _check_started(status, settings)
    eval_time = sum(float(stats.get(f"t_wall_{k}", 0.0)) for k in _EVAL_STATS)
    return IpoptRun(
        z=np.asarray(sol["x"], dtype=float).ravel(),
        lam_x=np.asarray(sol["lam_x"], dtype=float).ravel(),
        lam_g=np.asarray(sol["lam_g"], dtype=float).ravel(),
        status=status,
        iterations=iters,
        ipopt_time=ipopt_time,
        eval_time=min(eval_time, ipopt_time),
    )


def _check_started(status: str, settings: NLPSettings) -> None:
    """Raise if ``status`` says IPOPT never got to iterate (a set-up problem)."""
    if status == "Invalid_Option" and settings.linear_solver != "mumps":
        where = os.environ.get(HSL_LIBRARY_ENV) or "IPOPT's default library name"
        raise SolverError(
            f"settings.linear_solver: IPOPT could not load {settings.linear_solver!r} (HSL "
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

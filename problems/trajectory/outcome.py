"""What a solve's end amounts to: the result, or the error IPOPT's status and the
returned point mean for the request (raised with the result as ``err.result``)."""

from __future__ import annotations

from models.errors import InfeasibleProblemError, PlanningTimeout, SolverError
from problems.trajectory.diagnosis import describe
from problems.trajectory.ipopt import SUCCESS, TIMEOUT
from problems.trajectory.options import NLPSettings
from problems.trajectory.result import NLPResult

__all__ = ["outcome"]


def outcome(res: NLPResult, settings: NLPSettings) -> NLPResult:
    """``res`` if IPOPT succeeded (or stopped at its iteration limit at a feasible point),
    else the error it amounts to, raised with the result (``err.result``).

    Raises
    ------
    PlanningTimeout
        The wall-time budget ran out.
    SolverError
        The iteration limit at an infeasible point, or another IPOPT failure.
    InfeasibleProblemError
        IPOPT ended at an infeasible point; ``field`` names the worst constraint's
        input (``ee_ref``, ``rate_limits``, ``actuator_limits``) or ``request``.
    """
    st, status, iters = settings, res.status, res.iterations
    if status in SUCCESS:
        return res
    feasible = res.constraint_violation <= max(10 * st.constr_viol_tol, 1e-5)
    if status in TIMEOUT:
        raise PlanningTimeout(
            f"max_wall_time: IPOPT stopped after {iters} iterations and {res.ipopt_time:.3g} "
            f"s (budget {st.max_wall_time:.3g} s); constraint violation "
            f"{res.constraint_violation:.3g}",
            field="max_wall_time",
            result=res,
        )
    if status == "Maximum_Iterations_Exceeded":
        if feasible:
            return res
        raise SolverError(
            f"max_iter: IPOPT reached its iteration limit ({iters}) at an infeasible point: "
            f"{describe(list(res.diagnosis))}",
            field="max_iter",
            result=res,
        )
    if not feasible:
        raise InfeasibleProblemError(
            f"the request cannot be met (IPOPT: {status} after {iters} iterations): "
            f"{describe(list(res.diagnosis))}",
            field=_infeasible_field(res),
            result=res,
        )
    raise SolverError(
        f"IPOPT failed: {status} after {iters} iterations", field="solver", result=res
    )


def _infeasible_field(res: NLPResult) -> str:
    """The input to blame for the worst violation at ``res``."""
    worst = res.diagnosis[0] if res.diagnosis else None
    fld = "request"
    if worst is not None:
        fld = {"ee": "ee_ref", "rate": "rate_limits", "clear": "environment"}.get(worst.group, fld)
        if worst.group in ("id", "id_mid") or (worst.saturated and fld == "request"):
            fld = "actuator_limits"
    return fld

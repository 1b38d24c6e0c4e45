"""Backends through qpsolvers: one ``qpsolvers.Problem`` per step, ``solve_problem``.

``AllocationQP(..., backend="qpsolvers:<name>")`` reaches any solver that
``qpsolvers.available_solvers`` lists; the ``"quadprog"`` backend is this one with
quadprog. Stateless: every step builds its problem and solves it from scratch, which
suits solvers without a warm start (quadprog) and trying solvers out. The per-step hot
path stays on the direct, warm-started backends (``"osqp"``, ``"daqp"``): OSQP through
``solve_problem`` sets itself up again every call (measured 1260 us a step against 74 us
direct, 9 x 11 problem).

The problem, in the variables ``y = [F_free (nf), a (k), z (m)]``::

    min  1/2 y^T diag(h) y - c a
    s.t. [E_free, -u, sigma I] y = b
         -y_i <= -lo_i,  y_i <= hi_i     for the nf + k bounded variables (F_free, a)

with ``b = tau - E_fixed F_fixed`` (slack mode) or ``-E_fixed F_fixed`` (scale mode).
Actuators with ``lo == hi`` (failed ones, at 0) are fixed and removed, their columns
moved to the right-hand side: quadprog reports "constraints are inconsistent" for
``lb = ub``, and the elimination is exact for every solver. The bounds are rows of
``G`` rather than qpsolvers' ``lb``/``ub``: the slack variables are free, and solvers
without box constraints would turn ``lb``/``ub`` into rows for every variable, infinite
ones included. The slack is scaled (``sigma = 1/sqrt(rho)``, Hessian entry 1), which
Cholesky-based solvers need (see :mod:`~problems.allocation.backends.base`).

Tolerance and iteration limit reach the solvers whose settings are known here
(``_SETTINGS``); ``backend_options`` go to ``solve_problem`` unchanged for any solver.
ADMM solvers (``qpsolvers:osqp``) stop on residuals relative to the slack weight and
are not exact at ``slack_weight = 1e8``: the direct ``"osqp"`` backend handles that.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import qpsolvers
import scipy.sparse as sp
from numpy.typing import NDArray

from models.errors import UnknownNameError

from .base import FIXED_TOL, Backend, QPData, RawSolution

__all__ = ["QpsolversBackend"]

#: solver -> its settings for (tolerance, iteration limit)
_SETTINGS: dict[str, Callable[[float, int], dict[str, Any]]] = {
    "quadprog": lambda eps, max_iter: {},
    "daqp": lambda eps, max_iter: {"primal_tol": eps, "iter_limit": max_iter},
    "osqp": lambda eps, max_iter: {"eps_abs": eps, "eps_rel": eps, "max_iter": max_iter},
}


def _iterations(solution: qpsolvers.Solution) -> int:
    """The iteration count a solver left in ``solution.extras`` (0 if none)."""
    extras = solution.extras or {}
    if "iterations" in extras:  # quadprog: [iterations, constraints dropped]
        return int(np.ravel(extras["iterations"])[0])
    info = extras.get("info")
    return int(getattr(info, "iter", 0) or 0)


class QpsolversBackend(Backend):
    """Any solver of ``qpsolvers.available_solvers``, rebuilt every step."""

    name: ClassVar[str] = "qpsolvers"
    package: ClassVar[str] = "qpsolvers"
    scaled_slack: ClassVar[bool] = True
    #: The qpsolvers name of the solver (set by :meth:`for_solver`).
    solver: ClassVar[str] = ""

    @classmethod
    def for_solver(cls, solver: str) -> type[QpsolversBackend]:
        """The backend class for ``solver``, registered as ``"qpsolvers:<solver>"``.

        Raises
        ------
        UnknownNameError
            ``solver`` is not in ``qpsolvers.available_solvers`` (the message lists them).
        """
        if solver not in qpsolvers.available_solvers:
            raise UnknownNameError(
                f"backend: qpsolvers has no installed solver {solver!r}; available: "
                f"{[f'qpsolvers:{s}' for s in qpsolvers.available_solvers]}",
                field="backend",
            )
        attrs = {"name": f"qpsolvers:{solver}", "solver": solver, "__doc__": cls.__doc__}
        return type(f"QpsolversBackend[{solver}]", (cls,), attrs)

    def __init__(self, data: QPData) -> None:
        super().__init__(data)
        if not self.solver:
            raise UnknownNameError(
                "backend: name a qpsolvers solver, 'qpsolvers:<name>'", field="backend"
            )
        self._h = data.hessian_diagonal(self.scaled_slack)
        self._k = int(data.scale_mode)
        self._sigma = data.sigma(self.scaled_slack)
        self._dense = self.solver in qpsolvers.dense_solvers
        settings = _SETTINGS.get(self.solver, lambda eps, max_iter: {})
        self._settings = {**settings(data.eps, data.max_iter), **data.options}

    def _problem(
        self, tau: NDArray, lo: NDArray, hi: NDArray, gain: float, a_max: float
    ) -> tuple[qpsolvers.Problem, NDArray[np.intp], NDArray[np.float64]]:
        """The step's problem, the free actuators and the forces with the fixed ones set."""
        d = self.data
        m, p, k = d.m, d.p, self._k
        fixed = hi - lo <= FIXED_TOL
        free = np.flatnonzero(~fixed)
        nf = free.size
        F = np.where(fixed, lo, 0.0)
        cols = [d.E[:, free]]
        if k:
            cols.append(-tau[:, None])
        cols.append(self._sigma * np.eye(m))
        A = np.hstack(cols)  # (m, n_y)
        b = np.broadcast_to((0.0 if k else tau) - d.E[:, fixed] @ F[fixed], (m,))
        n_y, n_b = nf + k + m, nf + k
        P = np.diag(np.concatenate([self._h[free], self._h[p : p + k], self._h[p + k :]]))
        q = np.zeros(n_y)
        if k:
            q[nf] = -gain
        Ib = np.eye(n_b, n_y)
        G = np.vstack([-Ib, Ib])
        h = np.concatenate([-lo[free], [0.0] * k, hi[free], [a_max] * k])
        if not self._dense:
            P, A, G = sp.csc_matrix(P), sp.csc_matrix(A), sp.csc_matrix(G)
        return qpsolvers.Problem(P, q, G, h, A, np.array(b)), free, F

    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        problem, free, F = self._problem(tau, lo, hi, gain, a_max)
        label = f"qpsolvers {self.solver}"
        try:
            sol = qpsolvers.solve_problem(problem, solver=self.solver, **self._settings)
        except (qpsolvers.QPError, ValueError) as e:
            return RawSolution(None, 0.0, "failed", 0, f"{label}: {e}")
        if not sol.found or sol.x is None or not np.all(np.isfinite(sol.x)):
            return RawSolution(None, 0.0, "failed", _iterations(sol), f"{label}: not solved")
        y = np.asarray(sol.x, dtype=np.float64)
        F[free] = y[: free.size]
        a = float(y[free.size]) if self._k else 0.0
        return RawSolution(F, a, "optimal", _iterations(sol), f"{label} solved")

"""quadprog backend (Goldfarb-Idnani dual active set, dense, no warm start).

quadprog form ``min 1/2 x^T G x - a^T x  s.t.  C^T x >= b`` (the first ``meq``
constraints are equalities). quadprog reports "constraints are inconsistent" for
``lb = ub`` (e.g. a failed actuator at 0), so every actuator with ``lo == hi`` is
removed: its column of ``E`` times its fixed value moves to the right-hand side.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from models.errors import SolverError

from .base import FIXED_TOL, Backend, QPData, RawSolution

try:
    import quadprog
except ImportError:
    quadprog = None


class QuadprogBackend(Backend):
    """quadprog, rebuilt every step (it has no warm start)."""

    name: ClassVar[str] = "quadprog"
    package: ClassVar[str] = "quadprog"
    scaled_slack: ClassVar[bool] = True

    def __init__(self, data: QPData) -> None:
        super().__init__(data)
        if quadprog is None:
            raise SolverError(
                "backend 'quadprog' needs the quadprog package: pip install quadprog",
                field="backend",
            )
        self._h = data.hessian_diagonal(self.scaled_slack)
        self._k = int(data.scale_mode)

    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        d = self.data
        m, p, k = d.m, d.p, self._k
        fixed = hi - lo <= FIXED_TOL
        free = np.flatnonzero(~fixed)
        nf = free.size
        F = np.where(fixed, lo, 0.0)
        # Variables y = [F_free (nf), a (k), z (m)].
        cols = [d.E[:, free]]
        if k:
            cols.append(-tau[:, None])
        cols.append(d.sigma(self.scaled_slack) * np.eye(m))
        Aeq = np.hstack(cols)  # (m, n_y)
        rhs = (0.0 if k else tau) - d.E[:, fixed] @ F[fixed]
        n_y = nf + k + m
        G = np.diag(np.concatenate([self._h[free], self._h[p : p + k], self._h[p + k :]]))
        a = np.zeros(n_y)
        if k:
            a[nf] = gain
        n_b = nf + k
        Ib = np.eye(n_b, n_y)
        C = np.vstack([Aeq, Ib, -Ib]).T  # (n_y, m + 2 n_b)
        lb = np.concatenate([lo[free], [0.0] * k])
        ub = np.concatenate([hi[free], [a_max] * k])
        b = np.concatenate([np.broadcast_to(rhs, (m,)), lb, -ub])
        try:
            y, _f, _xu, iters, _lag, _act = quadprog.solve_qp(G, a, C, b, m)
        except ValueError as e:
            return RawSolution(None, 0.0, "failed", 0, f"quadprog: {e}")
        F[free] = y[:nf]
        a = float(y[nf]) if k else 0.0
        return RawSolution(F, a, "optimal", int(iters[0]), "quadprog solved")

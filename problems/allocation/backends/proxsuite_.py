"""ProxQP backend (proxsuite, dense, box constraints; optional, not a dependency).

Its default ``slack_weight`` is 1e4 (relative equality error ~1e-4 when ``tau`` is
reachable): with the 1e8 of the other backends ProxQP's augmented Lagrangian took
about 10^4 iterations, or hit the iteration limit, whenever a bound was active.

ProxQP form ``min 1/2 x^T H x + g^T x  s.t.  A x = b,  l_box <= x <= u_box`` with
``A = [E, -u, sigma I]``. Warm start from the previous result is switched on only after
the first solve (proxsuite 0.8.0 can crash when it is set before one).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from models.errors import SolverError

from .base import INFINITY, Backend, QPData, RawSolution

try:
    import proxsuite
except ImportError:
    proxsuite = None


class ProxsuiteBackend(Backend):
    """proxsuite.proxqp.dense.QP with box constraints."""

    name: ClassVar[str] = "proxsuite"
    package: ClassVar[str] = "proxsuite"
    scaled_slack: ClassVar[bool] = False
    #: ProxQP needs thousands of iterations once a bound is active with 1e8 (measured:
    #: 10^4 iterations, or none converging); with 1e4 it takes 5-20.
    default_slack_weight: ClassVar[float] = 1e4

    def __init__(self, data: QPData) -> None:
        super().__init__(data)
        if proxsuite is None:
            raise SolverError(
                "backend 'proxsuite' needs the proxsuite package: pip install proxsuite",
                field="backend",
            )
        m, p, n = data.m, data.p, data.n
        k = int(data.scale_mode)
        self._m, self._p, self._k = m, p, k
        self._H = np.diag(data.hessian_diagonal(self.scaled_slack))
        self._g = np.zeros(n)
        self._A = data.equality_matrix(self.scaled_slack)
        self._b = np.zeros(m)
        self._lb = np.full(n, -INFINITY)
        self._ub = np.full(n, INFINITY)
        if k:
            self._lb[p] = 0.0
        self._qp = None
        self._status = proxsuite.proxqp.QPSolverOutput

    def _init(self) -> None:
        d = self.data
        qp = proxsuite.proxqp.dense.QP(d.n, d.m, 0, True)
        qp.settings.eps_abs = d.eps
        qp.settings.eps_rel = 0.0
        qp.settings.max_iter = d.max_iter
        qp.settings.verbose = False
        for key, val in d.options.items():
            setattr(qp.settings, key, val)
        qp.init(self._H, self._g, self._A, self._b, None, None, None, self._lb, self._ub)
        self._qp = qp

    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        p = self._p
        self._lb[:p] = lo
        self._ub[:p] = hi
        if self._k:
            self._ub[p] = a_max
            self._A[:, p] = -tau
            self._g[p] = -gain
            self._b[:] = 0.0
        else:
            self._b[:] = tau
        if self._qp is None:
            self._init()
        elif self._k:
            self._qp.update(g=self._g, A=self._A, b=self._b, l_box=self._lb, u_box=self._ub)
        else:
            self._qp.update(b=self._b, l_box=self._lb, u_box=self._ub)
        qp = self._qp
        qp.solve()
        qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
        info = qp.results.info
        st = info.status
        if st == self._status.PROXQP_SOLVED:
            status = "optimal"
        elif st == self._status.PROXQP_MAX_ITER_REACHED:
            status = "max_iter"
        else:
            status = "failed"
        x = np.array(qp.results.x)
        if status == "failed" or not np.all(np.isfinite(x)):
            self._qp = None
            return RawSolution(None, 0.0, "failed", int(info.iter), str(st))
        a = float(x[p]) if self._k else 0.0
        return RawSolution(x[:p], a, status, int(info.iter), str(st))

    def reset(self) -> None:
        self._qp = None

"""DAQP backend (dual active set, ``daqp.Model``: set up once, update the bounds).

DAQP form ``min 1/2 x^T H x + f^T x  s.t.  blower <= [x_0..x_{b-1}; A x] <= bupper``
where the first ``b`` entries of the bounds are simple bounds on the first ``b``
variables. With the variable order ``[F, a, z]`` the simple bounds are those of
``F`` (and ``a``); the rows of ``A = [E, -u, sigma I]`` are equalities (sense 5).
The model keeps the previous active set between solves (warm start).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from models.errors import SolverError

from .base import Backend, QPData, RawSolution

try:
    import daqp
except ImportError:
    daqp = None

_EQUALITY = 5


class DAQPBackend(Backend):
    """DAQP through ``daqp.Model``."""

    name: ClassVar[str] = "daqp"
    package: ClassVar[str] = "daqp"
    scaled_slack: ClassVar[bool] = True

    def __init__(self, data: QPData) -> None:
        super().__init__(data)
        if daqp is None:
            raise SolverError(
                "backend 'daqp' needs the daqp package: pip install daqp", field="backend"
            )
        m, p = data.m, data.p
        k = int(data.scale_mode)
        self._m, self._p, self._k = m, p, k
        nb = p + k  # simple bounds
        self._nb = nb
        H = np.diag(data.hessian_diagonal(self.scaled_slack))
        self._f = np.zeros(data.n)
        self._A = data.equality_matrix(self.scaled_slack)
        self._bu = np.zeros(nb + m)
        self._bl = np.zeros(nb + m)
        sense = np.zeros(nb + m, dtype=np.intc)
        sense[nb:] = _EQUALITY
        self._sense = sense
        self._model = daqp.Model()
        opts = {"primal_tol": data.eps, "iter_limit": data.max_iter}
        opts.update(data.options)
        self._H = H
        self._opts = opts
        self._fresh = True

    def _setup(self) -> None:
        self._model = daqp.Model()
        flag = self._model.setup(self._H, self._f, self._A, self._bu, self._bl, self._sense.copy())
        flag = flag[0] if isinstance(flag, tuple) else flag
        if flag < 0:
            raise SolverError(f"daqp setup failed with exit flag {flag}", field="backend")
        self._model.settings = self._opts
        self._fresh = False

    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        p, nb = self._p, self._nb
        bu, bl = self._bu, self._bl
        bu[:p] = hi
        bl[:p] = lo
        if self._k:
            bu[p] = a_max
            self._A[:, p] = -tau
            self._f[p] = -gain
            bu[nb:] = 0.0
            bl[nb:] = 0.0
        else:
            bu[nb:] = tau
            bl[nb:] = tau
        if self._fresh:
            self._setup()
        elif self._k:
            self._model.update(f=self._f, A=self._A, bupper=bu, blower=bl)
        else:
            self._model.update(bupper=bu, blower=bl)
        x, _fval, flag, info = self._model.solve()
        it = int(info.get("iterations", 0))
        if flag > 0:
            status = "optimal"
        elif flag == -4:
            status = "max_iter"
        else:
            status = "failed"
        if status == "failed" or x is None or not np.all(np.isfinite(x)):
            self._fresh = True  # rebuild the workspace next time (bad active set)
            return RawSolution(None, 0.0, "failed", it, f"daqp exit flag {flag}")
        x = np.asarray(x)
        a = float(x[p]) if self._k else 0.0
        return RawSolution(x[:p], a, status, it, f"daqp exit flag {flag}")

    def reset(self) -> None:
        self._fresh = True

"""OSQP backend (OSQP 1.x Python API): set up once, then ``update`` + warm start.

OSQP form ``min 1/2 x^T P x + q^T x  s.t.  l <= A x <= u`` with::

    A = [ E    (-u)  sigma I ]   l = u = tau  (slack mode) or 0 (scale mode)
        [ I_p   0       0    ]   lo .. hi
        [ 0     1       0    ]   0 .. a_max   (scale mode only)

Only ``l``/``u`` (and in scale mode ``q`` and the ``-u`` column of ``A``) change
per step; OSQP keeps its iterates, so ``warm_starting=True`` starts each step from
the previous solution.

Why not the plain large slack weight: ADMM stops on residuals relative to the
problem's largest terms, and a slack weight ``rho`` turns the equality's primal
tolerance into a dual error ``rho * eps``. Measured on the 9 x 11 vehicle with
``slack_weight = 1e8``: OSQP reported "solved" with forces 70-170 N away from the
optimum (the redundant thrusters' split), at ``eps = 1e-5`` and at ``1e-8``. So this
backend

1. solves with its own, well-conditioned slack weight ``OSQP_SLACK_WEIGHT = 1e4``
   (scaled slack ``s = z / sqrt(rho)``) and polishing (exact on the guessed active
   set: measured 1e-11 N from daqp on the same problem);
2. then takes the ``rho -> inf`` limit on that active set in closed form: with the
   bound-active actuators fixed, the free ones get ``F_f = X_f (tau - E_a F_a)``
   (``X_f`` the weighted pseudoinverse of the free columns, cached per active set):
   the least-squares-first, then least-effort solution that the other backends
   approximate with ``slack_weight = 1e8``. It is kept only if it stays inside the
   bounds and lowers the objective with the caller's ``rho``; otherwise step 1's
   point is returned. In scale mode, where the free columns span all of ``tau``'s
   space, the limit is ``F(a) = a X_f u + b0`` with the largest ``a <= |tau|`` that
   keeps the free actuators inside their bounds (a ratio test).

``backend_options={"refine": False}`` switches step 2 off.

Speed: the Python wrapper's ``update`` and ``solve`` cost about 50 us a step on top
of OSQP's own ~50 us (``solve`` copies every info field into a namespace; ``update``
looks constants up through ``importlib`` each call). When the wrapper holds the
compiled solver object as ``_solver`` with ``update_data_vec``/``update_data_mat``/
``solve``/``info``/``solution`` (osqp 1.0-1.1), this backend calls those directly
after the public ``setup``; otherwise it uses the public ``update``/``solve``.
"""

from __future__ import annotations

import warnings
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from models.errors import SolverError
from problems.allocation.closed_form import weighted_pseudoinverse

from .base import Backend, QPData, RawSolution

try:
    import osqp
    import scipy.sparse as sp
except ImportError:  # pragma: no cover - osqp is a hard dependency
    osqp = None

#: Relative slack weight OSQP itself works with (see module docstring).
OSQP_SLACK_WEIGHT = 1e4
_CACHE_SIZE = 256


class OSQPBackend(Backend):
    """OSQP through its own API (default backend)."""

    name: ClassVar[str] = "osqp"
    package: ClassVar[str] = "osqp"
    scaled_slack: ClassVar[bool] = True

    def __init__(self, data: QPData) -> None:
        super().__init__(data)
        if osqp is None:  # pragma: no cover
            raise SolverError("backend 'osqp' needs the osqp package: pip install osqp")
        m, p, n = data.m, data.p, data.n
        k = int(data.scale_mode)
        self._m, self._p, self._k = m, p, k
        rho_c = min(data.rho, OSQP_SLACK_WEIGHT / data.g_min)
        P = sp.diags(data.hessian_diagonal(True, rho_c), format="csc")
        Aeq = data.equality_matrix(True, rho=rho_c)  # (m, n); a column = placeholders
        rows = [Aeq, np.hstack([np.eye(p), np.zeros((p, k + m))])]
        if k:
            rows.append(np.eye(1, n, p))
        A = sp.csc_matrix(np.vstack(rows))
        A.eliminate_zeros()
        self._n_con = A.shape[0]
        self._l = np.zeros(self._n_con)
        self._u = np.zeros(self._n_con)
        if k:
            # Indices in A.data of the a column (rows 0..m-1) for update(Ax=...).
            start, stop = A.indptr[p], A.indptr[p + 1]
            col_rows = A.indices[start:stop]
            sel = col_rows < m
            self._alpha_idx = np.arange(start, stop)[sel]
            self._alpha_rows = col_rows[sel]
            self._q = np.zeros(n)
        settings = {
            "verbose": False,
            "eps_abs": data.eps,
            "eps_rel": data.eps,
            "max_iter": data.max_iter,
            "warm_starting": True,
            "polishing": True,
            "polish_refine_iter": 10,
            "delta": 1e-10,
        }
        self._refine = bool(data.options.get("refine", True))
        settings.update({key: v for key, v in data.options.items() if key != "refine"})
        self._solver = osqp.OSQP()
        self._solver.setup(P, np.zeros(n), A, self._l, self._u, **settings)
        ext = getattr(self._solver, "_solver", None)
        fast = ("update_data_vec", "update_data_mat", "solve", "info", "solution")
        self._ext = ext if ext is not None and all(hasattr(ext, a) for a in fast) else None
        self._solved = osqp.SolverStatus.OSQP_SOLVED
        self._inaccurate = osqp.SolverStatus.OSQP_SOLVED_INACCURATE
        self._max_iter = osqp.SolverStatus.OSQP_MAX_ITER_REACHED
        self._cache: dict[bytes, NDArray[np.float64]] = {}
        self._w_inv = 1.0 / data.weights

    def _active_set(self, F: NDArray, lo: NDArray, hi: NDArray) -> tuple:
        """Bound-active actuators of ``F``, their fixed forces, and the cached (p, m)
        weighted pseudoinverse ``X`` of the free columns with whether it spans."""
        tol = 1e-9 * (1.0 + np.abs(hi) + np.abs(lo))
        at_lo = F - lo <= tol
        at_hi = hi - F <= tol
        act = at_lo | at_hi
        key = act.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            X = weighted_pseudoinverse(self.data.E, np.where(act, 0.0, self._w_inv))
            Q = np.eye(self.data.m) - self.data.E @ X  # projector off range(E_free)
            hit = (X, Q)
            self._cache[key] = hit
        F_a = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
        return F_a, hit[0], hit[1]

    def _limit_slack(self, F: NDArray, tau: NDArray, lo: NDArray, hi: NDArray) -> NDArray | None:
        """Slack mode, ``rho -> inf`` with the active set of ``F``: least squares first,
        then least effort. Kept if inside the bounds and not worse for the caller's rho."""
        d = self.data
        F_a, X, _ = self._active_set(F, lo, hi)
        F_new = F_a + X @ (tau - d.E @ F_a)
        if (F_new < lo).any() or (F_new > hi).any():
            return None

        def cost(x: NDArray) -> float:
            r = tau - d.E @ x
            return 0.5 * float(x @ (d.weights * x)) + 0.5 * d.rho * float(r @ r)

        return F_new if cost(F_new) <= cost(F) else None

    def _limit_scale(
        self, F: NDArray, a: float, u: NDArray, lo: NDArray, hi: NDArray, a_max: float
    ) -> tuple[NDArray, float] | None:
        """Scale mode, ``rho -> inf`` with the active set of ``F``.

        The free forces are ``F(a) = a X u + b0``. Zero slack needs
        ``Q (a u - E_a F_a) = 0`` (``Q`` projects off the free columns' range): where
        ``Q u != 0`` that pins ``a`` (the saturated direction limits the scale);
        otherwise ``a`` is the largest in [0, a_max] keeping the free actuators inside
        their bounds (a ratio test). ``None`` if the active set is inconsistent.
        """
        E = self.data.E
        F_a, X, Q = self._active_set(F, lo, hi)
        EF_a = E @ F_a
        d_a = X @ u
        b0 = F_a - X @ EF_a
        with np.errstate(divide="ignore", invalid="ignore"):
            up = np.where(d_a > 0.0, (hi - b0) / d_a, np.where(d_a < 0.0, (lo - b0) / d_a, np.inf))
        a_new = float(min(np.min(up, initial=a_max), a_max))
        v, r = Q @ u, Q @ EF_a
        scale = 1e-9 * (1.0 + float(np.abs(EF_a).max()) + a_max)
        vv = float(v @ v)
        if vv > 1e-18:
            a_pin = float(v @ r) / vv
            if np.abs(a_pin * v - r).max() > scale or a_pin > a_new + scale:
                return None
            a_new = a_pin
        elif np.abs(r).max() > scale:
            return None
        if a_new < 0.8 * a or a_new < 0.0:  # OSQP overshoots a by a few % (slack 1e4)
            return None
        F_new = np.minimum(np.maximum(a_new * d_a + b0, lo), hi)
        return F_new, a_new

    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        m, p = self._m, self._p
        l, u = self._l, self._u
        l[m : m + p] = lo
        u[m : m + p] = hi
        if self._k:
            u[m + p] = a_max
            self._q[p] = -gain
        else:
            l[:m] = tau
            u[:m] = tau
        ext = self._ext
        if ext is not None:
            if self._k:
                ext.update_data_vec(self._q, l, u)
                ext.update_data_mat(None, None, -tau[self._alpha_rows], self._alpha_idx)
            else:
                ext.update_data_vec(None, l, u)
            ext.solve()
            info = ext.info
            x = ext.solution.x
        else:
            if self._k:
                self._solver.update(
                    q=self._q, Ax=-tau[self._alpha_rows], Ax_idx=self._alpha_idx, l=l, u=u
                )
            else:
                self._solver.update(l=l, u=u)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", PendingDeprecationWarning)
                res = self._solver.solve(raise_error=False)
            info, x = res.info, res.x
        sv = info.status_val
        if sv == self._solved:
            status = "optimal"
        elif sv == self._inaccurate:
            status = "optimal_inaccurate"
        elif sv == self._max_iter:
            status = "max_iter"
        else:
            status = "failed"
        if status == "failed" or x is None or not np.all(np.isfinite(x)):
            return RawSolution(None, 0.0, "failed", int(info.iter), str(info.status))
        F = np.minimum(np.maximum(x[:p], lo), hi)
        violation = float(np.abs(F - x[:p]).max())
        a = min(max(float(x[p]), 0.0), a_max) if self._k else 0.0
        message = str(info.status)
        if self._refine:
            if self._k:
                hit = self._limit_scale(F, a, tau, lo, hi, a_max)
                if hit is not None:
                    F, a = hit
                    message += ", rho->inf on the active set"
            else:
                F_lim = self._limit_slack(F, tau, lo, hi)
                if F_lim is not None:
                    F = F_lim
                    message += ", rho->inf on the active set"
        return RawSolution(F, a, status, int(info.iter), message, violation)

    def reset(self) -> None:
        """Warm start from zero (OSQP keeps its iterates otherwise)."""
        self._solver.warm_start(x=np.zeros(self.data.n), y=np.zeros(self._n_con))

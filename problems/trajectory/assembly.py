"""Assemble the whole NLP from mapped stage functions, with hand-made exact derivatives.

Each *block* is one stage Function applied to ``K`` instances (``Function.map(K)``); an
instance sees the decision variables ``z[idx[:, k]]`` and owns the constraint rows
``row0[k] : row0[k] + n_g_local``. The global gradient, constraint Jacobian and
upper-triangular Lagrangian Hessian are scatter-adds of the mapped block derivatives
(a constant index permutation when no two instances touch the same entry, otherwise a
constant 0/1 sparse matrix). IPOPT receives them through the ``grad_f``, ``jac_g`` and
``hess_lag`` options, so CasADi never differentiates the MX graph: building an
``nlpsol`` from these Functions takes milliseconds, and solvers with other settings
(warm start, iteration or time limits) are cheap to make.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["AssembledNLP", "Block", "assemble"]


@dataclass(frozen=True)
class Block:
    """``K`` instances of one stage function and its derivatives.

    Attributes
    ----------
    value, jac, hess : casadi.Function (SX or external), signatures as in
        :class:`problems.trajectory.transcription.BlockFunctions`.
    idx : (n_local, K) int, global decision-variable index of every local input.
    row0 : (K,) int, first global constraint row of every instance.
    weight : (K,) float or None, the per-instance quadrature weight input ``c``.
    """

    value: ca.Function
    jac: ca.Function
    hess: ca.Function
    idx: np.ndarray
    row0: np.ndarray
    weight: np.ndarray | None = None


@dataclass(frozen=True)
class AssembledNLP:
    """The NLP as CasADi Functions of ``(z, P)``.

    ``nlp(x, p) -> (f, g)``, ``grad_f(x, p) -> (f, grad_f)``, ``jac_g(x, p) -> (g, jac_g)``,
    ``hess_lag(x, p, lam_f, lam_g) -> triu(H)``, ``terms(x, p) -> (n_terms,)``.
    """

    nlp: ca.Function
    grad_f: ca.Function
    jac_g: ca.Function
    hess_lag: ca.Function
    terms: ca.Function
    n_z: int
    n_g: int


def _scatter(nrow: int, ncol: int, rows: np.ndarray, cols: np.ndarray, vals: ca.MX) -> ca.MX:
    """Sparse ``nrow x ncol`` MX with entries ``vals[i]`` at ``(rows[i], cols[i])`` (summed)."""
    key = cols.astype(np.int64) * nrow + rows.astype(np.int64)
    uniq, inv = np.unique(key, return_inverse=True)
    sp = ca.Sparsity.triplet(nrow, ncol, (uniq % nrow).tolist(), (uniq // nrow).tolist())
    if len(uniq) == len(key):
        order = np.empty(len(key), dtype=np.int64)
        order[inv] = np.arange(len(key))
        nz = vals[order.tolist()]
    else:
        A = ca.DM(
            ca.Sparsity.triplet(len(uniq), len(key), inv.tolist(), list(range(len(key)))), 1.0
        )
        nz = ca.mtimes(A, vals)
    return ca.sparsity_cast(nz, sp)


def _nonzeros(x: ca.MX) -> ca.MX:
    return ca.sparsity_cast(x, ca.Sparsity.dense(x.nnz(), 1))


def assemble(
    n_z: int, n_p: int, n_g: int, blocks: list[Block], parallelization: str = "serial"
) -> AssembledNLP:
    """Build the global NLP Functions from ``blocks`` (see the module docstring)."""
    z = ca.MX.sym("x", n_z)
    P = ca.MX.sym("p", n_p)
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", n_g)
    f_total = 0
    terms_total = 0
    g_rows, g_vals = [], []
    j_rows, j_cols, j_vals = [], [], []
    d_rows, d_vals = [], []
    h_rows, h_cols, h_vals = [], [], []
    g_lrows, g_lvals = [], []
    for b in blocks:
        n_loc, K = b.idx.shape
        V = ca.reshape(z[b.idx.T.ravel().tolist()], n_loc, K)
        extra = [ca.DM(np.asarray(b.weight, dtype=float)[None, :])] if b.weight is not None else []
        ng_loc = b.value.size1_out(0)
        rows_k = b.row0[None, :] + np.arange(ng_loc)[:, None]  # (ng_loc, K)
        # values
        g_loc, t_loc = b.value.map(K, parallelization)(V, P, *extra)
        g_rows.append(rows_k.T.ravel())
        g_vals.append(ca.vec(g_loc))
        terms_total = terms_total + ca.sum2(t_loc)
        # first derivatives
        gj, J, l_loc, grad = b.jac.map(K, parallelization)(V, P, *extra)
        g_lrows.append(rows_k.T.ravel())
        g_lvals.append(ca.vec(gj))
        f_total = f_total + ca.sum2(l_loc)
        r, c = (np.asarray(x, dtype=np.int64) for x in b.jac.sparsity_out(1).get_triplet())
        j_rows.append((b.row0[:, None] + r[None, :]).ravel())
        j_cols.append(b.idx[c, :].T.ravel())
        j_vals.append(_nonzeros(J))
        d_rows.append(b.idx.T.ravel())
        d_vals.append(ca.vec(grad))
        # second derivatives
        LG = ca.reshape(lam_g[rows_k.T.ravel().tolist()], ng_loc, K)
        H = b.hess.map(K, parallelization)(V, P, *extra, lam_f, LG)
        r, c = (np.asarray(x, dtype=np.int64) for x in b.hess.sparsity_out(0).get_triplet())
        gr, gc = b.idx[r, :], b.idx[c, :]
        h_rows.append(np.minimum(gr, gc).T.ravel())
        h_cols.append(np.maximum(gr, gc).T.ravel())
        h_vals.append(_nonzeros(H))

    def column(rows: list[np.ndarray], vals: list[ca.MX], n: int) -> ca.MX:
        rr = np.concatenate(rows)
        return ca.densify(_scatter(n, 1, rr, np.zeros_like(rr), ca.vertcat(*vals)))

    g = column(g_rows, g_vals, n_g)
    g_j = column(g_lrows, g_lvals, n_g)
    grad_f = column(d_rows, d_vals, n_z)
    J = _scatter(n_g, n_z, np.concatenate(j_rows), np.concatenate(j_cols), ca.vertcat(*j_vals))
    Hl = _scatter(n_z, n_z, np.concatenate(h_rows), np.concatenate(h_cols), ca.vertcat(*h_vals))
    nlp = ca.Function("nlp", [z, P], [ca.sum1(terms_total), g], ["x", "p"], ["f", "g"])
    fg = ca.Function("nlp_grad_f", [z, P], [f_total, grad_f], ["x", "p"], ["f", "grad_f_x"])
    jg = ca.Function("nlp_jac_g", [z, P], [g_j, J], ["x", "p"], ["g", "jac_g_x"])
    hl = ca.Function(
        "nlp_hess_l", [z, P, lam_f, lam_g], [Hl], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"]
    )
    terms = ca.Function("nlp_terms", [z, P], [terms_total], ["x", "p"], ["terms"])
    return AssembledNLP(nlp, fg, jg, hl, terms, n_z, n_g)


def make_ipopt(nlp: AssembledNLP, ipopt_options: dict) -> ca.Function:
    """An IPOPT ``nlpsol`` using the hand-assembled derivatives (milliseconds to make)."""
    opts = {
        "grad_f": nlp.grad_f,
        "jac_g": nlp.jac_g,
        "hess_lag": nlp.hess_lag,
        "no_nlp_grad": True,
        "calc_lam_p": False,
        "calc_lam_x": False,
        "calc_f": False,
        "calc_g": False,
        "bound_consistency": True,
        "print_time": False,
        "error_on_fail": False,
        "ipopt": dict(ipopt_options),
    }
    return ca.nlpsol("trajectory_nlp", "ipopt", nlp.nlp, opts)

"""The closed forms of :mod:`problems.allocation.closed_form` as CasADi SX expressions.

For code that is generated and compiled once and then called with numbers only (the
closed-form planners' resolution step and their feedforward allocation): no SVD routine
exists in SX, so :func:`weighted_pseudoinverse_sx` factorises with a fixed number of
one-sided Jacobi sweeps, which gives the singular values to full relative accuracy and
therefore the same rank decisions as the numpy version (``sigma_i <= rcond * sigma_max``
treated as zero) and the same damped least squares ``sigma / (sigma^2 + damping^2)``.
Rows with disjoint supports (a numeric ``A`` with structural zeros, such as an allocation
matrix ``[[T, 0], [0, I]]``) are factorised block by block.

Symbols: ``A`` (m, p), ``S = W^{-1/2}`` (diagonal), ``AS = A S``; the Jacobi rotations
``Q`` (m, m, orthogonal) make the rows of ``R = Q AS`` orthogonal, so
``AS = Q^T diag(s) V^T`` with ``s_i = |R_i|`` and ``(AS)^+ = R^T diag(1 / s_i^2) Q``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from problems.allocation.closed_form import DEFAULT_RCOND

__all__ = [
    "damped_pseudoinverse_sx",
    "jacobi_sweeps",
    "saturation_weights_sx",
    "weighted_pseudoinverse_sx",
]


def jacobi_sweeps(rows: int) -> int:
    """One-sided Jacobi sweeps for a block of ``rows`` coupled rows. The rotations converge
    quadratically; on dense random matrices (rank-deficient ones and ones with clustered
    singular values included) machine precision took 5 sweeps for 3 x 9, 6 for 6 x 8 and
    7 for 9 x 11 (``tests/problems/test_allocation_symbolic.py``); these counts leave a margin."""
    return 6 if rows <= 3 else 8 if rows <= 6 else 10


Scalar = ca.SX | float


def _coupled_blocks(rows: list[ca.SX]) -> list[list[int]]:
    """Row indices grouped by shared structurally nonzero columns (rotations never mix
    two groups, so each is factorised on its own)."""
    support = [{k for k in range(r.numel()) if not r[k].is_zero()} for r in rows]
    blocks: list[tuple[list[int], set[int]]] = []
    for i, cols in enumerate(support):
        joined = [b for b in blocks if b[1] & cols]
        for b in joined:
            blocks.remove(b)
        idx = sorted([i, *(j for b in joined for j in b[0])])
        blocks.append((idx, cols.union(*(b[1] for b in joined))))
    return sorted(b[0] for b in blocks)


def _rotate(rows: list[ca.SX], Q: list[ca.SX], i: int, j: int) -> None:
    """One Jacobi rotation making rows ``i`` and ``j`` orthogonal (in place on the lists)."""
    c = ca.dot(rows[i], rows[j])
    if c.is_zero():  # structurally orthogonal (disjoint supports): nothing to do
        return
    a = ca.dot(rows[i], rows[i])
    b = ca.dot(rows[j], rows[j])
    nonzero = c != 0
    zeta = (b - a) / (2 * ca.if_else(nonzero, c, 1))
    t = ca.if_else(zeta >= 0, 1, -1) / (ca.fabs(zeta) + ca.sqrt(1 + zeta * zeta))
    t = ca.if_else(nonzero, t, 0)
    cs = 1 / ca.sqrt(1 + t * t)
    sn = cs * t
    rows[i], rows[j] = cs * rows[i] - sn * rows[j], sn * rows[i] + cs * rows[j]
    Q[i], Q[j] = cs * Q[i] - sn * Q[j], sn * Q[i] + cs * Q[j]


def weighted_pseudoinverse_sx(
    A: ca.SX | np.ndarray,
    W_inv: ca.SX,
    damping: Scalar = 0.0,
    *,
    rcond: float = DEFAULT_RCOND,
    sweeps: int | None = None,
) -> ca.SX:
    """``A_W^+ = S (A S)^+`` as an SX expression (p, m), like
    :func:`problems.allocation.closed_form.weighted_pseudoinverse`.

    Parameters
    ----------
    A
        (m, p) matrix, numeric (structural zeros are exploited: rows with disjoint supports
        are never rotated) or symbolic.
    W_inv
        (p,) diagonal of ``W^-1``, entries >= 0 (0: a column without share).
    damping
        ``lambda`` of the damped least squares; ``<= 0`` (a number or an expression)
        selects the truncated pseudoinverse, as in the numpy version.
    rcond
        Relative singular-value cut-off of the truncated pseudoinverse.
    sweeps
        Jacobi sweeps over every pair of coupled rows (default :func:`jacobi_sweeps` of
        each block of rows that share columns).
    """
    A = ca.SX(A)
    m, p = A.shape
    S = ca.sqrt(ca.vec(W_inv)).T  # (1, p)
    rows = [A[i, :] * S for i in range(m)]
    Q = [ca.SX(ca.DM.eye(m)[i, :]) for i in range(m)]
    for block in _coupled_blocks(rows):
        for _ in range(sweeps or jacobi_sweeps(len(block))):
            for a, i in enumerate(block):
                for j in block[a + 1 :]:
                    _rotate(rows, Q, i, j)
    s2 = [ca.dot(r, r) for r in rows]
    s = [ca.sqrt(x) for x in s2]
    s_max = s[0]
    for x in s[1:]:
        s_max = ca.fmax(s_max, x)
    cut = rcond * ca.if_else(s_max > 0, s_max, 1)
    damped = damping > 0
    X = ca.SX.zeros(p, m)
    for i in range(m):
        keep = s[i] > cut
        truncated = ca.if_else(keep, 1 / ca.if_else(keep, s2[i], 1), 0)
        weight = ca.if_else(damped, 1 / (s2[i] + damping * damping), truncated)
        X += ca.mtimes(rows[i].T, Q[i]) * weight
    return X * ca.repmat(S.T, 1, m)


def _cholesky_solve(G: ca.SX, B: ca.SX) -> ca.SX:
    """``G^-1 B`` for a symmetric positive definite ``G`` (m, m): Cholesky, two substitutions."""
    m = G.shape[0]
    L = [[ca.SX(0)] * m for _ in range(m)]
    for j in range(m):
        d = G[j, j] - sum((L[j][k] * L[j][k] for k in range(j)), ca.SX(0))
        L[j][j] = ca.sqrt(d)
        for i in range(j + 1, m):
            off = G[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))
            L[i][j] = off / L[j][j]
    Y = [None] * m
    for i in range(m):  # L Y = B
        Y[i] = (B[i, :] - sum((L[i][k] * Y[k] for k in range(i)), ca.SX.zeros(1, B.shape[1]))) / L[
            i
        ][i]
    X = [None] * m
    for i in reversed(range(m)):  # L^T X = Y
        rest = sum((L[k][i] * X[k] for k in range(i + 1, m)), ca.SX.zeros(1, B.shape[1]))
        X[i] = (Y[i] - rest) / L[i][i]
    return ca.vertcat(*X)


def damped_pseudoinverse_sx(A: ca.SX | np.ndarray, W_inv: ca.SX, damping: Scalar) -> ca.SX:
    """``S (AS)^T (AS (AS)^T + damping^2 I)^-1`` (p, m): the damped least-squares inverse
    through its normal equations (Cholesky of an m x m matrix), for ``damping > 0``.

    Equal to the SVD form ``S V diag(s / (s^2 + damping^2)) U^T`` of
    :func:`weighted_pseudoinverse_sx`; the rounding error grows like
    ``eps (s_max / damping)^2``, so use it where ``damping`` is not small against the
    largest singular value (the closed-form planners: ``damping >= 0.01`` against
    ``s_max`` of a few metres, errors below 1e-11).
    """
    A = ca.SX(A)
    m = A.shape[0]
    S = ca.sqrt(ca.vec(W_inv)).T  # (1, p)
    AS = A * ca.repmat(S, m, 1)
    G = ca.mtimes(AS, AS.T) + damping * damping * ca.SX.eye(m)
    return _cholesky_solve(G, AS).T * ca.repmat(S.T, 1, m)


def saturation_weights_sx(
    F: ca.SX, limits: ca.SX, previous_abs_grad: ca.SX, margin: float = 0.005
) -> tuple[ca.SX, ca.SX]:
    """Eqs. (33)-(35) at the forces clipped to ``margin`` of the range from each limit.

    Returns ``(hbar, |dH/dF|)`` (p,): ``hbar_i = 1 + |dH/dF_i|`` while actuator ``i``
    approaches its limit (``|dH/dF_i|`` not below ``previous_abs_grad``), else 1.
    ``previous_abs_grad = 0`` counts every actuator as approaching (the first interval).
    ``limits`` is (p, 2) ``[F_min, F_max]`` [N or N m]; ``C_i = 1``.
    """
    a, b = limits[:, 0], limits[:, 1]
    span = b - a
    Fc = ca.fmin(ca.fmax(F, a + margin * span), b - margin * span)
    g = ca.fabs((b - a) * (2.0 * Fc - a - b) / ((b - Fc) ** 2 * (Fc - a) ** 2))
    departing = g - previous_abs_grad < 0.0
    return ca.if_else(departing, 1.0, 1.0 + g), g

"""Closed-form thrust allocation: the paper's weighted pseudoinverse (eqs. 28-29, 33-35).

Symbols (paper -> code)

=====================  =====================  ==========================================
paper                  code                   meaning
=====================  =====================  ==========================================
``tau_b = E F_t``      ``tau = E @ F``        generalised forces (m = 6+n) from actuators
``E``                  ``E`` (m, p)           actuator configuration (allocation) matrix
``W = diag(h_i)``      ``weights`` (p,)       actuator weights (cost ``F^T W F``)
``Psi = W^-1``         ``W_inv`` / ``Psi``    fault(-saturation) matrix, 0 for a failed actuator
``H(F_t)``             ``saturation_potential``  eq. (33)
``dH/dF_i``            ``saturation_gradient``   eq. (34), corrected (see below)
``hbar_i``             ``saturation_weights``    eq. (35) with the approaching/departing rule
=====================  =====================  ==========================================

Corrections to the OCR'd paper
------------------------------
* Eq. (34) prints ``(F_max - F_min)^2`` in the numerator. Differentiating eq. (33),
  ``H_i = (1/C_i) (b - a) / ((b - F)(F - a))`` with ``a = F_min``, ``b = F_max``, gives

  .. math:: \\partial H / \\partial F_i = \\frac{(b - a)(2F - a - b)}{C_i (b - F)^2 (F - a)^2}

  i.e. the range appears to the first power, not squared. Only the scale differs
  (the zero at mid-range and the poles at the limits are the same); we use the
  derivative of eq. (33) and check it against finite differences in the tests.
* The text says "differentiating Equation (24)"; it is eq. (33) that is differentiated.
* ``eta_{(6+w) x p}`` and ``chi`` in eq. (27) are ``(6+n) x p`` and ``lambda``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from models.errors import InvalidRequestError

__all__ = [
    "allocate_closed_form",
    "saturation_gradient",
    "saturation_potential",
    "saturation_weights",
    "weighted_pseudoinverse",
]

#: Relative singular-value cut-off of the truncated SVD (``sigma_i < rcond * sigma_max``
#: is treated as zero, i.e. a direction without authority).
DEFAULT_RCOND = 1e-10


def _as_matrix(A: ArrayLike, name: str) -> NDArray[np.float64]:
    A = np.asarray(A, dtype=np.float64)
    if A.ndim != 2 or not np.all(np.isfinite(A)):
        raise InvalidRequestError(
            f"{name} must be a finite 2-D array, got shape {A.shape}", field=name
        )
    return A


def weighted_pseudoinverse(
    A: ArrayLike,
    W_inv: ArrayLike | None = None,
    *,
    rcond: float = DEFAULT_RCOND,
    damping: float = 0.0,
) -> NDArray[np.float64]:
    """Weighted pseudoinverse ``A_W^+ = W^-1 A^T (A W^-1 A^T)^-1``, robust to rank loss.

    Computed as ``S (A S)^+`` with ``S = W^{-1/2}`` and a truncated SVD, which equals
    the formula above whenever ``A W^-1 A^T`` is invertible, and otherwise gives the
    minimum-``W``-norm least-squares solution (directions without authority get no
    force, instead of ``inf``). With ``W_inv = I`` and full row rank it is the
    Moore-Penrose pseudoinverse. Zero entries of ``W_inv`` (failed actuators) give
    rows of exact zeros.

    Parameters
    ----------
    A
        (m, p) matrix, e.g. the allocation matrix ``E`` or ``eta = B M^-1 E``.
    W_inv
        Inverse weights: a (p,) vector (the diagonal, entries >= 0) or a symmetric
        positive semi-definite (p, p) matrix. ``None`` means the identity.
    rcond
        Singular values below ``rcond * sigma_max`` of ``A S`` are treated as zero.
    damping
        Damped least squares ``S (AS)^T ((AS)(AS)^T + damping^2 I)^-1`` when > 0
        (units of ``A S``); 0 (default) uses the truncated SVD only.

    Returns
    -------
    (p, m) array ``X`` with ``A X A = A`` on the healthy range.
    """
    A = _as_matrix(A, "A")
    p = A.shape[1]
    if W_inv is None:
        S = None
    else:
        Wi = np.asarray(W_inv, dtype=np.float64)
        if Wi.shape == (p,):
            if not np.all(np.isfinite(Wi)) or np.any(Wi < 0.0):
                raise InvalidRequestError(
                    f"W_inv diagonal must be finite and >= 0, got {Wi}", field="W_inv"
                )
            S = np.sqrt(Wi)
        elif Wi.shape == (p, p):
            if not np.all(np.isfinite(Wi)) or not np.allclose(Wi, Wi.T, atol=1e-12):
                raise InvalidRequestError("W_inv must be a finite symmetric matrix", field="W_inv")
            lam, V = np.linalg.eigh(Wi)
            if lam.min() < -1e-12 * max(1.0, lam.max()):
                raise InvalidRequestError(
                    f"W_inv must be positive semi-definite, smallest eigenvalue {lam.min():.3g}",
                    field="W_inv",
                )
            S = (V * np.sqrt(np.clip(lam, 0.0, None))) @ V.T
        else:
            raise InvalidRequestError(
                f"W_inv must have shape ({p},) or ({p}, {p}), got {Wi.shape}", field="W_inv"
            )
    if damping < 0.0 or not np.isfinite(damping):
        raise InvalidRequestError(f"damping must be >= 0, got {damping}", field="damping")

    if S is None:
        AS = A
    elif S.ndim == 1:
        AS = A * S  # (m, p): A diag(S)
    else:
        AS = A @ S
    U, sig, Vt = np.linalg.svd(AS, full_matrices=False)  # AS = U diag(sig) Vt
    cut = rcond * (sig[0] if sig.size and sig[0] > 0.0 else 1.0)
    if damping > 0.0:
        inv_sig = sig / (sig**2 + damping**2)
    else:
        inv_sig = np.where(sig > cut, 1.0 / np.where(sig > cut, sig, 1.0), 0.0)
    X = (Vt.T * inv_sig) @ U.T  # (p, m) = (AS)^+
    if S is None:
        return X
    if S.ndim == 1:
        return S[:, None] * X
    return S @ X


def allocate_closed_form(
    E: ArrayLike,
    tau: ArrayLike,
    mask: ArrayLike | None = None,
    weights: ArrayLike | None = None,
    *,
    rcond: float = DEFAULT_RCOND,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Fault-tolerant closed-form allocation, eq. (29): ``F = Psi E^T (E Psi E^T)^+ tau``.

    ``Psi = diag(mask / weights)`` is the fault matrix: a failed actuator
    (``mask_i = 0``) gets exactly zero force; healthy ones share the load in inverse
    proportion to their weight. Bounds are *not* enforced here (see
    :class:`problems.allocation.AllocationQP`).

    Parameters
    ----------
    E
        (m, p) allocation matrix, ``tau = E F``.
    tau
        (m,) or (N, m) demanded generalised forces [N, N m].
    mask
        (p,) 0/1 health mask (1 = healthy); ``None`` means all healthy.
    weights
        (p,) positive actuator weights ``h_i`` (``W = diag(weights)``); ``None`` = 1.

    Returns
    -------
    F
        (p,) or (N, p) actuator forces [N or N m].
    unmet
        (m,) or (N, m) part of ``tau`` not produced, ``tau - E F`` (zero when the
        healthy actuators span ``tau``).
    """
    E = _as_matrix(E, "E")
    m, p = E.shape
    tau = np.asarray(tau, dtype=np.float64)
    if tau.shape[-1:] != (m,) or tau.ndim > 2:
        raise InvalidRequestError(f"tau must have shape ({m},) or (N, {m}), got {tau.shape}")
    psi = np.ones(p)
    if mask is not None:
        mk = np.asarray(mask, dtype=np.float64)
        if mk.shape != (p,) or not np.all((mk == 0.0) | (mk == 1.0)):
            raise InvalidRequestError(
                f"mask must be a 0/1 vector of length {p}, got {mask!r}", field="mask"
            )
        psi = psi * mk
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (p,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
            raise InvalidRequestError(
                f"weights must be {p} positive finite numbers, got {weights!r}", field="weights"
            )
        psi = psi / w
    X = weighted_pseudoinverse(E, psi, rcond=rcond)  # (p, m)
    F = tau @ X.T
    unmet = tau - F @ E.T
    return F, unmet


def _check_limits(F: NDArray[np.float64], limits: ArrayLike) -> NDArray[np.float64]:
    lim = np.asarray(limits, dtype=np.float64)
    if lim.shape != (F.shape[-1], 2) or np.any(lim[:, 1] <= lim[:, 0]):
        raise InvalidRequestError(
            f"limits must be ({F.shape[-1]}, 2) with min < max per row, got {lim.tolist()}",
            field="limits",
        )
    return lim


def _check_C(C: ArrayLike | None, p: int) -> NDArray[np.float64]:
    if C is None:
        return np.ones(p)
    c = np.broadcast_to(np.asarray(C, dtype=np.float64), (p,))
    if np.any(c <= 0.0) or not np.all(np.isfinite(c)):
        raise InvalidRequestError(f"C must be positive, got {C!r}", field="C")
    return c


def saturation_potential(
    F: ArrayLike, limits: ArrayLike, C: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Per-actuator terms of eq. (33), ``H_i = (b-a) / (C_i (b-F_i)(F_i-a))``.

    ``H = sum(saturation_potential(F, limits))``; ``+inf`` at or beyond a limit.

    Parameters
    ----------
    F
        (p,) actuator forces [N or N m].
    limits
        (p, 2) ``[F_min, F_max]`` per actuator, same units.
    C
        (p,) or scalar positive constants ``C_i`` (paper: from the system's damping).
    """
    F = np.asarray(F, dtype=np.float64)
    lim = _check_limits(F, limits)
    c = _check_C(C, F.shape[-1])
    a, b = lim[:, 0], lim[:, 1]
    inside = (F > a) & (F < b)
    den = np.where(inside, (b - F) * (F - a), 1.0)
    return np.where(inside, (b - a) / (c * den), np.inf)


def saturation_gradient(
    F: ArrayLike, limits: ArrayLike, C: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Eq. (34), corrected: ``dH/dF_i = (b-a)(2F_i-a-b) / (C_i (b-F_i)^2 (F_i-a)^2)``.

    Zero at mid-range, ``-inf`` / ``+inf`` at (or beyond) the lower / upper limit.
    Units: 1 / (C [F]^2).
    """
    F = np.asarray(F, dtype=np.float64)
    lim = _check_limits(F, limits)
    c = _check_C(C, F.shape[-1])
    a, b = lim[:, 0], lim[:, 1]
    inside = (F > a) & (F < b)
    den = np.where(inside, (b - F) ** 2 * (F - a) ** 2, 1.0)
    g = (b - a) * (2.0 * F - a - b) / (c * den)
    side = np.where(2.0 * F >= a + b, np.inf, -np.inf)
    return np.where(inside, g, side)


def saturation_weights(
    F: ArrayLike,
    limits: ArrayLike,
    C: ArrayLike | None = None,
    previous_grad: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Saturation weights ``hbar_i`` of eq. (35) (diagonal of ``W_F``).

    ``hbar_i = 1 + |dH/dF_i|`` while actuator ``i`` approaches its limit
    (``|dH/dF_i|`` not decreasing since ``previous_grad``), ``hbar_i = 1`` while it
    departs from it. Without ``previous_grad`` every actuator counts as approaching.
    ``hbar_i`` is 1 at mid-range and ``+inf`` at a limit, so ``W_F^-1 = 1/hbar``
    (``0`` at a limit) is a valid ``W_inv`` for :func:`weighted_pseudoinverse`.

    Parameters
    ----------
    F
        (p,) current actuator forces [N or N m].
    limits
        (p, 2) ``[F_min, F_max]``.
    C
        (p,) or scalar positive ``C_i`` of eq. (33); default 1.
    previous_grad
        (p,) ``dH/dF`` at the previous step (from :func:`saturation_gradient`).

    Returns
    -------
    (p,) weights ``hbar_i >= 1`` (``inf`` at or beyond a limit).
    """
    g = np.abs(saturation_gradient(F, limits, C))
    hbar = 1.0 + g
    if previous_grad is None:
        return hbar
    prev = np.abs(np.asarray(previous_grad, dtype=np.float64))
    if prev.shape != g.shape:
        raise InvalidRequestError(
            f"previous_grad must have shape {g.shape}, got {prev.shape}", field="previous_grad"
        )
    with np.errstate(invalid="ignore"):
        approaching = ~(g - prev < 0.0)  # inf - inf (stays at the limit) counts as approaching
    return np.where(approaching, hbar, 1.0)

"""Input checks of the allocation QP: each returns the checked array or raises an
:class:`~models.errors.InvalidRequestError` naming the field and what it must be."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from models.errors import InvalidRequestError

__all__ = [
    "check_allocation_matrix",
    "check_dt",
    "check_limits",
    "check_mask",
    "check_masks",
    "check_positive",
    "check_rate_limits",
    "check_vector",
    "check_weights",
]


def check_allocation_matrix(allocation_matrix: ArrayLike) -> NDArray[np.float64]:
    """A finite, non-empty (m, p) copy of ``allocation_matrix``."""
    E = np.array(allocation_matrix, dtype=np.float64)
    if E.ndim != 2 or E.size == 0 or not np.all(np.isfinite(E)):
        raise InvalidRequestError(
            f"allocation_matrix must be a finite non-empty (m, p) array, got shape {E.shape}",
            field="allocation_matrix",
        )
    return E


def check_limits(limits: ArrayLike, p: int) -> tuple[NDArray, NDArray]:
    """``(F_min, F_max)`` (p,) each [N or N m] from a (p, 2) array with min <= max."""
    lim = np.array(limits, dtype=np.float64)
    if lim.shape != (p, 2) or np.any(np.isnan(lim)):
        raise InvalidRequestError(
            f"limits must be a ({p}, 2) array of [min, max], got shape {lim.shape}",
            field="limits",
        )
    bad = np.flatnonzero(lim[:, 0] > lim[:, 1])
    if bad.size:
        i = int(bad[0])
        raise InvalidRequestError(
            f"limits[{i}]: min {lim[i, 0]} > max {lim[i, 1]}", field=f"limits[{i}]"
        )
    return lim[:, 0].copy(), lim[:, 1].copy()


def check_weights(weights: ArrayLike | None, p: int) -> NDArray[np.float64]:
    """(p,) positive finite weights (all 1 for ``None``)."""
    w = np.ones(p) if weights is None else np.array(weights, dtype=np.float64)
    if w.shape != (p,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise InvalidRequestError(
            f"weights must be {p} positive finite numbers, got {weights!r}", field="weights"
        )
    return w


def check_positive(name: str, value: float) -> float:
    """``value`` if finite and > 0."""
    if not (np.isfinite(value) and value > 0.0):
        raise InvalidRequestError(f"{name} must be > 0, got {value!r}", field=name)
    return float(value)


def check_rate_limits(rate_limits: ArrayLike | float | None, p: int) -> NDArray | None:
    """(p,) rate limits [N/s or N m/s] > 0 (``inf`` for none), or ``None``."""
    if rate_limits is None:
        return None
    r = np.broadcast_to(np.asarray(rate_limits, dtype=np.float64), (p,)).copy()
    if np.any(np.isnan(r)) or np.any(r <= 0.0):
        raise InvalidRequestError(
            f"rate_limits must be > 0 (inf for none), got {rate_limits!r}",
            field="rate_limits",
        )
    return r


def check_dt(dt: float | None) -> float | None:
    """A step [s] > 0, or ``None``."""
    if dt is None:
        return None
    if not (np.isfinite(dt) and dt > 0.0):
        raise InvalidRequestError(f"dt must be > 0 s, got {dt!r}", field="dt")
    return float(dt)


def check_vector(v: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    """``v`` as ``n`` finite numbers."""
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (n,) or not np.isfinite(a).all():
        raise InvalidRequestError(
            f"{name} must be {n} finite numbers, got shape {a.shape}", field=name
        )
    return a


def check_mask(mk: NDArray[np.float64], mask: object, p: int) -> None:
    """``mk`` (``mask`` as floats) must be a 0/1 vector of length ``p``."""
    if mk.shape != (p,) or not ((mk == 0.0) | (mk == 1.0)).all():
        raise InvalidRequestError(
            f"mask must be a 0/1 vector of length {p} (1 = healthy), got {mask!r}",
            field="mask",
        )


def check_masks(masks: ArrayLike | None, N: int, p: int) -> NDArray[np.bool_] | None:
    """(N, p) health (True = healthy) from 0/1 masks of shape (N, p) or (p,), or ``None``."""
    if masks is None:
        return None
    Mk = np.asarray(masks)
    if Mk.shape == (p,):
        Mk = np.broadcast_to(Mk, (N, p))
    if Mk.shape != (N, p) or not ((Mk == 0) | (Mk == 1)).all():
        raise InvalidRequestError(
            f"masks must be 0/1 of shape ({N}, {p}) or ({p},), got {Mk.shape}",
            field="masks",
        )
    return Mk.astype(bool)

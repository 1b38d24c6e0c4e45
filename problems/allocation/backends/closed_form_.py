"""Closed-form "backend": weighted pseudoinverse (eq. 29), then clip to the bounds.

For comparison only: clipping keeps every bound but may break ``E F = tau`` (the
result's status is then ``"clipped"`` and ``unmet`` says by how much). Actuators with
``lo == hi`` (failed ones, at 0) are fixed and removed from the pseudoinverse; the
pseudoinverse of each pattern of fixed actuators is cached.
In scale mode (``tau`` is then the unit direction ``u``) the free forces
``F(a) = X (a u - E_fix F_fix)`` use the largest ``a`` in ``[0, a_max]`` that keeps
them inside the bounds (direction kept).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from problems.allocation.closed_form import weighted_pseudoinverse

from .base import FIXED_TOL, Backend, QPData, RawSolution

_CACHE_SIZE = 256


class ClosedFormBackend(Backend):
    """``F = W^-1 E^T (E W^-1 E^T)^+ tau`` with cached pseudoinverses, then clipping."""

    name: ClassVar[str] = "closed-form"
    package: ClassVar[str] = ""
    exact: ClassVar[bool] = False

    def __init__(self, data: QPData) -> None:
        super().__init__(data)
        self._cache: dict[bytes, NDArray[np.float64]] = {}
        self._w_inv = 1.0 / data.weights

    def pseudoinverse(self, fixed: NDArray[np.bool_]) -> NDArray[np.float64]:
        """(p, m) weighted pseudoinverse with the ``fixed`` actuators' rows zero."""
        key = fixed.tobytes()
        X = self._cache.get(key)
        if X is None:
            if len(self._cache) >= _CACHE_SIZE:
                self._cache.clear()
            X = weighted_pseudoinverse(self.data.E, np.where(fixed, 0.0, self._w_inv))
            X.setflags(write=False)
            self._cache[key] = X
        return X

    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        fixed = hi - lo <= FIXED_TOL
        X = self.pseudoinverse(fixed)
        if fixed.any():
            F_fix = np.where(fixed, lo, 0.0)
            b0 = X @ (-(self.data.E @ F_fix)) + F_fix  # force at alpha = 0
        else:
            b0 = None
        Xt = X @ tau
        a = 0.0
        if self.data.scale_mode:
            base = np.zeros_like(Xt) if b0 is None else b0
            a = a_max * _largest_scale(a_max * Xt, base, lo, hi)
            F = a * Xt + base
        else:
            F = Xt if b0 is None else Xt + b0
        inside = not ((F < lo).any() or (F > hi).any())
        status = "optimal" if inside else "clipped"
        return RawSolution(F, a, status, 0, "closed form" if inside else "closed form, clipped")


def _largest_scale(
    a: NDArray[np.float64], b: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> float:
    """Largest ``alpha`` in [0, 1] with ``lo <= alpha a + b <= hi`` (0 if none)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(a > 0.0, (hi - b) / a, np.where(a < 0.0, (lo - b) / a, np.inf))
    alpha = float(np.clip(np.min(up, initial=1.0), 0.0, 1.0))
    return alpha

"""The effective bounds of one allocation step.

``lo = max(F_min, F_prev - rate dt)``, ``hi = min(F_max, F_prev + rate dt)`` per
actuator [N or N m]; where the rate window lies entirely outside the limits the limit
nearest to it wins; failed actuators get ``lo = hi = 0``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["effective_bounds"]


def effective_bounds(
    lo0: NDArray[np.float64],
    hi0: NDArray[np.float64],
    window: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    failed: NDArray[np.bool_] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(lo, hi)`` (p,) each, new arrays.

    Parameters
    ----------
    lo0, hi0
        (p,) actuator limits ``F_min``, ``F_max`` [N or N m].
    window
        ``(F_prev, d)``: the previous forces and the largest change ``rate * dt`` (p,)
        each, or ``None`` for no rate limit at this step.
    failed
        (p,) True for a failed actuator, or ``None`` if all are healthy.
    """
    if window is None:
        lo, hi = lo0.copy(), hi0.copy()
    else:
        Fp, d = window
        lo = np.maximum(lo0, Fp - d)
        hi = np.minimum(hi0, Fp + d)
        empty = lo > hi
        if empty.any():
            at = np.where(Fp + d < lo0, lo0, hi0)
            lo = np.where(empty, at, lo)
            hi = np.where(empty, at, hi)
    if failed is not None:
        lo[failed] = 0.0
        hi[failed] = 0.0
    return lo, hi

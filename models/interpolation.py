"""Linear interpolation of sampled columns: the one :func:`interp_columns`."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["interp_columns"]


def interp_columns(t_src: ArrayLike, y: ArrayLike, t: ArrayLike) -> np.ndarray:
    """Each column of ``y`` (K, m), sampled at the increasing times ``t_src`` (K,),
    interpolated linearly at ``t`` (M,): an (M, m) array.

    Between samples ``y(t) = y_k + (t - t_k) (y_k+1 - y_k) / (t_k+1 - t_k)``; outside
    ``t_src`` the end values are held (:func:`numpy.interp`, column by column).
    """
    y = np.asarray(y, dtype=float)
    return np.column_stack([np.interp(t, t_src, y[:, j]) for j in range(y.shape[1])])

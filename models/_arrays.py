"""Read-only numpy arrays for the frozen result and model dataclasses (one helper)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["freeze", "readonly"]


def readonly(a: Any, dtype: Any = np.float64) -> np.ndarray:
    """A read-only copy of ``a`` as ``dtype`` (the caller's array is never touched)."""
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def freeze(a: np.ndarray) -> np.ndarray:
    """Mark an array the caller owns read-only, in place, without copying (hot paths)."""
    a.setflags(write=False)
    return a

"""Time-parametrised curves: the :class:`Curve` base and piecewise polynomials.

Every curve of the task package (a task, a Fourier series, a split band, a time-warped
curve, a piecewise polynomial) is a :class:`Curve`: ``evaluate(t, derivative)`` and the
``position/velocity/acceleration/jerk`` shorthands take a scalar or 1-D time array [s] and
return a ``(len(t), m)`` float64 array (``m = 3`` for tasks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from models._arrays import readonly
from planner.tasks.checks import as_times, bad, check_derivative

__all__ = ["Curve", "PiecewisePolynomial", "polyline"]


class Curve:
    """Base of every time-parametrised curve: a task, a Fourier series, a split band.

    Subclasses implement :meth:`evaluate`. All methods take ``t`` as a scalar or a 1-D
    array [s] and return a ``(len(t), m)`` float64 array.
    """

    __slots__ = ()

    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """Value (``derivative=0``) or time derivative ``d^k x / dt^k`` at ``t``."""
        raise NotImplementedError

    def position(self, t: Any) -> np.ndarray:
        """Position [m], ``(len(t), m)``."""
        return self.evaluate(t, 0)

    def velocity(self, t: Any) -> np.ndarray:
        """Velocity [m/s], ``(len(t), m)``."""
        return self.evaluate(t, 1)

    def acceleration(self, t: Any) -> np.ndarray:
        """Acceleration [m/s^2], ``(len(t), m)``."""
        return self.evaluate(t, 2)

    def jerk(self, t: Any) -> np.ndarray:
        """Jerk [m/s^3], ``(len(t), m)``."""
        return self.evaluate(t, 3)


@dataclass(frozen=True, eq=False, repr=False)
class PiecewisePolynomial(Curve):
    """Piecewise polynomial curve ``x(t) = sum_k c[i, k] (t - t_i)^k`` on ``[t_i, t_{i+1}]``.

    Parameters
    ----------
    breaks
        ``(n + 1,)`` strictly increasing times [s].
    coeffs
        ``(n, degree + 1, m)`` coefficients, ascending powers of the local time
        ``t - t_i`` [m / s^k].

    Outside ``[breaks[0], breaks[-1]]`` the curve holds its end value with zero derivatives.
    """

    breaks: np.ndarray
    coeffs: np.ndarray

    def __post_init__(self) -> None:
        br = np.asarray(self.breaks, dtype=np.float64)
        c = np.asarray(self.coeffs, dtype=np.float64)
        if br.ndim != 1 or br.shape[0] < 2:
            raise bad(f"breaks must be 1-D with >= 2 entries, got shape {br.shape}", "breaks")
        if not np.all(np.isfinite(br)) or np.any(np.diff(br) <= 0.0):
            raise bad("breaks must be finite and strictly increasing", "breaks")
        if c.ndim != 3 or c.shape[0] != br.shape[0] - 1:
            raise bad(
                f"coeffs must have shape ({br.shape[0] - 1}, degree + 1, m), got {c.shape}",
                "coeffs",
            )
        if not np.all(np.isfinite(c)):
            raise bad("coeffs has non-finite entries", "coeffs")
        object.__setattr__(self, "breaks", readonly(br))
        object.__setattr__(self, "coeffs", readonly(c))

    def __repr__(self) -> str:
        n, deg1, m = self.coeffs.shape
        return f"PiecewisePolynomial(pieces={n}, degree={deg1 - 1}, dim={m})"

    @property
    def degree(self) -> int:
        """Polynomial degree of the pieces."""
        return int(self.coeffs.shape[1] - 1)

    @property
    def duration(self) -> float:
        """``breaks[-1] - breaks[0]`` [s]."""
        return float(self.breaks[-1] - self.breaks[0])

    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k x / dt^k`` at ``t``, ``(len(t), m)``; any ``k >= 0``."""
        tt = as_times(t)
        d = check_derivative(derivative, max_order=None)
        br, c = self.breaks, self.coeffs
        n, deg1, m = c.shape
        out = np.zeros((tt.shape[0], m))
        if d >= deg1:
            return out
        before, after = tt < br[0], tt > br[-1]
        i = np.clip(np.searchsorted(br, tt, side="right") - 1, 0, n - 1)
        tau = np.clip(tt, br[0], br[-1]) - br[i]
        k = np.arange(d, deg1)
        fact = np.array([math.perm(int(j), d) for j in k], dtype=np.float64)
        dc = c[:, d:, :] * fact[None, :, None]  # (n, deg1 - d, m)
        ci = dc[i]  # (N, deg1 - d, m)
        val = ci[:, -1, :].copy()
        for j in range(ci.shape[1] - 2, -1, -1):
            val = val * tau[:, None] + ci[:, j, :]
        out[:] = val
        if d > 0:
            out[before | after] = 0.0
        return out


def polyline(times: np.ndarray, points: np.ndarray) -> PiecewisePolynomial:
    """Piecewise-linear interpolation through ``(times[i], points[i])`` (a raw path) [s, m]."""
    dt = np.diff(times)
    c = np.zeros((len(dt), 2, points.shape[1]))
    c[:, 0] = points[:-1]
    c[:, 1] = np.diff(points, axis=0) / dt[:, None]
    return PiecewisePolynomial(times, c)

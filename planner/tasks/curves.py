"""Time-parametrised curves: the :class:`Curve` base and piecewise polynomials on scipy's PPoly.

Every curve of the task package (a task, a Fourier series, a split band, a time-warped
curve, a piecewise polynomial) is a :class:`Curve`: ``evaluate(t, derivative)`` and the
``position/velocity/acceleration/jerk`` shorthands take a scalar or 1-D time array [s] and
return a ``(len(t), m)`` float64 array (``m = 3`` for tasks).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import PPoly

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
    """A :class:`scipy.interpolate.PPoly` as a curve that holds its ends.

    On ``[t_i, t_{i+1}]``, ``x(t) = sum_k c[k, i] (t - t_i)^(K - k)`` (scipy's layout:
    ``c`` is ``(K + 1, n, m)``, highest power first, ``t_i = ppoly.x[i]``). Outside
    ``[t_0, t_n]`` the curve holds its end value with zero derivatives (scipy would
    extrapolate the end pieces). Build it from ascending coefficients with
    :meth:`from_pieces`, or wrap any PPoly (a :class:`scipy.interpolate.CubicSpline` is one).

    Parameters
    ----------
    ppoly
        Breaks ``x`` ``(n + 1,)`` strictly increasing [s], coefficients ``c``
        ``(K + 1, n, m)`` [m / s^k]; the curve keeps a read-only copy (a plain PPoly).
    """

    ppoly: PPoly

    def __post_init__(self) -> None:
        pp = self.ppoly
        if not isinstance(pp, PPoly) or pp.c.ndim != 3 or np.any(np.diff(pp.x) <= 0.0):
            raise bad(
                "ppoly must be a scipy PPoly with increasing breaks and (K + 1, n, m) coefficients",
                "ppoly",
            )
        # read-only copies: the caller's arrays stay theirs, the curve stays immutable
        object.__setattr__(self, "ppoly", PPoly.construct_fast(readonly(pp.c), readonly(pp.x)))

    @classmethod
    def from_pieces(cls, breaks: Any, coeffs: Any) -> PiecewisePolynomial:
        """From ascending coefficients: ``x(t) = sum_k coeffs[i, k] (t - t_i)^k`` on piece ``i``.

        Parameters
        ----------
        breaks
            ``(n + 1,)`` strictly increasing times [s].
        coeffs
            ``(n, degree + 1, m)`` coefficients, ascending powers of the local time
            ``t - t_i`` [m / s^k].
        """
        br = np.asarray(breaks, dtype=np.float64)
        c = np.asarray(coeffs, dtype=np.float64)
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
        # scipy: (degree + 1, n, m), highest power first
        return cls(PPoly(np.ascontiguousarray(c.transpose(1, 0, 2)[::-1]), br))

    def __repr__(self) -> str:
        deg1, n, m = self.ppoly.c.shape
        return f"PiecewisePolynomial(pieces={n}, degree={deg1 - 1}, dim={m})"

    @property
    def breaks(self) -> np.ndarray:
        """``(n + 1,)`` break times [s] (read-only)."""
        return self.ppoly.x

    @property
    def degree(self) -> int:
        """Polynomial degree of the pieces."""
        return int(self.ppoly.c.shape[0] - 1)

    @property
    def duration(self) -> float:
        """``breaks[-1] - breaks[0]`` [s]."""
        return float(self.breaks[-1] - self.breaks[0])

    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k x / dt^k`` at ``t``, ``(len(t), m)``; any ``k >= 0``.

        At a break the piece on the right is used (the last piece at the final break).
        """
        tt = as_times(t)
        d = check_derivative(derivative, max_order=None)
        br = self.breaks
        out = self.ppoly(np.clip(tt, br[0], br[-1]), nu=d)
        if d > 0:
            out[(tt < br[0]) | (tt > br[-1])] = 0.0
        return out


def polyline(times: np.ndarray, points: np.ndarray) -> PiecewisePolynomial:
    """Piecewise-linear interpolation through ``(times[i], points[i])`` (a raw path) [s, m]."""
    slope = np.diff(points, axis=0) / np.diff(times)[:, None]
    return PiecewisePolynomial(PPoly(np.stack([slope, points[:-1]]), times))

"""Fourier series of periodic end-effector tasks (paper eqs. 6 and 21).

The paper (eqs. 6 and 21) writes a periodic task-space trajectory of period ``2L`` as

.. math::

    x(t) = a_0 + \\sum_{r=1}^{p_1} a_r \\cos(r \\pi t / L) + b_r \\sin(r \\pi t / L),

truncated at ``p_1`` harmonics, and splits it (eqs. 22-23) into a low band
``f_1 = a_0 + a_1 cos + b_1 sin`` (harmonics ``r <= r_1``, ``r_1 = 1``) for the heavy,
slow vehicle and a high band (harmonics ``r_1 < r <= p_1``) for the light, fast arm
(:func:`planner.tasks.split.frequency_split`).

Symbols used in the code
------------------------
=========  ================================================  =========
code       maths                                             unit
=========  ================================================  =========
``P``      period ``2L``                                     s
``a0``     mean ``a_0``                                      m
``a, b``   ``a_r, b_r``, row ``r - 1`` is harmonic ``r``     m
``w``      angular frequencies ``r pi / L = 2 pi r / P``     rad/s
``sigma``  standard deviation of the Gaussian low-pass       s
``T_w``    width of the end windows of the low-pass split    s
=========  ================================================  =========

(``sigma`` and ``T_w`` belong to the low-pass split of non-periodic tasks, in
:mod:`planner.tasks.split`.)

A :class:`FourierSeries` is a :class:`~planner.tasks.curves.Curve`: ``evaluate(t,
derivative)`` and the ``position/velocity/acceleration/jerk`` shorthands take a scalar or
1-D time array [s] and return a ``(len(t), m)`` float64 array (``m = 3`` for tasks).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from models._arrays import readonly as _readonly
from models.errors import InvalidRequestError
from planner.tasks.checks import as_times, check_derivative
from planner.tasks.curves import Curve

__all__ = ["FourierSeries", "fourier_series", "harmonic_cutoff"]

_DEFAULT_FFT_SAMPLES = 65536


@dataclass(frozen=True, eq=False, repr=False)
class FourierSeries(Curve):
    """Truncated real Fourier series of period ``P = 2L`` (paper eqs. 6 and 21).

    .. math::

        x(t) = a_0 + \\sum_{r=1}^{p_1} a_r \\cos(2\\pi r t / P) + b_r \\sin(2\\pi r t / P)

    Parameters
    ----------
    period
        ``P = 2L`` [s], > 0.
    a0
        ``(m,)`` mean [m].
    a, b
        ``(p1, m)`` cosine and sine coefficients [m]; row ``r - 1`` is harmonic ``r``
        (frequency ``r / P`` [Hz]). Arrays are stored as read-only copies.
    """

    period: float
    a0: np.ndarray
    a: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        P = float(self.period)
        if not math.isfinite(P) or P <= 0.0:
            raise InvalidRequestError(
                f"period = {self.period!r} s must be finite and > 0", field="period"
            )
        a0 = np.asarray(self.a0, dtype=np.float64)
        a = np.asarray(self.a, dtype=np.float64)
        b = np.asarray(self.b, dtype=np.float64)
        if a0.ndim != 1:
            raise InvalidRequestError(f"a0 must be 1-D (m,), got shape {a0.shape}", field="a0")
        m = a0.shape[0]
        for name, arr in (("a", a), ("b", b)):
            if arr.ndim != 2 or arr.shape[1] != m:
                raise InvalidRequestError(
                    f"{name} must have shape (p1, {m}), got {arr.shape}", field=name
                )
        if a.shape != b.shape:
            raise InvalidRequestError(
                f"a and b must have the same shape, got {a.shape} and {b.shape}", field="b"
            )
        for name, arr in (("a0", a0), ("a", a), ("b", b)):
            if not np.all(np.isfinite(arr)):
                raise InvalidRequestError(f"{name} has non-finite entries", field=name)
        object.__setattr__(self, "period", P)
        object.__setattr__(self, "a0", _readonly(a0))
        object.__setattr__(self, "a", _readonly(a))
        object.__setattr__(self, "b", _readonly(b))

    def __repr__(self) -> str:
        return (
            f"FourierSeries(period={self.period:g}, n_harmonics={self.n_harmonics}, dim={self.dim})"
        )

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics ``p1`` stored (some may be zero)."""
        return int(self.a.shape[0])

    @property
    def dim(self) -> int:
        """Number of components ``m`` (3 for a task)."""
        return int(self.a0.shape[0])

    @property
    def half_period(self) -> float:
        """``L = P / 2`` [s]."""
        return 0.5 * self.period

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``(p1,)`` frequency ``r / P`` of each harmonic [Hz]."""
        return np.arange(1, self.n_harmonics + 1) / self.period

    def amplitudes(self) -> np.ndarray:
        """``(p1, m)`` amplitude ``sqrt(a_r^2 + b_r^2)`` of each harmonic [m]."""
        return np.hypot(self.a, self.b)

    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k x / dt^k`` at ``t`` [m/s^k], ``(len(t), m)``; any ``k >= 0``.

        ``d^k/dt^k cos(w t) = w^k cos(w t + k pi/2)`` (and likewise for sin); the phase is
        reduced modulo the period first, so large ``t`` keep full accuracy.
        """
        tt = as_times(t)
        d = check_derivative(derivative, max_order=None)
        p1 = self.n_harmonics
        out = np.zeros((tt.shape[0], self.dim))
        if d == 0:
            out += self.a0
        if p1 == 0:
            return out
        w = 2.0 * np.pi * np.arange(1, p1 + 1) / self.period  # (p1,) [rad/s]
        theta = np.outer(np.mod(tt, self.period), w)  # (N, p1)
        C, S = np.cos(theta), np.sin(theta)
        scale = (w**d)[:, None]
        aw, bw = self.a * scale, self.b * scale  # (p1, m)
        # cos(th + d pi/2), sin(th + d pi/2) by d mod 4
        q = d % 4
        cos_d = (C, -S, -C, S)[q]
        sin_d = (S, C, -S, -C)[q]
        out += cos_d @ aw + sin_d @ bw
        return out

    def harmonics(self, r_min: int, r_max: int) -> FourierSeries:
        """The series keeping only harmonics ``r_min <= r <= r_max`` (``a0`` iff ``r_min == 0``).

        The arrays keep their length ``p1`` with zeros elsewhere; ``r_max > p1`` keeps up to
        ``p1``; ``r_min > p1`` gives the zero series.
        """
        for name, v in (("r_min", r_min), ("r_max", r_max)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                raise InvalidRequestError(f"{name} = {v!r} must be an integer >= 0", field=name)
        if r_max < r_min:
            raise InvalidRequestError(f"r_max = {r_max} must be >= r_min = {r_min}", field="r_max")
        r = np.arange(1, self.n_harmonics + 1)
        keep = ((r >= r_min) & (r <= r_max))[:, None]
        a0 = self.a0 if r_min == 0 else np.zeros_like(self.a0)
        return FourierSeries(
            self.period, a0, np.where(keep, self.a, 0.0), np.where(keep, self.b, 0.0)
        )

    def shifted(self, offset: Any) -> FourierSeries:
        """The series plus a constant ``offset`` ``(m,)`` [m] (added to ``a0``)."""
        off = np.asarray(offset, dtype=np.float64)
        if off.shape != self.a0.shape or not np.all(np.isfinite(off)):
            raise InvalidRequestError(
                f"offset must be a finite array of shape {self.a0.shape}, got {offset!r}",
                field="offset",
            )
        return FourierSeries(self.period, self.a0 + off, self.a, self.b)


def fourier_series(
    f: Callable[[np.ndarray], Any],
    period: float,
    n_harmonics: int,
    n_samples: int = _DEFAULT_FFT_SAMPLES,
) -> FourierSeries:
    """Coefficients of the truncated Fourier series of a periodic function, numerically.

    ``f`` is sampled at ``t_j = j P / N`` (``j = 0 .. N-1``) and the discrete Fourier
    transform ``c_r = (1/N) sum_j f(t_j) exp(-2 pi i r j / N)`` gives ``a_0 = Re c_0``,
    ``a_r = 2 Re c_r``, ``b_r = -2 Im c_r``. This is the trapezoidal rule, which is spectrally
    accurate for smooth periodic ``f``; for a continuous piecewise-linear ``f`` (the square
    of eqs. 18-19) the aliasing error is ``O(1/N^2)`` (about 1e-10 m at ``N = 65536``).

    Parameters
    ----------
    f
        Callable ``f(t) -> (len(t), m)`` [m], periodic with ``period``.
    period
        ``P = 2L`` [s], > 0.
    n_harmonics
        ``p1 >= 0``, harmonics kept.
    n_samples
        ``N``, number of samples over one period; must be ``> 2 p1``.
    """
    P = float(period)
    if not math.isfinite(P) or P <= 0.0:
        raise InvalidRequestError(f"period = {period!r} s must be finite and > 0", field="period")
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, (int, np.integer)):
        raise InvalidRequestError(
            f"n_harmonics = {n_harmonics!r} must be an integer >= 0", field="n_harmonics"
        )
    if n_harmonics < 0:
        raise InvalidRequestError(f"n_harmonics = {n_harmonics} must be >= 0", field="n_harmonics")
    if (
        isinstance(n_samples, bool)
        or not isinstance(n_samples, (int, np.integer))
        or n_samples <= 2 * n_harmonics
    ):
        raise InvalidRequestError(
            f"n_samples = {n_samples!r} must be an integer > 2 * n_harmonics = {2 * n_harmonics}",
            field="n_samples",
        )
    N = int(n_samples)
    t = np.arange(N) * (P / N)
    F = np.asarray(f(t), dtype=np.float64)
    if F.ndim == 1:
        F = F[:, None]
    if F.ndim != 2 or F.shape[0] != N:
        raise InvalidRequestError(
            f"f(t) must return an array of shape (len(t), m) = ({N}, m), got {F.shape}",
            field="f",
        )
    if not np.all(np.isfinite(F)):
        raise InvalidRequestError("f(t) returned non-finite values", field="f")
    c = np.fft.rfft(F, axis=0) / N  # (N//2 + 1, m)
    p1 = int(n_harmonics)
    return FourierSeries(P, c[0].real, 2.0 * c[1 : p1 + 1].real, -2.0 * c[1 : p1 + 1].imag)


def harmonic_cutoff(period: float, cutoff_hz: float) -> int:
    """Highest harmonic ``r1 = floor(cutoff_hz * period)`` whose frequency ``r / P`` is below
    a bandwidth ``cutoff_hz`` [Hz] (e.g. the vehicle's natural frequency: 0.15 Hz and
    ``P = 10 s`` give ``r1 = 1``, the paper's choice)."""
    P, fc = float(period), float(cutoff_hz)
    if not math.isfinite(P) or P <= 0.0:
        raise InvalidRequestError(f"period = {period!r} s must be finite and > 0", field="period")
    if not math.isfinite(fc) or fc < 0.0:
        raise InvalidRequestError(
            f"cutoff_hz = {cutoff_hz!r} Hz must be finite and >= 0", field="cutoff_hz"
        )
    return math.floor(fc * P + 1e-9)

"""Fourier series of periodic end-effector tasks, and the frequency split of a task.

The paper (eqs. 6 and 21) writes a periodic task-space trajectory of period ``2L`` as

.. math::

    x(t) = a_0 + \\sum_{r=1}^{p_1} a_r \\cos(r \\pi t / L) + b_r \\sin(r \\pi t / L),

truncated at ``p_1`` harmonics, and splits it (eqs. 22-23) into a low band
``f_1 = a_0 + a_1 cos + b_1 sin`` (harmonics ``r <= r_1``, ``r_1 = 1``) for the heavy,
slow vehicle and a high band (harmonics ``r_1 < r <= p_1``) for the light, fast arm.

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

Every object here is a :class:`Curve`: ``evaluate(t, derivative)`` and the
``position/velocity/acceleration/jerk`` shorthands take a scalar or 1-D time array [s] and
return a ``(len(t), m)`` float64 array (``m = 3`` for tasks).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from models._arrays import readonly as _readonly
from models.errors import InvalidRequestError

__all__ = [
    "DEFAULT_CUTOFF_HZ",
    "Curve",
    "FourierSeries",
    "LowPassBand",
    "fourier_series",
    "frequency_split",
    "gaussian_sigma",
    "harmonic_cutoff",
]

DEFAULT_CUTOFF_HZ = 0.05
"""Default -3 dB cutoff [Hz] of the low-pass split of non-periodic tasks."""

_DEFAULT_FFT_SAMPLES = 65536
_KERNEL_HALF_WIDTH = 8.0  # Gaussian truncated at +-8 sigma (lost weight ~1e-15)
_NODES_PER_SIGMA = 8  # quadrature nodes per sigma of the Gaussian sum
_MAX_NODES = 5_000_000
_CHUNK = 4096  # evaluation points per block in the Gaussian sum


def _as_times(t: Any, field: str = "t") -> np.ndarray:
    """Scalar or 1-D array of finite times [s] -> 1-D float64 array (a copy)."""
    try:
        arr = np.array(t, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidRequestError(
            f"{field} must be a number or a 1-D array of numbers [s], got {t!r}", field=field
        ) from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise InvalidRequestError(
            f"{field} must be a scalar or a 1-D array [s], got shape {arr.shape}", field=field
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InvalidRequestError(
            f"{field}[{bad}] = {arr[bad]} is not finite; times must be finite [s]",
            field=f"{field}[{bad}]",
        )
    return arr


def _check_derivative(derivative: Any, max_order: int | None = 3) -> int:
    if isinstance(derivative, bool) or not isinstance(derivative, (int, np.integer)):
        raise InvalidRequestError(
            f"derivative must be an integer in [0, {max_order}], got {derivative!r}",
            field="derivative",
        )
    d = int(derivative)
    if d < 0 or (max_order is not None and d > max_order):
        raise InvalidRequestError(
            f"derivative = {d} is out of range; allowed [0, {max_order}]", field="derivative"
        )
    return d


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


# --------------------------------------------------------------------------- Fourier series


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
        tt = _as_times(t)
        d = _check_derivative(derivative, max_order=None)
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


def gaussian_sigma(cutoff_hz: float) -> float:
    """Standard deviation [s] of the Gaussian whose gain is ``1/sqrt(2)`` (-3 dB) at ``cutoff_hz``.

    The Gaussian ``g(t) = exp(-t^2 / 2 sigma^2) / (sigma sqrt(2 pi))`` has the zero-phase
    response ``H(f) = exp(-2 pi^2 sigma^2 f^2)``; ``H(f_c) = 2^{-1/2}`` gives
    ``sigma = sqrt(ln 2) / (2 pi f_c)`` (2.65 s at 0.05 Hz).
    """
    fc = float(cutoff_hz)
    if not math.isfinite(fc) or fc <= 0.0:
        raise InvalidRequestError(
            f"cutoff_hz = {cutoff_hz!r} Hz must be finite and > 0", field="cutoff_hz"
        )
    return math.sqrt(math.log(2.0)) / (2.0 * math.pi * fc)


# --------------------------------------------------------------------- low-pass split bands

# septic smoothstep S(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7: S(0)=0, S(1)=1, S',S'',S''' = 0 at 0, 1
_S7 = np.polynomial.Polynomial([0.0, 0.0, 0.0, 0.0, 35.0, -84.0, 70.0, -20.0])
_S7_DERIVS = tuple(_S7.deriv(k) for k in range(4))


def _window(t: np.ndarray, T: float, T_w: float, order: int) -> list[np.ndarray]:
    """Derivatives 0..order of the end window ``w`` on ``[0, T]``.

    ``w(t) = S(t / T_w)`` near the start, ``S((T - t) / T_w)`` near the end, 1 between, and 0
    outside ``[0, T]``; ``S`` is the septic smoothstep, so ``w`` and its first three
    derivatives vanish at ``t = 0`` and ``t = T``.
    """
    first = t <= 0.5 * T
    u = np.where(first, t, T - t) / T_w
    sign = np.where(first, 1.0, -1.0)
    inside = (t >= 0.0) & (t <= T)
    flat = u >= 1.0
    uc = np.clip(u, 0.0, 1.0)
    out = []
    for k in range(order + 1):
        val = _S7_DERIVS[k](uc) * sign**k / T_w**k
        if k == 0:
            val = np.where(flat, 1.0, val)
        else:
            val = np.where(flat, 0.0, val)
        out.append(np.where(inside, val, 0.0))
    return out


@dataclass(frozen=True, eq=False, repr=False)
class LowPassBand(Curve):
    """One band of the zero-phase low-pass split of a non-periodic task.

    With ``p(t)`` the task position on ``[0, T]`` (held constant outside), the Gaussian
    low-pass is the smooth, non-causal sum

    .. math::

        \\bar p(t) = p(0) + h \\sum_j g_\\sigma(t - \\tau_j)\\,(p(\\tau_j) - p(0)),

    over nodes ``tau_j`` spaced ``h = sigma / 8`` on ``[-8 sigma, T + 8 sigma]``; its
    derivatives use the exact kernel derivatives, so they are consistent to rounding. The
    bands are

    .. math::

        \\text{high}(t) = w(t)\\,(p(t) - \\bar p(t)),
        \\qquad \\text{low}(t) = p(t) - \\text{high}(t),

    with the end window ``w`` of :func:`_window` (width ``T_w``): in the interior the low band
    is the pure zero-phase low-pass, and at both ends it joins the task with equal position,
    velocity, acceleration and jerk (so the high band starts and ends at rest at zero). For
    ``t`` outside ``[0, T]`` the high band is 0.

    Attributes
    ----------
    part
        ``"low"`` or ``"high"``.
    cutoff_hz
        -3 dB cutoff ``f_c`` [Hz]; ``sigma = sqrt(ln 2) / (2 pi f_c)`` [s].
    window_time
        ``T_w = min(0.5 / f_c, T / 2)`` [s].
    """

    part: str
    task: Any
    cutoff_hz: float
    sigma: float
    window_time: float
    duration: float
    nodes_t0: float
    node_step: float
    node_values: np.ndarray  # (M, m), p(tau_j) - p(0)
    p_start: np.ndarray  # (m,)

    def __repr__(self) -> str:
        return (
            f"LowPassBand(part={self.part!r}, cutoff_hz={self.cutoff_hz:g}, "
            f"sigma={self.sigma:.4g}, window_time={self.window_time:.4g})"
        )

    def smoothed(self, t: Any, derivative: int = 0) -> np.ndarray:
        """The Gaussian low-pass ``d^k pbar / dt^k`` alone (no end windows), ``(len(t), m)``."""
        tt = _as_times(t)
        d = _check_derivative(derivative)
        return self._smoothed(tt, d)[d]

    def _smoothed(self, tt: np.ndarray, order: int) -> list[np.ndarray]:
        """``[pbar, pbar', ..., pbar^(order)]`` at ``tt``."""
        sig, h = self.sigma, self.node_step
        V = self.node_values
        M, m = V.shape
        half = math.ceil(_KERNEL_HALF_WIDTH * sig / h)
        offs = np.arange(-half, half + 2)
        out = [np.zeros((tt.shape[0], m)) for _ in range(order + 1)]
        norm = h / (sig * math.sqrt(2.0 * math.pi))
        for s in range(0, tt.shape[0], _CHUNK):
            tc = tt[s : s + _CHUNK]
            j0 = np.floor((tc - self.nodes_t0) / h).astype(np.int64)
            idx = j0[:, None] + offs[None, :]
            valid = (idx >= 0) & (idx < M)
            idx = np.clip(idx, 0, M - 1)
            u = (tc[:, None] - (self.nodes_t0 + idx * h)) / sig  # (n, K)
            g = np.where(valid, np.exp(-0.5 * u * u) * norm, 0.0)
            Vi = V[idx]  # (n, K, m)
            # g^(k)(x) = (-1/sigma)^k He_k(u) g(x); He_{k+1} = u He_k - k He_{k-1}
            he_prev, he = np.zeros_like(u), np.ones_like(u)
            for k in range(order + 1):
                if k > 0:
                    he_prev, he = he, u * he - (k - 1) * he_prev
                kern = g * he * (-1.0 / sig) ** k
                out[k][s : s + _CHUNK] = np.einsum("nk,nkm->nm", kern, Vi)
        out[0] += self.p_start
        return out

    def _high(self, tt: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
        """(high^(d), p^(d)) at ``tt``; Leibniz ``(w e)^(d) = sum C(d,k) w^(k) e^(d-k)``."""
        T = self.duration
        p = [self.task.evaluate(tt, k) for k in range(d + 1)]
        high = np.zeros_like(p[d])
        inside = (tt > 0.0) & (tt < T)
        if np.any(inside):
            ti = tt[inside]
            pbar = self._smoothed(ti, d)
            w = _window(ti, T, self.window_time, d)
            acc = np.zeros((ti.shape[0], p[0].shape[1]))
            for k in range(d + 1):
                e = p[d - k][inside] - pbar[d - k]
                acc += math.comb(d, k) * w[k][:, None] * e
            high[inside] = acc
        return high, p[d]

    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k band / dt^k`` at ``t``, ``(len(t), m)``, ``k`` in 0..3."""
        tt = _as_times(t)
        d = _check_derivative(derivative)
        high, p = self._high(tt, d)
        return high if self.part == "high" else p - high


def _lowpass_split(task: Any, cutoff_hz: float) -> tuple[LowPassBand, LowPassBand]:
    sig = gaussian_sigma(cutoff_hz)
    T = float(task.duration)
    h = sig / _NODES_PER_SIGMA
    pad = _KERNEL_HALF_WIDTH * sig + h
    n_nodes = math.ceil((T + 2.0 * pad) / h) + 1
    if n_nodes > _MAX_NODES:
        raise InvalidRequestError(
            f"cutoff_hz = {cutoff_hz} Hz is too high for a task of {T} s "
            f"({n_nodes} filter nodes > {_MAX_NODES}); use a lower cutoff",
            field="cutoff_hz",
        )
    tau = -pad + h * np.arange(n_nodes)
    p0 = task.position(0.0)[0]
    values = task.position(np.clip(tau, 0.0, T)) - p0
    values.setflags(write=False)
    p0 = _readonly(p0)
    T_w = min(0.5 / float(cutoff_hz), 0.5 * T)
    common = dict(
        task=task,
        cutoff_hz=float(cutoff_hz),
        sigma=sig,
        window_time=T_w,
        duration=T,
        nodes_t0=float(tau[0]),
        node_step=h,
        node_values=values,
        p_start=p0,
    )
    return LowPassBand(part="low", **common), LowPassBand(part="high", **common)


def frequency_split(task: Any, r1: int = 1, cutoff_hz: float | None = None) -> tuple[Curve, Curve]:
    """Split a task into a low band and a high band with ``low + high = task`` (to rounding).

    Tasks with a Fourier series (``task.fourier`` is not None: the periodic ``square`` and
    ``circle``, also when ramped):
        paper eqs. 22-23. ``low`` holds ``a0`` and harmonics ``1..r1``, ``high`` holds
        harmonics ``r1+1..p1``; both are :class:`FourierSeries` (the task's ``origin`` is
        in ``low.a0``). A ramped task's time warp ``s(t)`` is applied to both bands
        (``low(t) = low_series(s(t))``). ``cutoff_hz`` is not used; to pick ``r1`` from a
        bandwidth use :func:`harmonic_cutoff`.
    Other tasks (line, ODIN, waypoints, samples):
        a zero-phase Gaussian low-pass with -3 dB cutoff ``cutoff_hz`` (default
        :data:`DEFAULT_CUTOFF_HZ` = 0.05 Hz), windowed at both ends so that the low band
        starts and ends with the task's position, velocity, acceleration and jerk; see
        :class:`LowPassBand`. ``r1`` is not used.

    Parameters
    ----------
    task
        A :class:`planner.tasks.Task`.
    r1
        Highest harmonic of the low band (integer >= 0), Fourier tasks only.
    cutoff_hz
        -3 dB cutoff [Hz] of the low-pass split, non-periodic tasks only.

    Returns
    -------
    (low, high)
        Two :class:`Curve` objects with ``position/velocity/acceleration/jerk(t) ->
        (len(t), 3)``.
    """
    series = getattr(task, "fourier", None)
    if series is not None:
        if isinstance(r1, bool) or not isinstance(r1, (int, np.integer)) or r1 < 0:
            raise InvalidRequestError(f"r1 = {r1!r} must be an integer >= 0", field="r1")
        low: Curve = series.harmonics(0, int(r1)).shifted(task.origin)
        high: Curve = series.harmonics(int(r1) + 1, max(series.n_harmonics, int(r1) + 1))
        warp = getattr(task, "time_warp", None)
        if warp is not None:
            low, high = warp.apply(low), warp.apply(high)
        return low, high
    fc = DEFAULT_CUTOFF_HZ if cutoff_hz is None else cutoff_hz
    return _lowpass_split(task, fc)

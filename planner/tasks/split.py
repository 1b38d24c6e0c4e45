"""Frequency split of a task into a slow band (vehicle) and a fast band (arm).

``low + high = task`` (to rounding). Tasks with a Fourier series split by harmonics
(paper eqs. 22-23); other tasks through a zero-phase Gaussian low-pass, windowed at both
ends so that the low band starts and ends with the task (:class:`LowPassBand`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from models._arrays import freeze, readonly
from models.errors import InvalidRequestError
from planner.tasks.checks import as_times, check_derivative
from planner.tasks.curves import Curve

__all__ = ["DEFAULT_CUTOFF_HZ", "LowPassBand", "frequency_split", "gaussian_sigma"]

DEFAULT_CUTOFF_HZ = 0.05
"""Default -3 dB cutoff [Hz] of the low-pass split of non-periodic tasks."""

_KERNEL_HALF_WIDTH = 8.0  # Gaussian truncated at +-8 sigma (lost weight ~1e-15)
_NODES_PER_SIGMA = 8  # quadrature nodes per sigma of the Gaussian sum
_MAX_NODES = 5_000_000
_CHUNK = 4096  # evaluation points per block in the Gaussian sum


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
        tt = as_times(t)
        d = check_derivative(derivative)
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
        tt = as_times(t)
        d = check_derivative(derivative)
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
    values = freeze(task.position(np.clip(tau, 0.0, T)) - p0)
    p0 = readonly(p0)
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
        harmonics ``r1+1..p1``; both are :class:`~planner.tasks.fourier.FourierSeries`
        (the task's ``origin`` is in ``low.a0``). A ramped task's time warp ``s(t)`` is
        applied to both bands (``low(t) = low_series(s(t))``). ``cutoff_hz`` is not used; to
        pick ``r1`` from a bandwidth use :func:`~planner.tasks.fourier.harmonic_cutoff`.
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

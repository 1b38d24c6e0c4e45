"""Time warp: start a periodic task from rest and stop it at rest on the same path.

``p(t) = p_periodic(s(t))`` with a clock ``s(t)`` whose rate ``s'`` rises from 0 to 1 over
the first ``T_r`` seconds along the quintic smoothstep and falls back symmetrically over
the last ``T_r``: velocity, acceleration and jerk start and end at zero, the path is
unchanged, and the duration grows by ``T_r``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.tasks.checks import as_times, check_derivative
from planner.tasks.curves import Curve
from planner.tasks.smoothstep import SMOOTHSTEP, SMOOTHSTEP_INTEGRAL

__all__ = ["TimeWarp", "TimeWarped"]


@dataclass(frozen=True, eq=False)
class TimeWarp:
    """Smooth start from rest and stop at rest: ``s(t)`` maps task time to periodic time.

    On ``[0, T_r]``: ``s'(t) = sigma(t / T_r)`` with ``sigma(u) = 6u^5 - 15u^4 + 10u^3``,
    so ``s = T_r S(t / T_r)``, ``S(u) = u^6 - 3u^5 + 5u^4/2``, ``s(T_r) = T_r / 2``; then
    ``s = t - T_r / 2`` up to ``t = D``; then the mirror image, reaching ``s = D`` at
    ``t = D + T_r``. ``s'``, ``s''``, ``s'''`` are continuous and ``s' = s'' = s''' = 0`` at both
    ends. Outside ``[0, D + T_r]``, ``s`` holds ``0`` or ``D``.

    Parameters
    ----------
    base_duration
        ``D`` [s], the duration of the un-warped (periodic) motion.
    ramp_time
        ``T_r`` [s], ``0 < T_r <= D``.
    """

    base_duration: float
    ramp_time: float

    @property
    def duration(self) -> float:
        """Warped duration ``D + T_r`` [s]."""
        return self.base_duration + self.ramp_time

    def derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(s, s', s'', s''')`` at the 1-D times ``t`` [s, 1, 1/s, 1/s^2]."""
        D, Tr = self.base_duration, self.ramp_time
        tt = np.asarray(t, dtype=np.float64)
        s = tt - 0.5 * Tr
        s1 = np.ones_like(tt)
        s2 = np.zeros_like(tt)
        s3 = np.zeros_like(tt)
        up = tt < Tr
        down = tt > D
        for mask, sign in ((up, 1.0), (down, -1.0)):
            if not np.any(mask):
                continue
            x = tt[mask] if sign > 0 else (D + Tr) - tt[mask]
            u = np.clip(x / Tr, 0.0, 1.0)
            val = Tr * SMOOTHSTEP_INTEGRAL(u)
            s[mask] = val if sign > 0 else D - val
            s1[mask] = SMOOTHSTEP(u)
            s2[mask] = sign * SMOOTHSTEP.deriv(1)(u) / Tr
            s3[mask] = SMOOTHSTEP.deriv(2)(u) / Tr**2
        outside = (tt < 0.0) | (tt > D + Tr)
        s[tt < 0.0] = 0.0
        s[tt > D + Tr] = D
        for arr in (s1, s2, s3):
            arr[outside] = 0.0
        return s, s1, s2, s3

    def inverse(self, s: Any) -> np.ndarray:
        """Times ``t`` [s] with ``s(t) = s`` for ``0 <= s <= D`` (bisection in the ramps)."""
        D, Tr = self.base_duration, self.ramp_time
        ss = np.clip(np.asarray(s, dtype=np.float64), 0.0, D)
        t = ss + 0.5 * Tr
        for mask, sign in ((ss < 0.5 * Tr, 1.0), (ss > D - 0.5 * Tr, -1.0)):
            if not np.any(mask):
                continue
            target = (ss[mask] if sign > 0 else D - ss[mask]) / Tr  # S(u) = target, u in [0,1]
            lo, hi = np.zeros_like(target), np.ones_like(target)
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                below = SMOOTHSTEP_INTEGRAL(mid) < target
                lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
            u = 0.5 * (lo + hi)
            t[mask] = u * Tr if sign > 0 else D + Tr - u * Tr
        t[ss <= 0.0] = 0.0
        t[ss >= D] = D + Tr
        return t

    def apply(self, curve: Curve) -> TimeWarped:
        """``curve(s(t))`` as a :class:`TimeWarped` curve."""
        return TimeWarped(curve, self)


@dataclass(frozen=True, eq=False, repr=False)
class TimeWarped(Curve):
    """``x(t) = f(s(t))``; chain rule ``x' = f' s'``, ``x'' = f'' s'^2 + f' s''``,
    ``x''' = f''' s'^3 + 3 f'' s' s'' + f' s'''``."""

    curve: Curve
    warp: TimeWarp

    def __repr__(self) -> str:
        return f"TimeWarped({self.curve!r}, ramp_time={self.warp.ramp_time:g})"

    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k x / dt^k`` at ``t``, ``(len(t), m)``, ``k`` in 0..3."""
        tt = as_times(t)
        d = check_derivative(derivative)
        s, s1, s2, s3 = self.warp.derivatives(tt)
        f = [self.curve.evaluate(s, k) for k in range(d + 1)]
        if d == 0:
            return f[0]
        if d == 1:
            return f[1] * s1[:, None]
        if d == 2:
            return f[2] * (s1**2)[:, None] + f[1] * s2[:, None]
        return f[3] * (s1**3)[:, None] + 3.0 * f[2] * (s1 * s2)[:, None] + f[1] * s3[:, None]

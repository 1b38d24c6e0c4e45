"""End-effector tasks: reference position trajectories in NED, as offsets from the start.

A :class:`Task` is the 3-D end-effector reference position ``p(t)`` [m] (world NED frame)
with its first three time derivatives, on ``0 <= t <= duration``. Named tasks and user
tasks are **offsets from the end-effector's start position**: ``task.position(0)`` is
``[0, 0, 0]``; ``task.anchored(p0)`` returns the task placed at ``p0``
(``position(t) = p0 + offset(t)``), which is what a planner does with the actual start.
Orientation is not part of a task (planners keep the attitude they are given).

Every planner tracks the SMOOTH reference (``position/velocity/acceleration/jerk``); the
raw path (``raw_position``) is only for plots and error reports. Tracking the raw square
of eqs. 18-19 literally would turn its velocity jumps into acceleration impulses.

Named tasks (``list_tasks()``; params overridable, unknown params are errors)
------------------------------------------------------------------------------
``square``
    Paper eqs. 18-19: the ``2k x 2k`` square in the horizontal x-y plane (``z = 0``),
    period ``2L`` (``k = 1 m``, ``L = 5 s``), each side in ``L/2`` at ``4k/L = 0.8 m/s``.
    Raw path: eqs. 18-19, corners ``(-k, k) -> (k, k) -> (k, -k) -> (-k, -k)`` at
    ``t = 0, L/2, L, 3L/2``. Smooth reference: its Fourier series truncated at
    ``p1 = harmonics = 30`` with coefficients computed numerically
    (:func:`planner.fourier.fourier_series`; the paper's printed ``a_0`` and ``b_r`` do
    not reproduce eqs. 18-19). Both are shifted by the series value at ``t = 0`` so that
    ``position(0) = 0``; the raw path then starts 1.35 cm from 0 on each axis (the
    truncated series cuts every corner by ``(8k/pi^2) sum_{odd r > p1} 1/r^2``).
    At the corner ``t = 0`` the series' velocity is about ``(0.41, 0.41, 0)`` m/s (the mean
    of the two sides' velocities); its peaks are 0.86 m/s, 4.8 m/s^2 and 41 m/s^3 at
    ``p1 = 30`` (Gibbs ringing at the corners). ``waypoints`` are the exact corners
    shifted so that the first is 0 (for conventional planning).
``circle``
    Paper section 5.2: diameter 2.65 m in 20 s in the horizontal plane, clockwise seen from
    above (north, then east): ``x = R (cos wt - 1)``, ``y = R sin wt``; exact one-harmonic
    Fourier series, start velocity ``R w = 0.416 m/s`` along +y.
``line``
    Paper section 6.2: a 10 m straight line in 15 s along ``direction`` (default +x) with
    a trapezoidal velocity profile from rest to rest. The smooth reference replaces each
    linear velocity ramp (duration ``accel_fraction * duration``, default 0.2 -> 3 s) with
    the quintic smoothstep ``v = v_c (6u^5 - 15u^4 + 10u^3)``, so acceleration and jerk are
    continuous and zero at both ends; cruise speed ``v_c = length / (duration - t_a)`` and
    the timing are those of the raw trapezoid (``raw_position``).
``odin-depth-sway-surge``
    Paper section 4.3: 2 m down (+z) in 120 s, then 2 m along +y in 120 s, then 2 m along +x
    in 120 s, then hover 40 s (400 s); each move is the smoothed trapezoid of ``line``,
    stopping at rest between moves.

Ramp (``square``, ``circle``)
-----------------------------
The periodic tasks start moving (the raw square at 0.8 m/s, its series at about
0.58 m/s, the circle at 0.416 m/s). ``ramp=True`` (ramp time =
``period / 4``) or ``ramp=<seconds>`` time-warps the task, ``p(t) = p_periodic(s(t))``,
with ``s' = 6u^5 - 15u^4 + 10u^3`` (``u = t / T_r``) rising from 0 to 1 over the first
``T_r`` seconds and falling back symmetrically over the last ``T_r``: velocity,
acceleration and jerk start and end at zero, the path is unchanged, and the duration
becomes ``cycles * period + T_r`` (square: 10 + 2.5 = 12.5 s). ``0 < T_r <= cycles *
period``. A ramped task is not periodic (``periodic`` False, ``period`` None) but keeps its
series in ``task.fourier`` and the warp in ``task.time_warp``.

User tasks (``load_task`` dict specs; times start at 0 and increase strictly)
-----------------------------------------------------------------------------
``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": tb, "dt": dt}}``
    straight segments with parabolic blends (:func:`parabolic_blend_path`).
``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "natural"|"rest", "dt": dt}}``
    C2 cubic spline through the samples (:func:`cubic_spline_path`).
The positions are offsets from the end-effector start: if ``p[0]`` is not 0 the whole
path is shifted by ``-p[0]``. ``dt`` defaults to ``min(0.05, duration / 100)`` s.

Outside ``[0, duration]`` a non-periodic task holds its end position with zero velocity,
acceleration and jerk; a periodic task continues periodically.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from models._arrays import readonly as _readonly
from models.errors import InvalidRequestError, UnknownNameError
from planner.fourier import Curve, FourierSeries, _as_times, _check_derivative, fourier_series

__all__ = [
    "PiecewisePolynomial",
    "Task",
    "TimeWarp",
    "TimeWarped",
    "cubic_spline_path",
    "list_tasks",
    "load_task",
    "parabolic_blend_path",
    "task_parameters",
]

_SQUARE_FFT_SAMPLES = 65536
_MAX_HARMONICS = 1000


# ------------------------------------------------------------------- piecewise polynomials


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
            raise InvalidRequestError(
                f"breaks must be 1-D with >= 2 entries, got shape {br.shape}", field="breaks"
            )
        if not np.all(np.isfinite(br)) or np.any(np.diff(br) <= 0.0):
            raise InvalidRequestError(
                "breaks must be finite and strictly increasing", field="breaks"
            )
        if c.ndim != 3 or c.shape[0] != br.shape[0] - 1:
            raise InvalidRequestError(
                f"coeffs must have shape ({br.shape[0] - 1}, degree + 1, m), got {c.shape}",
                field="coeffs",
            )
        if not np.all(np.isfinite(c)):
            raise InvalidRequestError("coeffs has non-finite entries", field="coeffs")
        object.__setattr__(self, "breaks", _readonly(br))
        object.__setattr__(self, "coeffs", _readonly(c))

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
        tt = _as_times(t)
        d = _check_derivative(derivative, max_order=None)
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


def _affine_compose(c: np.ndarray, alpha: float, beta: float) -> np.ndarray:
    """Coefficients (ascending in tau) of ``sum_k c_k (alpha + beta tau)^k``."""
    deg = len(c) - 1
    out = np.zeros(deg + 1)
    for k, ck in enumerate(c):
        for j in range(k + 1):
            out[j] += ck * math.comb(k, j) * alpha ** (k - j) * beta**j
    return out


# smoothstep pieces: sigma(u) = 6u^5 - 15u^4 + 10u^3 (velocity shape), S = its integral
_SIGMA5 = np.polynomial.Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
_S6 = _SIGMA5.integ()  # u^6 - 3 u^5 + 2.5 u^4, S(1) = 1/2
_DEG = 6


def _pad(c: np.ndarray, deg: int = _DEG) -> np.ndarray:
    out = np.zeros(deg + 1)
    out[: len(c)] = c
    return out


def _trapezoid_move(
    t_start: float, T: float, fraction: float, smooth: bool
) -> tuple[list[float], list[np.ndarray]]:
    """Scalar rest-to-rest move from 0 to 1 in ``T`` s, ramps ``t_a = fraction * T``.

    Returns breaks (absolute) and per-piece ascending coefficients (degree 6). Cruise speed
    ``v_c = 1 / (T - t_a)``; raw: constant-acceleration ramps; smooth: quintic-smoothstep
    velocity ramps (same ``t_a``, same ``v_c``, same distance ``v_c t_a / 2`` per ramp).
    """
    ta = fraction * T
    v = 1.0 / (T - ta)
    if smooth:
        ramp = np.array([v * ta * s / ta**k for k, s in enumerate(_S6.coef)])  # s(tau)
    else:
        ramp = np.array([0.0, 0.0, 0.5 * v / ta])
    # deceleration: s(tau) = 1 - ramp(ta - tau)
    dec = -_affine_compose(_pad(ramp), ta, -1.0)
    dec[0] += 1.0
    pieces = [_pad(ramp)]
    breaks = [t_start, t_start + ta]
    if T - 2.0 * ta > 1e-12 * T:
        pieces.append(_pad(np.array([0.5 * v * ta, v])))
        breaks.append(t_start + T - ta)
    pieces.append(dec)
    breaks.append(t_start + T)
    return breaks, pieces


def _moves_path(
    moves: list[tuple[float, Any]], fraction: float, smooth: bool
) -> PiecewisePolynomial:
    """Sequence of straight rest-to-rest moves ``(duration, delta (3,))`` starting at 0.

    ``delta = None`` is a hover of that duration.
    """
    breaks: list[float] = [0.0]
    coeffs: list[np.ndarray] = []
    p = np.zeros(3)
    t = 0.0
    for T, delta in moves:
        if delta is None:
            c = np.zeros((_DEG + 1, 3))
            c[0] = p
            coeffs.append(c)
            breaks.append(t + T)
        else:
            dvec = np.asarray(delta, dtype=np.float64)
            br, pieces = _trapezoid_move(t, T, fraction, smooth)
            for sc in pieces:
                c = sc[:, None] * dvec[None, :]
                c[0] += p
                coeffs.append(c)
            breaks.extend(br[1:])
            p = p + dvec
        t += T
    return PiecewisePolynomial(np.array(breaks), np.array(coeffs))


def _polyline(times: np.ndarray, points: np.ndarray) -> PiecewisePolynomial:
    """Piecewise-linear interpolation (the raw path of waypoints / samples)."""
    dt = np.diff(times)
    c = np.zeros((len(dt), 2, points.shape[1]))
    c[:, 0] = points[:-1]
    c[:, 1] = np.diff(points, axis=0) / dt[:, None]
    return PiecewisePolynomial(times, c)


# ----------------------------------------------------------------------- validation helpers


def _bad(msg: str, field: str) -> InvalidRequestError:
    return InvalidRequestError(msg, field=field)


def _numeric_array(value: Any, field: str) -> np.ndarray:
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged lists
        raise _bad(f"{field} must be an array of numbers, got {value!r:.80}", field) from exc
    if raw.dtype.kind not in "iuf":
        raise _bad(f"{field} must contain only numbers, got dtype {raw.dtype}", field)
    return raw.astype(np.float64)


def _validate_times(value: Any, field: str, min_points: int = 2) -> np.ndarray:
    t = _numeric_array(value, field)
    if t.ndim != 1:
        raise _bad(f"{field} must be a 1-D list of times [s], got shape {t.shape}", field)
    if t.shape[0] < min_points:
        raise _bad(f"{field} has {t.shape[0]} points; at least {min_points} are needed", field)
    for i, v in enumerate(t):
        if not math.isfinite(v):
            raise _bad(
                f"{field}[{i}] = {v} is not finite; times must be finite [s]", f"{field}[{i}]"
            )
    if abs(t[0]) > 1e-12:
        raise _bad(f"{field}[0] = {t[0]} s; a task starts at t = 0 s", f"{field}[0]")
    t[0] = 0.0
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        i = int(np.flatnonzero(steps <= 0.0)[0]) + 1
        raise _bad(
            f"{field}[{i}] = {t[i]} s is not after {field}[{i - 1}] = {t[i - 1]} s; "
            "times must increase strictly",
            f"{field}[{i}]",
        )
    return t


def _validate_points(value: Any, field: str, n: int) -> np.ndarray:
    p = _numeric_array(value, field)
    if p.ndim != 2 or p.shape[1] != 3:
        raise _bad(f"{field} must be a list of [x, y, z] points [m], got shape {p.shape}", field)
    if p.shape[0] != n:
        raise _bad(f"{field} has {p.shape[0]} points but t has {n}; they must match", field)
    for i in range(n):
        if not np.all(np.isfinite(p[i])):
            raise _bad(f"{field}[{i}] = {p[i].tolist()} is not finite [m]", f"{field}[{i}]")
    return p


def _positive(
    value: Any, field: str, *, allow_zero: bool = False, upper: float | None = None
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _bad(f"{field} = {value!r} must be a number", field)
    v = float(value)
    lo_ok = v >= 0.0 if allow_zero else v > 0.0
    if not math.isfinite(v) or not lo_ok or (upper is not None and v > upper):
        rng = ("[0" if allow_zero else "(0") + (f", {upper}]" if upper is not None else ", inf)")
        raise _bad(f"{field} = {value!r} is out of range; allowed {rng}", field)
    return v


def _finite(value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise _bad(f"{field} = {value!r} must be a number", field)
    v = float(value)
    if not math.isfinite(v):
        raise _bad(f"{field} = {value!r} must be finite", field)
    return v


def _int_in(value: Any, field: str, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise _bad(f"{field} = {value!r} must be an integer in [{lo}, {hi}]", field)
    if not lo <= int(value) <= hi:
        raise _bad(f"{field} = {value} is out of range; allowed [{lo}, {hi}]", field)
    return int(value)


def _check_keys(spec: Mapping, allowed: tuple[str, ...], field: str) -> None:
    for key in spec:
        if key not in allowed:
            where = f"{field}.{key}" if field else str(key)
            raise _bad(f"unknown key {key!r} in {field or 'spec'}; allowed: {list(allowed)}", where)


# -------------------------------------------------------------------------------- time warp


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
        """``(s, s', s'', s''')`` at the 1-D times ``t``."""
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
            val = Tr * _S6(u)
            s[mask] = val if sign > 0 else D - val
            s1[mask] = _SIGMA5(u)
            s2[mask] = sign * _SIGMA5.deriv(1)(u) / Tr
            s3[mask] = _SIGMA5.deriv(2)(u) / Tr**2
        outside = (tt < 0.0) | (tt > D + Tr)
        s[tt < 0.0] = 0.0
        s[tt > D + Tr] = D
        for arr in (s1, s2, s3):
            arr[outside] = 0.0
        return s, s1, s2, s3

    def inverse(self, s: Any) -> np.ndarray:
        """Times ``t`` with ``s(t) = s`` for ``0 <= s <= D`` (bisection in the ramps)."""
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
                below = _S6(mid) < target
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
        tt = _as_times(t)
        d = _check_derivative(derivative)
        s, s1, s2, s3 = self.warp.derivatives(tt)
        f = [self.curve.evaluate(s, k) for k in range(d + 1)]
        if d == 0:
            return f[0]
        if d == 1:
            return f[1] * s1[:, None]
        if d == 2:
            return f[2] * (s1**2)[:, None] + f[1] * s2[:, None]
        return f[3] * (s1**3)[:, None] + 3.0 * f[2] * (s1 * s2)[:, None] + f[1] * s3[:, None]


# -------------------------------------------------------------------------------------- Task


@dataclass(frozen=True, eq=False, repr=False, kw_only=True)
class Task(Curve):
    """An end-effector reference position trajectory (NED, 3-D) on ``[0, duration]``.

    ``position(t) = origin + reference(t)``, where ``reference`` is the smooth offset
    trajectory with ``reference(0) = 0``; ``origin`` is ``[0, 0, 0]`` until
    :meth:`anchored` places the task at the end-effector start. Build tasks with
    :func:`load_task`.

    Attributes
    ----------
    name
        Task name (``"square"``, ..., ``"waypoints"``, ``"samples"``).
    duration
        [s].
    dt
        Suggested time step [s] for planners (``time_grid()``).
    period
        [s] for periodic tasks, else None.
    reference
        The smooth offset :class:`~planner.fourier.Curve` every planner tracks.
    raw
        The raw (possibly non-smooth) offset path, for plots and error reports.
    origin
        ``(3,)`` [m], the NED position that offset 0 is placed at.
    fourier
        The :class:`~planner.fourier.FourierSeries` behind ``reference`` (square, circle),
        else None; ``reference(t) = fourier(s(t))`` with ``s`` the ``time_warp``
        (identity if None).
    time_warp
        The :class:`TimeWarp` of a ramped task, else None.
    waypoints
        ``(t (n,), p (n, 3))`` natural waypoints (offsets) for conventional planning through
        straight segments with parabolic blends (square corners, line and ODIN ends, user
        waypoints), or None (circle, samples).
    description
        One line.
    """

    name: str
    duration: float
    dt: float
    reference: Curve
    raw: Curve
    period: float | None = None
    origin: np.ndarray = field(default_factory=lambda: _readonly(np.zeros(3)))
    fourier: FourierSeries | None = None
    time_warp: TimeWarp | None = None
    waypoints: tuple[np.ndarray, np.ndarray] | None = None
    description: str = ""
    spec: dict = field(default_factory=dict)  # JSON form reproducing the task (load_task)
    param_values: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"Task(name={self.name!r}, duration={self.duration:g}, dt={self.dt:g}, "
            f"periodic={self.periodic})"
        )

    # -- attributes -------------------------------------------------------------------
    @property
    def params(self) -> dict:
        """The task's parameters (defaults merged with overrides), a fresh JSON-able dict."""
        return copy.deepcopy(self.param_values)

    @property
    def periodic(self) -> bool:
        """True when the task is one or more whole periods of a periodic motion."""
        return self.period is not None

    @property
    def start_velocity(self) -> np.ndarray:
        """``(3,)`` reference velocity at ``t = 0`` [m/s] (0 for ramped / rest-start tasks)."""
        return self.velocity(0.0)[0]

    def to_spec(self) -> dict:
        """A JSON-able spec with ``load_task(task.to_spec())`` equivalent (origin not included)."""
        return copy.deepcopy(self.spec)

    # -- evaluation -------------------------------------------------------------------
    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k p / dt^k`` of the smooth reference at ``t`` [m/s^k], ``(len(t), 3)``, k = 0..3."""
        d = _check_derivative(derivative)
        out = self.reference.evaluate(t, d)
        if d == 0:
            out = out + self.origin
        return out

    def raw_position(self, t: Any) -> np.ndarray:
        """The raw path at ``t`` [m], ``(len(t), 3)`` (plots and error reports only)."""
        return self.raw.evaluate(t, 0) + self.origin

    def time_grid(self, dt: float | None = None) -> np.ndarray:
        """Uniform grid ``0 .. duration`` inclusive with ``n = ceil(duration / dt)`` intervals,
        spacing ``duration / n <= dt`` (``dt`` defaults to ``task.dt``) [s]."""
        step = self.dt if dt is None else _positive(dt, "dt")
        n = max(1, math.ceil(self.duration / step - 1e-9))
        return np.linspace(0.0, self.duration, n + 1)

    # -- derived tasks ----------------------------------------------------------------
    def anchored(self, p0: Any) -> Task:
        """The same task placed at ``p0`` ``(3,)`` [m, NED]: ``position(t) = p0 + offset(t)``."""
        p = _numeric_array(p0, "task.origin")
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise _bad(
                "task.origin must be a finite [x, y, z] position [m], "
                f"got {np.asarray(p0).tolist()}",
                "task.origin",
            )
        return replace(self, origin=_readonly(p))

    def with_parabolic_blends(self, blend_time: float | None = None) -> Task:
        """Conventional-planning version: straight segments through ``waypoints`` with
        parabolic blends (:func:`parabolic_blend_path`), same duration and origin; its raw
        path is the polyline through the waypoints (for the square: the exact square with
        its first corner at 0)."""
        if self.waypoints is None:
            raise _bad(
                f"task {self.name!r} has no waypoints for parabolic blends; plan it as given",
                "task",
            )
        t, p = self.waypoints
        path = parabolic_blend_path(t, p, blend_time, field="task.waypoints")
        tb = _blend_json(t, blend_time)
        spec = {"waypoints": {"t": t.tolist(), "p": p.tolist(), "blend_time": tb, "dt": self.dt}}
        return replace(
            self,
            name=f"{self.name}/parabolic-blends",
            reference=path,
            raw=_polyline(t, p),
            period=None,
            fourier=None,
            time_warp=None,
            description=f"{self.name} through its waypoints with parabolic blends",
            spec=spec,
            param_values={**self.param_values, "blend_time": tb},
        )


# -------------------------------------------------------------------- conventional planning


def _default_blend(times: np.ndarray) -> float:
    return 0.25 * float(np.min(np.diff(times)))


def _blend_json(times: np.ndarray, blend_time: Any) -> float | list[float]:
    """The (validated) blend time as JSON: a float, or a list of floats per waypoint."""
    if blend_time is None:
        return _default_blend(times)
    if np.ndim(blend_time) == 0:
        return float(blend_time)
    return [float(v) for v in np.asarray(blend_time, dtype=np.float64)]


def parabolic_blend_path(
    times: Any,
    points: Any,
    blend_time: Any = None,
    *,
    field: str = "waypoints",
) -> PiecewisePolynomial:
    """Straight segments with parabolic blends through timed waypoints (Craig 1989; Fu 1987).

    The path starts at ``points[0]`` at rest at ``times[0]`` and ends at ``points[-1]`` at
    rest at ``times[-1]``; it passes near (not through) the interior waypoints.

    Linear segment ``j`` (from waypoint ``j`` to ``j+1``, ``d_j = t_{j+1} - t_j``) has
    velocity ``v_j = (p_{j+1} - p_j) / (d_j - [j = 0] tb_0 / 2 - [j = n-1] tb_n / 2)``.
    Interior blends of duration ``tb_k`` are centred on ``t_k`` with constant acceleration
    ``(v_k - v_{k-1}) / tb_k``; they miss ``p_k`` by ``|v_k - v_{k-1}| tb_k / 8``. The
    start blend spans ``[t_0, t_0 + tb_0]`` (acceleration ``v_0 / tb_0`` from rest), the end
    blend ``[t_n - tb_n, t_n]``. The path is C1 with piecewise-constant acceleration (jerk
    0 inside the pieces, impulses at their joints).

    Parameters
    ----------
    times
        ``(n + 1,)`` waypoint times [s], ``n >= 1``, starting at 0, strictly increasing.
    points
        ``(n + 1, 3)`` waypoints [m].
    blend_time
        Blend duration ``tb`` [s], scalar or ``(n + 1,)`` per waypoint; > 0; the blends on a
        segment must fit in it (``[j=0] tb_0 + tb_{j}/2 ... <= d_j``). Default
        ``0.25 * min_j d_j``.
    field
        Field prefix used in error messages (``"task.waypoints"`` from :func:`load_task`).

    Returns
    -------
    PiecewisePolynomial
        Degree-2 pieces, ``(len(t), 3)`` from ``position/velocity/acceleration/jerk``.
    """
    t = _validate_times(times, f"{field}.t")
    p = _validate_points(points, f"{field}.p", t.shape[0])
    n = t.shape[0] - 1
    fb = f"{field}.blend_time"
    if blend_time is None:
        tb = np.full(n + 1, _default_blend(t))
    elif np.ndim(blend_time) == 0:
        tb = np.full(n + 1, _positive(blend_time, fb))
    else:
        arr = _numeric_array(blend_time, fb)
        if arr.shape != (n + 1,):
            raise _bad(
                f"{fb} must be a number or a list of {n + 1} numbers, got shape {arr.shape}", fb
            )
        tb = np.array([_positive(v, f"{fb}[{i}]") for i, v in enumerate(arr)])
    d = np.diff(t)
    # time each segment gives to blends: full blend at the ends, half blend at via points
    occ_start = np.where(np.arange(n) == 0, tb[:-1], 0.5 * tb[:-1])
    occ_end = np.where(np.arange(n) == n - 1, tb[1:], 0.5 * tb[1:])
    over = occ_start + occ_end - d
    if np.any(over > 1e-12 * np.maximum(d, 1.0)):
        j = int(np.argmax(over))
        raise _bad(
            f"{fb} = {blend_time!r} s is too long: the blends on segment {j} "
            f"(t = {t[j]} .. {t[j + 1]} s) need {occ_start[j] + occ_end[j]:.6g} s > "
            f"{d[j]:.6g} s; the default is 0.25 * shortest segment = {_default_blend(t):.6g} s",
            fb,
        )
    eff = d.copy()
    eff[0] -= 0.5 * tb[0]
    eff[-1] -= 0.5 * tb[-1]
    v = (p[1:] - p[:-1]) / eff[:, None]  # (n, 3) segment velocities

    def line(j: int, tt: float) -> np.ndarray:  # position of segment j's line at time tt
        ref = t[j] + (0.5 * tb[0] if j == 0 else 0.0)
        return p[j] + v[j] * (tt - ref)

    breaks: list[float] = []
    coeffs: list[np.ndarray] = []

    def add(t0: float, t1: float, c0: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> None:
        if t1 - t0 > 1e-12 * max(1.0, abs(t1)):
            if not breaks:
                breaks.append(t0)
            breaks.append(t1)
            coeffs.append(np.stack([c0, c1, c2]))

    # start blend from rest
    a0 = v[0] / tb[0]
    add(t[0], t[0] + tb[0], p[0], np.zeros(3), 0.5 * a0)
    for j in range(n):
        seg_start = t[j] + (tb[0] if j == 0 else 0.5 * tb[j])
        seg_end = t[j + 1] - (tb[-1] if j == n - 1 else 0.5 * tb[j + 1])
        add(seg_start, seg_end, line(j, seg_start), v[j], np.zeros(3))
        if j < n - 1:  # via blend at waypoint j+1
            k = j + 1
            b0 = t[k] - 0.5 * tb[k]
            acc = (v[k] - v[j]) / tb[k]
            add(b0, t[k] + 0.5 * tb[k], line(j, b0), v[j], 0.5 * acc)
    # end blend to rest
    b0 = t[-1] - tb[-1]
    add(b0, t[-1], line(n - 1, b0), v[-1], -0.5 * v[-1] / tb[-1])
    # tiny rounding at the joints: the breaks must be strictly increasing and end at t[-1]
    breaks[-1] = float(t[-1])
    return PiecewisePolynomial(np.array(breaks), np.array(coeffs))


def cubic_spline_path(
    times: Any, points: Any, boundary: str = "natural", *, field: str = "samples"
) -> PiecewisePolynomial:
    """C2 cubic spline through samples ``(t_i, p_i)`` (numpy only, tridiagonal solve).

    Second derivatives ``M_i`` solve ``h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} =
    6 (delta_i - delta_{i-1})`` with ``delta_i = (p_{i+1} - p_i) / h_i``, closed by
    ``boundary="natural"`` (``M_0 = M_n = 0``) or ``"rest"`` (zero velocity at both ends:
    ``2 h_0 M_0 + h_0 M_1 = 6 delta_0``, ``h_{n-1} M_{n-1} + 2 h_{n-1} M_n = -6 delta_{n-1}``).
    The spline interpolates every sample exactly; its jerk is piecewise constant.
    """
    t = _validate_times(times, f"{field}.t")
    p = _validate_points(points, f"{field}.p", t.shape[0])
    if boundary not in ("natural", "rest"):
        raise _bad(
            f"{field}.boundary = {boundary!r}; allowed: ['natural', 'rest']", f"{field}.boundary"
        )
    n = t.shape[0] - 1
    h = np.diff(t)
    delta = np.diff(p, axis=0) / h[:, None]  # (n, 3)
    # tridiagonal system over M_0..M_n: sub (lower), diag, sup (upper), rhs
    lower = np.zeros(n + 1)
    diag = np.ones(n + 1)
    upper = np.zeros(n + 1)
    rhs = np.zeros((n + 1, 3))
    if n >= 2:
        lower[1:n] = h[:-1]
        diag[1:n] = 2.0 * (h[:-1] + h[1:])
        upper[1:n] = h[1:]
        rhs[1:n] = 6.0 * (delta[1:] - delta[:-1])
    if boundary == "rest":
        diag[0], upper[0], rhs[0] = 2.0 * h[0], h[0], 6.0 * delta[0]
        lower[n], diag[n], rhs[n] = h[-1], 2.0 * h[-1], -6.0 * delta[-1]
    # Thomas algorithm (diagonally dominant)
    cp = np.zeros(n + 1)
    dp = np.zeros((n + 1, 3))
    cp[0] = upper[0] / diag[0]
    dp[0] = rhs[0] / diag[0]
    for i in range(1, n + 1):
        den = diag[i] - lower[i] * cp[i - 1]
        cp[i] = upper[i] / den
        dp[i] = (rhs[i] - lower[i] * dp[i - 1]) / den
    M = np.zeros((n + 1, 3))
    M[n] = dp[n]
    for i in range(n - 1, -1, -1):
        M[i] = dp[i] - cp[i] * M[i + 1]
    c = np.zeros((n, 4, 3))
    c[:, 0] = p[:-1]
    c[:, 1] = delta - h[:, None] * (2.0 * M[:-1] + M[1:]) / 6.0
    c[:, 2] = 0.5 * M[:-1]
    c[:, 3] = (M[1:] - M[:-1]) / (6.0 * h[:, None])
    return PiecewisePolynomial(t, c)


# ------------------------------------------------------------------------------ named tasks

_DESCRIPTIONS = {
    "square": "2k x 2k square in the horizontal plane, period 2L = 10 s, 0.8 m/s "
    "(paper eqs. 18-19), Fourier series truncated at p1 = 30",
    "circle": "circle of diameter 2.65 m in the horizontal plane in 20 s (paper section 5.2)",
    "line": "10 m straight line in 15 s, trapezoidal velocity with smooth ramps "
    "(paper section 6.2)",
    "odin-depth-sway-surge": "2 m down in 120 s, 2 m in y in 120 s, 2 m in x in 120 s, "
    "hover 40 s, trapezoidal velocity (paper section 4.3)",
}

_DEFAULTS: dict[str, dict[str, Any]] = {
    "square": {"k": 1.0, "period": 10.0, "harmonics": 30, "cycles": 1, "ramp": False, "dt": 0.05},
    "circle": {"diameter": 2.65, "period": 20.0, "cycles": 1, "ramp": False, "dt": 0.05},
    "line": {
        "length": 10.0,
        "duration": 15.0,
        "direction": [1.0, 0.0, 0.0],
        "accel_fraction": 0.2,
        "dt": 0.05,
    },
    "odin-depth-sway-surge": {
        "depth": 2.0,
        "sway": 2.0,
        "surge": 2.0,
        "segment_time": 120.0,
        "hover_time": 40.0,
        "accel_fraction": 0.2,
        "dt": 0.5,
    },
}


def list_tasks() -> dict[str, str]:
    """Named tasks: ``{name: one-line description}`` (ordered)."""
    return dict(_DESCRIPTIONS)


def task_parameters(name: str) -> dict[str, Any]:
    """Default parameters of a named task (a fresh dict)."""
    if name not in _DEFAULTS:
        raise UnknownNameError(
            f"unknown task {name!r}; valid names: {sorted(_DEFAULTS)}", field="task.name"
        )
    return copy.deepcopy(_DEFAULTS[name])


def _ramp_time(value: Any, period: float, base: float, field: str) -> float:
    """0 for no ramp; ``period / 4`` for True; else seconds in (0, base]."""
    if value is False or value is None:
        return 0.0
    if value is True:
        return min(0.25 * period, base)
    v = _positive(value, field, allow_zero=True, upper=base)
    return v


def _periodic_task(
    name: str,
    series: FourierSeries,
    raw: Curve,
    cycles: int,
    ramp: float,
    dt: float,
    params: dict,
    waypoints: tuple[np.ndarray, np.ndarray] | None,
) -> Task:
    D = cycles * series.period
    if ramp > 0.0:
        warp = TimeWarp(D, ramp)
        if waypoints is not None:
            waypoints = (_readonly(warp.inverse(waypoints[0])), waypoints[1])
        return Task(
            name=name,
            duration=warp.duration,
            dt=dt,
            reference=warp.apply(series),
            raw=warp.apply(raw),
            fourier=series,
            time_warp=warp,
            waypoints=waypoints,
            description=_DESCRIPTIONS[name],
            spec={"name": name, "params": copy.deepcopy(params)},
            param_values=copy.deepcopy(params),
        )
    return Task(
        name=name,
        duration=D,
        dt=dt,
        reference=series,
        raw=raw,
        period=series.period,
        fourier=series,
        waypoints=waypoints,
        description=_DESCRIPTIONS[name],
        spec={"name": name, "params": copy.deepcopy(params)},
        param_values=copy.deepcopy(params),
    )


def _square(params: dict) -> Task:
    f = "task.params"
    k = _positive(params["k"], f"{f}.k")
    P = _positive(params["period"], f"{f}.period")
    p1 = _int_in(params["harmonics"], f"{f}.harmonics", 1, _MAX_HARMONICS)
    cycles = _int_in(params["cycles"], f"{f}.cycles", 1, 1000)
    ramp = _ramp_time(params["ramp"], P, cycles * P, f"{f}.ramp")
    dt = _positive(params["dt"], f"{f}.dt", upper=cycles * P)
    L = 0.5 * P
    g = 4.0 * k / L  # side speed [m/s]
    # eqs. 18-19 on one period: pieces of L/2 (ascending coefficients [c0, c1])
    one = [
        ((-k, g), (k, 0.0)),
        ((k, 0.0), (k, -g)),
        ((k, -g), (-k, 0.0)),
        ((-k, 0.0), (-k, g)),
    ]
    breaks = [0.0]
    coeffs = []
    for c in range(cycles):
        for j, (cx, cy) in enumerate(one):
            breaks.append(c * P + (j + 1) * 0.5 * L)
            coeffs.append(np.array([[cx[0], cy[0], 0.0], [cx[1], cy[1], 0.0]]))
    raw_abs = PiecewisePolynomial(np.array(breaks), np.array(coeffs))
    series = fourier_series(
        lambda t: raw_abs.evaluate(t), P, p1, n_samples=max(_SQUARE_FFT_SAMPLES, 64 * p1)
    )
    shift = series.evaluate(0.0)[0]
    series = series.shifted(-shift)
    raw_c = raw_abs.coeffs.copy()
    raw_c[:, 0, :] -= shift
    raw = PiecewisePolynomial(raw_abs.breaks, raw_c)
    wt = 0.5 * L * np.arange(4 * cycles + 1)
    wp = raw_abs.evaluate(wt) - raw_abs.evaluate(0.0)
    return _periodic_task(
        "square", series, raw, cycles, ramp, dt, params, (_readonly(wt), _readonly(wp))
    )


def _circle(params: dict) -> Task:
    f = "task.params"
    diameter = _positive(params["diameter"], f"{f}.diameter")
    P = _positive(params["period"], f"{f}.period")
    cycles = _int_in(params["cycles"], f"{f}.cycles", 1, 1000)
    ramp = _ramp_time(params["ramp"], P, cycles * P, f"{f}.ramp")
    dt = _positive(params["dt"], f"{f}.dt", upper=cycles * P)
    R = 0.5 * diameter
    series = FourierSeries(P, [-R, 0.0, 0.0], [[R, 0.0, 0.0]], [[0.0, R, 0.0]])
    return _periodic_task("circle", series, series, cycles, ramp, dt, params, None)


def _rest_to_rest_task(name: str, moves: list, fraction: float, dt: float, params: dict) -> Task:
    smooth = _moves_path(moves, fraction, smooth=True)
    raw = _moves_path(moves, fraction, smooth=False)
    ends = [0.0]
    pts = [np.zeros(3)]
    for T, delta in moves:
        ends.append(ends[-1] + T)
        pts.append(pts[-1] + (0.0 if delta is None else np.asarray(delta, dtype=np.float64)))
    return Task(
        name=name,
        duration=float(smooth.breaks[-1]),
        dt=dt,
        reference=smooth,
        raw=raw,
        waypoints=(_readonly(ends), _readonly(pts)),
        description=_DESCRIPTIONS[name],
        spec={"name": name, "params": copy.deepcopy(params)},
        param_values=copy.deepcopy(params),
    )


def _line(params: dict) -> Task:
    f = "task.params"
    length = _positive(params["length"], f"{f}.length")
    T = _positive(params["duration"], f"{f}.duration")
    frac = _positive(params["accel_fraction"], f"{f}.accel_fraction", upper=0.5)
    dt = _positive(params["dt"], f"{f}.dt", upper=T)
    direction = _numeric_array(params["direction"], f"{f}.direction")
    if direction.shape != (3,) or not np.all(np.isfinite(direction)):
        raise _bad(
            f"{f}.direction must be a finite [x, y, z] vector, got {params['direction']!r}",
            f"{f}.direction",
        )
    norm = float(np.linalg.norm(direction))
    if norm < 1e-12:
        raise _bad(f"{f}.direction = {params['direction']!r} must be non-zero", f"{f}.direction")
    params = {**params, "direction": [float(x) for x in direction]}
    return _rest_to_rest_task("line", [(T, direction / norm * length)], frac, dt, params)


def _odin(params: dict) -> Task:
    f = "task.params"
    depth = _finite(params["depth"], f"{f}.depth")
    sway = _finite(params["sway"], f"{f}.sway")
    surge = _finite(params["surge"], f"{f}.surge")
    Ts = _positive(params["segment_time"], f"{f}.segment_time")
    Th = _positive(params["hover_time"], f"{f}.hover_time", allow_zero=True)
    frac = _positive(params["accel_fraction"], f"{f}.accel_fraction", upper=0.5)
    dt = _positive(params["dt"], f"{f}.dt", upper=3 * Ts + Th)
    moves: list[tuple[float, Any]] = [
        (Ts, [0.0, 0.0, depth]),
        (Ts, [0.0, sway, 0.0]),
        (Ts, [surge, 0.0, 0.0]),
    ]
    if Th > 0.0:
        moves.append((Th, None))
    return _rest_to_rest_task("odin-depth-sway-surge", moves, frac, dt, params)


_BUILDERS: dict[str, Callable[[dict], Task]] = {
    "square": _square,
    "circle": _circle,
    "line": _line,
    "odin-depth-sway-surge": _odin,
}


# ---------------------------------------------------------------------------- user tasks


def _user_dt(spec: Mapping, duration: float, field: str) -> float:
    if "dt" in spec:
        return _positive(spec["dt"], f"{field}.dt", upper=duration)
    return min(0.05, duration / 100.0)


def _waypoint_task(spec: Any) -> Task:
    fw = "task.waypoints"
    if not isinstance(spec, Mapping):
        raise _bad(f"{fw} must be an object with keys t, p (blend_time, dt)", fw)
    _check_keys(spec, ("t", "p", "blend_time", "dt"), fw)
    for key in ("t", "p"):
        if key not in spec:
            raise _bad(f"{fw}.{key} is missing", f"{fw}.{key}")
    t = _validate_times(spec["t"], f"{fw}.t")
    p = _validate_points(spec["p"], f"{fw}.p", t.shape[0])
    p = p - p[0]
    tb = spec.get("blend_time")
    path = parabolic_blend_path(t, p, tb, field=fw)
    duration = float(t[-1])
    dt = _user_dt(spec, duration, fw)
    tb_out = _blend_json(t, tb)
    return Task(
        name="waypoints",
        duration=duration,
        dt=dt,
        reference=path,
        raw=_polyline(t, p),
        waypoints=(_readonly(t), _readonly(p)),
        description=f"{len(t)} waypoints, straight segments with parabolic blends",
        spec={"waypoints": {"t": t.tolist(), "p": p.tolist(), "blend_time": tb_out, "dt": dt}},
        param_values={"blend_time": tb_out, "dt": dt},
    )


def _samples_task(spec: Any) -> Task:
    fs = "task.samples"
    if not isinstance(spec, Mapping):
        raise _bad(f"{fs} must be an object with keys t, p (boundary, dt)", fs)
    _check_keys(spec, ("t", "p", "boundary", "dt"), fs)
    for key in ("t", "p"):
        if key not in spec:
            raise _bad(f"{fs}.{key} is missing", f"{fs}.{key}")
    t = _validate_times(spec["t"], f"{fs}.t")
    p = _validate_points(spec["p"], f"{fs}.p", t.shape[0])
    p = p - p[0]
    boundary = spec.get("boundary", "natural")
    path = cubic_spline_path(t, p, boundary, field=fs)
    duration = float(t[-1])
    dt = _user_dt(spec, duration, fs)
    return Task(
        name="samples",
        duration=duration,
        dt=dt,
        reference=path,
        raw=_polyline(t, p),
        description=f"{len(t)} samples, C2 cubic spline ({boundary} ends)",
        spec={"samples": {"t": t.tolist(), "p": p.tolist(), "boundary": boundary, "dt": dt}},
        param_values={"boundary": boundary, "dt": dt},
    )


def load_task(name_or_spec: str | Mapping | Task, **params: Any) -> Task:
    """Build a :class:`Task` from a name, a spec dict, or return a Task unchanged.

    Parameters
    ----------
    name_or_spec
        * a task name (``list_tasks()``), e.g. ``"square"``;
        * ``{"name": "square", "params": {"harmonics": 10, "ramp": True}}``;
        * ``{"waypoints": {"t": [...], "p": [[x, y, z], ...], "blend_time": tb, "dt": dt}}``;
        * ``{"samples": {"t": [...], "p": [[x, y, z], ...], "boundary": "natural", "dt": dt}}``;
        * a :class:`Task` (returned as is; no ``params`` allowed).
    **params
        Parameters of a named task, overriding the spec's ``params`` (see
        :func:`task_parameters` for the defaults).

    Raises
    ------
    UnknownNameError
        Unknown task name (``field="task.name"``; the message lists the valid names).
    InvalidRequestError
        Bad spec or parameter; ``field`` names it, e.g. ``"task.waypoints.t[3]"``,
        ``"task.params.harmonics"``.
    """
    if isinstance(name_or_spec, Task):
        if params:
            raise _bad("parameters cannot be given with a Task object", "task.params")
        return name_or_spec
    if isinstance(name_or_spec, str):
        spec: Mapping = {"name": name_or_spec}
    elif isinstance(name_or_spec, Mapping):
        spec = name_or_spec
    else:
        raise _bad(
            f"task must be a name, a spec object or a Task, got {type(name_or_spec).__name__}",
            "task",
        )
    kinds = [k for k in ("name", "waypoints", "samples") if k in spec]
    if len(kinds) != 1:
        raise _bad(
            "task spec must have exactly one of 'name', 'waypoints', 'samples'; "
            f"got {sorted(spec)}",
            "task",
        )
    kind = kinds[0]
    if kind == "name":
        _check_keys(spec, ("name", "params"), "task")
        name = spec["name"]
        if not isinstance(name, str) or name not in _BUILDERS:
            raise UnknownNameError(
                f"unknown task {name!r}; valid names: {list(_BUILDERS)}", field="task.name"
            )
        given = spec.get("params", {})
        if given is None:
            given = {}
        if not isinstance(given, Mapping):
            raise _bad(f"task.params must be an object, got {type(given).__name__}", "task.params")
        merged = copy.deepcopy(_DEFAULTS[name])
        for key, value in {**given, **params}.items():
            if key not in merged:
                raise _bad(
                    f"unknown parameter {key!r} for task {name!r}; allowed: {list(merged)}",
                    f"task.params.{key}",
                )
            merged[key] = copy.deepcopy(value)
        return _BUILDERS[name](merged)
    if params:
        raise _bad(f"parameters apply to named tasks only, not to {kind!r} tasks", "task.params")
    _check_keys(spec, (kind,), "task")
    if kind == "waypoints":
        return _waypoint_task(spec["waypoints"])
    return _samples_task(spec["samples"])

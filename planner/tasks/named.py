"""Named tasks of the paper: square, circle, line and ODIN depth-sway-surge.

``list_tasks()`` names them, ``task_parameters(name)`` gives their default parameters; a
spec overrides them through ``load_task`` (:mod:`planner.tasks.specs` checks the values
and calls the builders here with numbers in range).

``square``
    Paper eqs. 18-19: the ``2k x 2k`` square in the horizontal x-y plane (``z = 0``),
    period ``2L`` (``k = 1 m``, ``L = 5 s``), each side in ``L/2`` at ``4k/L = 0.8 m/s``.
    Raw path: eqs. 18-19, corners ``(-k, k) -> (k, k) -> (k, -k) -> (-k, -k)`` at
    ``t = 0, L/2, L, 3L/2``. Smooth reference: its Fourier series truncated at
    ``p1 = harmonics = 30`` with coefficients computed numerically
    (:func:`~planner.tasks.fourier.fourier_series`; the paper's printed ``a_0`` and ``b_r`` do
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
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from numpy.polynomial import Polynomial

from models._arrays import readonly
from models.errors import UnknownNameError
from planner.requests.named_tasks import NAMED_TASKS
from planner.tasks.curves import Curve, PiecewisePolynomial
from planner.tasks.fourier import FourierSeries, fourier_series
from planner.tasks.smoothstep import SMOOTHSTEP_INTEGRAL
from planner.tasks.task import Task
from planner.tasks.warp import TimeWarp

__all__ = ["circle", "line", "list_tasks", "odin", "square", "task_parameters"]

_SQUARE_FFT_SAMPLES = 65536


def list_tasks() -> dict[str, str]:
    """Named tasks: ``{name: one-line description}`` (ordered)."""
    return {name: model.description for name, model in NAMED_TASKS.items()}


def task_parameters(name: str) -> dict[str, Any]:
    """Default parameters of a named task (a fresh dict; the declared model's defaults)."""
    if name not in NAMED_TASKS:
        raise UnknownNameError(
            f"unknown task {name!r}; valid names: {sorted(NAMED_TASKS)}", field="task.name"
        )
    return NAMED_TASKS[name]().model_dump()


def _named_fields(name: str, params: dict) -> dict[str, Any]:
    """The Task fields every named task fills alike: name, description, spec, parameters."""
    return dict(
        name=name,
        description=NAMED_TASKS[name].description,
        spec={"name": name, "params": copy.deepcopy(params)},
        param_values=copy.deepcopy(params),
    )


# ------------------------------------------------------------------ periodic: square, circle


def _periodic_task(
    name: str,
    series: FourierSeries,
    raw: Curve,
    cycles: int,
    ramp_time: float,
    dt: float,
    params: dict,
    waypoints: tuple[np.ndarray, np.ndarray] | None,
) -> Task:
    """``cycles`` periods of ``series``, time-warped when ``ramp_time > 0``."""
    D = cycles * series.period
    common = dict(_named_fields(name, params), dt=dt, fourier=series)
    if ramp_time > 0.0:
        warp = TimeWarp(D, ramp_time)
        if waypoints is not None:
            waypoints = (readonly(warp.inverse(waypoints[0])), waypoints[1])
        return Task(
            duration=warp.duration,
            reference=warp.apply(series),
            raw=warp.apply(raw),
            time_warp=warp,
            waypoints=waypoints,
            **common,
        )
    return Task(
        duration=D, reference=series, raw=raw, period=series.period, waypoints=waypoints, **common
    )


def square(
    *,
    k: float,
    period: float,
    harmonics: int,
    cycles: int,
    ramp_time: float,
    dt: float,
    params: dict,
) -> Task:
    """The square of eqs. 18-19 and its truncated Fourier series.

    Parameters
    ----------
    k
        Half side [m].
    period
        ``P = 2L`` [s], one lap.
    harmonics
        ``p1``, harmonics kept in the series.
    cycles
        Laps.
    ramp_time
        ``T_r`` [s] of the time warp, 0 for none.
    dt
        Suggested time step [s].
    params
        The parameters as given, recorded in ``task.params`` and ``task.to_spec()``.
    """
    L = 0.5 * period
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
            breaks.append(c * period + (j + 1) * 0.5 * L)
            coeffs.append(np.array([[cx[0], cy[0], 0.0], [cx[1], cy[1], 0.0]]))
    raw_abs = PiecewisePolynomial.from_pieces(np.array(breaks), np.array(coeffs))
    n_samples = max(_SQUARE_FFT_SAMPLES, 64 * harmonics)
    series = fourier_series(lambda t: raw_abs.evaluate(t), period, harmonics, n_samples=n_samples)
    shift = series.evaluate(0.0)[0]
    series = series.shifted(-shift)
    raw_c = np.array(coeffs)
    raw_c[:, 0, :] -= shift
    raw = PiecewisePolynomial.from_pieces(raw_abs.breaks, raw_c)
    wt = 0.5 * L * np.arange(4 * cycles + 1)
    wp = raw_abs.evaluate(wt) - raw_abs.evaluate(0.0)
    return _periodic_task(
        "square", series, raw, cycles, ramp_time, dt, params, (readonly(wt), readonly(wp))
    )


def circle(
    *, diameter: float, period: float, cycles: int, ramp_time: float, dt: float, params: dict
) -> Task:
    """The circle of section 5.2: ``x = R (cos wt - 1)``, ``y = R sin wt`` (diameter [m],
    period [s]; other arguments as for :func:`square`)."""
    R = 0.5 * diameter
    series = FourierSeries(period, [-R, 0.0, 0.0], [[R, 0.0, 0.0]], [[0.0, R, 0.0]])
    return _periodic_task("circle", series, series, cycles, ramp_time, dt, params, None)


# ------------------------------------------------------------------ rest to rest: line, ODIN

_DEG = 6  # degree of every piece of a move (the smoothstep's integral)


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
        S = SMOOTHSTEP_INTEGRAL.coef
        ramp = Polynomial([v * ta * s / ta**k for k, s in enumerate(S)])  # s(tau)
    else:
        ramp = Polynomial([0.0, 0.0, 0.5 * v / ta])
    dec = 1.0 - ramp(Polynomial([ta, -1.0]))  # deceleration: s(tau) = 1 - ramp(ta - tau)
    pieces = [_pad(ramp.coef)]
    breaks = [t_start, t_start + ta]
    if T - 2.0 * ta > 1e-12 * T:
        pieces.append(_pad(np.array([0.5 * v * ta, v])))
        breaks.append(t_start + T - ta)
    pieces.append(_pad(dec.coef))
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
    return PiecewisePolynomial.from_pieces(np.array(breaks), np.array(coeffs))


def _rest_to_rest_task(name: str, moves: list, fraction: float, dt: float, params: dict) -> Task:
    smooth = _moves_path(moves, fraction, smooth=True)
    raw = _moves_path(moves, fraction, smooth=False)
    ends = [0.0]
    pts = [np.zeros(3)]
    for T, delta in moves:
        ends.append(ends[-1] + T)
        pts.append(pts[-1] + (0.0 if delta is None else np.asarray(delta, dtype=np.float64)))
    return Task(
        duration=float(smooth.breaks[-1]),
        dt=dt,
        reference=smooth,
        raw=raw,
        waypoints=(readonly(ends), readonly(pts)),
        **_named_fields(name, params),
    )


def line(
    *,
    length: float,
    duration: float,
    direction: np.ndarray,
    accel_fraction: float,
    dt: float,
    params: dict,
) -> Task:
    """The straight line of section 6.2, from rest to rest.

    Parameters
    ----------
    length
        [m].
    duration
        [s].
    direction
        ``(3,)`` non-zero direction (any length) in NED.
    accel_fraction
        Ramp time over duration, in ``(0, 0.5]``.
    dt, params
        As for :func:`square`.
    """
    delta = direction / float(np.linalg.norm(direction)) * length
    return _rest_to_rest_task("line", [(duration, delta)], accel_fraction, dt, params)


def odin(
    *,
    depth: float,
    sway: float,
    surge: float,
    segment_time: float,
    hover_time: float,
    accel_fraction: float,
    dt: float,
    params: dict,
) -> Task:
    """ODIN's depth, sway and surge moves of section 4.3 (each ``segment_time`` [s]), then a
    hover of ``hover_time`` [s] (none if 0); depth, sway, surge in [m] along +z, +y, +x."""
    moves: list[tuple[float, Any]] = [
        (segment_time, [0.0, 0.0, depth]),
        (segment_time, [0.0, sway, 0.0]),
        (segment_time, [surge, 0.0, 0.0]),
    ]
    if hover_time > 0.0:
        moves.append((hover_time, None))
    return _rest_to_rest_task("odin-depth-sway-surge", moves, accel_fraction, dt, params)

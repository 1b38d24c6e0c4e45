"""Holding station against a current: can the healthy actuators carry the steady load?

Before planning in a current, the planners ask whether the robot can at least stay where
it starts. At rest in the water's flow the generalised force needed is the bias of the
dynamics at zero velocity, ``tau_hold = bias(q_0, 0, v_c)`` (the hydrodynamic load of the
relative flow ``-v_c`` on the hull and every link, Munk moments, gravity and buoyancy).
Its **share** of the healthy actuators' capacity is the LP

.. math::
    s(\\tau) = \\min_{F, s} s \\quad \\text{s.t.}\\quad E F = \\tau,\\quad
    s\\,F_{min,i} \\le F_i \\le s\\,F_{max,i}\\ \\text{(healthy)},\\quad F_i = 0\\
    \\text{(failed)}

(scipy's HiGHS, about 2 ms): the smallest fraction of every actuator's limit that holds
the robot. The current is held when ``s <= 1 - reserve``. The vehicle may turn to face
the current: when the start heading does not hold, headings within ``yaw_0 +- band`` are
tried (the NLP's heading band; any heading for the closed forms). This is a necessary
condition only (a moving robot meets other relative flows), checked for every fault set
of the plan.

:func:`check_current_authority` raises :class:`~models.errors.InfeasibleProblemError`
naming the current's direction, the load, the failed actuators, the time and the largest
current the remaining actuators hold in that direction (bisection on the speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from models.dynamics import Dynamics
from models.errors import InfeasibleProblemError

__all__ = ["HoldingLoad", "check_current_authority", "describe_current", "hold_share"]

#: Headings tried on each side of the start heading when it does not hold (plus the ends).
_HEADINGS = 36
#: Bisection steps on the current speed for the message (resolution 2^-14 of it).
_BISECTION = 14


def hold_share(E: np.ndarray, tau: np.ndarray, limits: np.ndarray, mask: np.ndarray) -> float:
    """The smallest share ``s`` of its limits every healthy actuator needs to produce
    ``tau`` (module docstring); ``inf`` when no force within any multiple of the limits
    does (no authority in that direction)."""
    p = E.shape[1]
    lo, hi = limits[:, 0], limits[:, 1]
    on = (mask > 0.5) & (hi > lo)
    # variables [F (p), s]; rows: F_i - s hi_i <= 0 and -F_i + s lo_i <= 0 for healthy i
    rows = np.flatnonzero(on)
    A_ub = np.zeros((2 * rows.size, p + 1))
    A_ub[np.arange(rows.size), rows] = 1.0
    A_ub[np.arange(rows.size), p] = -hi[rows]
    A_ub[rows.size + np.arange(rows.size), rows] = -1.0
    A_ub[rows.size + np.arange(rows.size), p] = lo[rows]
    bounds = [(None, None) if on[i] else (0.0, 0.0) for i in range(p)] + [(0.0, None)]
    c = np.zeros(p + 1)
    c[p] = 1.0
    res = linprog(
        c,
        A_ub=A_ub,
        b_ub=np.zeros(2 * rows.size),
        A_eq=np.hstack([E, np.zeros((E.shape[0], 1))]),
        b_eq=tau,
        bounds=bounds,
        method="highs",
    )
    return float(res.x[p]) if res.status == 0 else math.inf


@dataclass(frozen=True)
class HoldingLoad:
    """The station-keeping load of a plan in a current (JSON-able with :meth:`stats`).

    Attributes
    ----------
    current : (3,) NED [m/s]
    share : float
        Largest over the plan's fault sets of :func:`hold_share` at the start pose (at
        the best heading of the band where the start heading does not hold): the share
        of the healthy actuators' limits holding station takes, the thrust budget the
        current uses before any motion.
    at_time : float
        Start [s] of the fault set of that share.
    tau : (6+n,) [N, N m]
        ``bias(q_0, 0, v_c)`` at the start pose.
    """

    current: np.ndarray
    share: float
    at_time: float
    tau: np.ndarray

    def stats(self) -> dict:
        return {
            "current": [float(x) for x in self.current],
            "speed": float(np.linalg.norm(self.current)),
            "towards_deg": _bearing(self.current),
            "hold_share": self.share,
            "hold_share_time": self.at_time,
            "hold_load": [float(x) for x in self.tau],
        }


def _bearing(v: np.ndarray) -> float:
    """Compass bearing [deg] the horizontal part of ``v`` points to (0 north, 90 east)."""
    return float(np.degrees(np.arctan2(v[1], v[0])) % 360.0)


def describe_current(v_c: np.ndarray) -> str:
    """``"0.3 m/s towards 090 deg (NED [0, 0.3, 0])"``."""
    speed = float(np.linalg.norm(v_c))
    vec = ", ".join(f"{x:.3g}" for x in v_c)
    return f"{speed:.3g} m/s towards {_bearing(v_c):03.0f} deg (NED [{vec}] m/s)"


def check_current_authority(
    dyn: Dynamics,
    q0: np.ndarray,
    current: np.ndarray,
    masks: np.ndarray,
    t: np.ndarray,
    limits: np.ndarray | None = None,
    reserve: float = 0.0,
    heading_band: float = math.pi,
) -> HoldingLoad:
    """The robot can hold station at ``q0`` in ``current`` with every fault set of
    ``masks``, or :class:`~models.errors.InfeasibleProblemError` says why not.

    Parameters
    ----------
    dyn
        The robot's dynamics.
    q0
        (6+n,) start coordinates.
    current
        (3,) NED [m/s].
    masks
        (N, p) 0/1 health per interval; ``t`` (N+1,) [s] the node times.
    limits
        (p, 2) actuator limits [N, N m] (default the robot's).
    reserve
        Share of every limit kept free, in [0, 1) (the NLP's thrust reserve).
    heading_band
        The vehicle may turn within ``yaw_0 +- heading_band`` [rad] to face the current.
    """
    robot = dyn.robot
    E = np.asarray(robot.allocation_matrix, dtype=float)
    lim = np.asarray(robot.actuator_limits if limits is None else limits, dtype=float)
    v_c = np.asarray(current, dtype=float)
    q0 = np.asarray(q0, dtype=float)
    keep = 1.0 - reserve
    zero = np.zeros(robot.n_dof)

    def load(yaw: float, scale: float = 1.0) -> np.ndarray:
        q = q0.copy()
        q[5] = yaw
        return np.asarray(dyn.bias(q, zero, current=scale * v_c), dtype=float)

    def share_at(scale: float, yaw: float, mask: np.ndarray) -> float:
        return hold_share(E, load(yaw, scale), lim, mask)

    tau0 = load(float(q0[5]))
    worst, worst_time = 0.0, float(t[0])
    seen: set[bytes] = set()
    for k in range(masks.shape[0]):
        key = (masks[k] > 0.5).tobytes()
        if key in seen:
            continue
        seen.add(key)
        share = hold_share(E, tau0, lim, masks[k])
        if share <= keep:
            if share > worst:
                worst, worst_time = share, float(t[k])
            continue
        best_yaw, best = _best_heading(E, lim, masks[k], load, float(q0[5]), heading_band)
        if best <= keep:  # the vehicle can turn to a heading that holds
            if best > worst:
                worst, worst_time = best, float(t[k])
            continue
        _refuse(robot, v_c, tau0, masks[k], t[k], keep, best_yaw, share_at)
    return HoldingLoad(v_c, worst, worst_time, tau0)


def _best_heading(E, lim, mask, load, yaw0: float, band: float) -> tuple[float, float]:
    """The heading within ``yaw0 +- band`` with the smallest hold share, and that share."""
    half = min(band, math.pi)
    yaws = yaw0 + np.linspace(-half, half, 2 * _HEADINGS + 1)
    shares = [hold_share(E, load(float(y)), lim, mask) for y in yaws]
    i = int(np.argmin(shares))
    return float(yaws[i]), float(shares[i])


def _refuse(robot, v_c, tau0, mask, t_k: float, keep: float, yaw: float, share_at) -> None:
    """Raise the refusal: the current, its load, the faults, and the largest speed held
    (at the best heading ``yaw``; ``share_at(scale, yaw, mask)`` is the hold share of
    ``scale * v_c``)."""
    lo, hi = 0.0, 1.0
    for _ in range(_BISECTION):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if share_at(mid, yaw, mask) <= keep else (lo, mid)
    dof = ["surge", "sway", "heave", "roll", "pitch", "yaw", *robot.dof_names[6:]]
    units = ["N"] * 3 + ["N m"] * (len(dof) - 3)
    order = np.argsort(-np.abs(tau0))
    big = [i for i in order[:3] if abs(tau0[i]) > 1e-3 * max(1.0, np.abs(tau0).max())]
    needs = ", ".join(f"{dof[i]} {tau0[i]:+.4g} {units[i]}" for i in big)
    failed = [robot.actuator_names[j] for j in np.flatnonzero(mask < 0.5)]
    faults = f"with {', '.join(failed)} failed " if failed else ""
    speed = float(np.linalg.norm(v_c))
    raise InfeasibleProblemError(
        f"environment.current: {describe_current(v_c)} cannot be held: station keeping at "
        f"the start pose needs {needs}, and {faults}from t = {t_k:.3f} s the remaining "
        f"actuators within {keep:.0%} of their limits hold at most {lo * speed:.3g} m/s "
        "in this direction at any allowed heading",
        field="environment.current",
    )

"""The result of a closed-loop run: :class:`Rollout` (time series, settings, metrics) and
its figures of merit (:func:`rollout_metrics`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

__all__ = ["Rollout", "metrics_of", "rollout_metrics"]

_SAT_TOL = 1e-3  # relative: |F| >= (1 - tol) |limit| counts as saturated
#: Relative band of the delivered force counted as "at the limit": ``|F_delivered| >= (1 -
#: tol) |limit|`` (the Healey drive's speed limit settles 0.06-0.1 % under the limit).
DELIVERED_AT_LIMIT_TOL = 1e-2
#: The thrust reserve of the budget metrics (the NLP's default ``thrust_reserve``): a
#: thruster commanded beyond ``1 - RESERVE`` of its limit is eating into it.
RESERVE = 0.1


@dataclass(frozen=True)
class Rollout:
    """Time series and metrics of one closed-loop run.

    Attributes
    ----------
    t : (K+1,) [s]
        Control instants ``k dt_c``.
    q, w : (K+1, 6+n)
        True plant state (not the noisy measurement).
    q_ref, w_ref : (K+1, 6+n)
        The plan's references at ``t``.
    ee, ee_ref : (K+1, 3) [m]
        Achieved end-effector position (NED) and the plan's reference.
    F_cmd : (K, p) [N, N m]
        Allocation output on ``[t_k, t_k+1)``.
    F_delivered : (K, p)
        Delivered actuator forces at ``t_k`` (after thruster dynamics, saturation, faults).
    tau_cmd : (K, 6+n)
        Controller output.
    motor_current, motor_voltage : (K, p_t) [A, V]
        Thruster motor current and voltage (Healey model; NaN for other models).
    power : (K, p) [W]
        Electrical power per actuator.
    drag : (K, 6+n) [N, N m]
        Drag generalised force ``D(q, w) w`` of the plant.
    w_dot : (K, 6+n)
        True quasi-acceleration at ``t_k``.
    mask : (K, p)
        Health mask known to the controller at ``t_k``.
    current : (K, 3) [m/s] or None
        The true ocean current (NED) over ``[t_k, t_k+1)``; None in still water.
    method, robot_name, task_name : str
    faults : tuple of (index, time [s])
    settings : dict
        Simulation settings (dt, thrusters, noise, model_error, seed, gains).
    metrics : dict
        See :func:`rollout_metrics`.
    """

    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    q_ref: np.ndarray
    w_ref: np.ndarray
    ee: np.ndarray
    ee_ref: np.ndarray
    F_cmd: np.ndarray
    F_delivered: np.ndarray
    tau_cmd: np.ndarray
    motor_current: np.ndarray
    motor_voltage: np.ndarray
    power: np.ndarray
    drag: np.ndarray
    w_dot: np.ndarray
    mask: np.ndarray
    method: str
    robot_name: str
    task_name: str
    faults: tuple
    actuator_names: tuple[str, ...]
    actuator_limits: np.ndarray
    settings: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    current: np.ndarray | None = None

    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def energy(self) -> np.ndarray:
        """(K+1,) cumulative electrical energy [J] (positive power only)."""
        dt = np.diff(self.t)
        inc = np.clip(self.power, 0.0, None).sum(axis=1) * dt
        return np.concatenate([[0.0], np.cumsum(inc)])


def rollout_metrics(ro: Rollout, plant_mask: np.ndarray | None = None) -> dict:
    """Figures of merit of a rollout (JSON-able).

    ``ee_error_rms/max/final`` [m] (``|ee - ee_ref|``); ``energy`` [J] (positive electrical
    power integrated), ``energy_thrusters``, ``energy_joints``; ``drag_norm_integral``
    ``int |D(q,w) w| dt`` [N s]; per actuator ``thrust_peak`` (max ``|F_delivered|``),
    ``thrust_peak_ratio`` (peak / limit on that side), ``time_at_saturation`` [s]
    (``|F_cmd| >= (1 - 1e-3)`` of the limit on its side, healthy actuators only);
    ``vehicle_peak_speed`` [m/s], ``vehicle_peak_acceleration`` [m/s^2] (true, linear),
    ``vehicle_peak_angular_acceleration`` [rad/s^2]; ``failed_delivered_max`` (max
    ``|F_delivered|`` of failed actuators after their fault, must be 0); ``command_outside_bounds``
    (largest excursion of ``F_cmd`` beyond the limits [N]); per actuator
    ``delivered_at_limit_time`` [s] and ``delivered_at_limit_count`` (how long and how
    often -- separate episodes -- the *delivered* force sat at the physical limit,
    ``|F_delivered| >= (1 - 1e-2) |limit|``, healthy actuators only), with
    ``delivered_at_limit_time_total`` (any actuator) and ``delivered_at_limit_count_total``;
    ``motor_voltage_abs_max`` [V] (largest thruster motor voltage magnitude; NaN when the
    thruster model has no voltage);
    the thrust budget: ``thrust_use_mean`` (time mean of the largest share of its limit a
    healthy thruster is commanded, ``|F_cmd| / limit`` on its side) and ``time_in_reserve``
    [s] (time that share exceeds ``1 -`` :data:`RESERVE`).
    """
    return metrics_of({f.name: getattr(ro, f.name) for f in fields(ro)}, plant_mask)


def metrics_of(rollout_fields: Mapping[str, Any], plant_mask: np.ndarray | None = None) -> dict:
    """:func:`rollout_metrics` from the fields of a :class:`Rollout` to be built.

    ``rollout_fields`` maps the field names (``t``, ``ee``, ``ee_ref``, ``power``,
    ``motor_current``, ``F_cmd``, ``F_delivered``, ``mask``, ``drag``, ``w``, ``w_dot``,
    ``actuator_names``, ``actuator_limits``; ``motor_voltage`` if there; others are
    ignored) to their values.
    """
    r = rollout_fields
    t, w, w_dot, drag, ctrl_mask = r["t"], r["w"], r["w_dot"], r["drag"], r["mask"]
    names, lim = r["actuator_names"], r["actuator_limits"]
    dt = np.diff(t)
    err = np.linalg.norm(r["ee"] - r["ee_ref"], axis=1)
    P = np.clip(r["power"], 0.0, None)
    pt = r["motor_current"].shape[1]
    Fc, Fd = r["F_cmd"], r["F_delivered"]
    lo, hi = lim[:, 0], lim[:, 1]
    peak = np.nanmax(np.abs(Fd), axis=0)
    pos = np.nanmax(Fd, axis=0)
    neg = np.nanmin(Fd, axis=0)
    ratio = np.maximum(
        np.where(hi > 0, pos / np.where(hi > 0, hi, 1.0), 0.0),
        np.where(lo < 0, neg / np.where(lo < 0, lo, -1.0), 0.0),
    )
    healthy = ctrl_mask > 0.5
    sat = healthy & (
        ((hi > 0) & (Fc >= (1 - _SAT_TOL) * hi)) | ((lo < 0) & (Fc <= (1 - _SAT_TOL) * lo))
    )
    t_sat = (sat * dt[:, None]).sum(axis=0)
    band = 1.0 - DELIVERED_AT_LIMIT_TOL
    at_lim = healthy & (((hi > 0) & (Fd >= band * hi)) | ((lo < 0) & (Fd <= band * lo)))
    t_lim = (at_lim * dt[:, None]).sum(axis=0)
    episodes = np.sum(at_lim & ~np.vstack([np.zeros_like(at_lim[:1]), at_lim[:-1]]), axis=0)
    mask = ctrl_mask if plant_mask is None else plant_mask
    failed = mask < 0.5
    failed_max = float(np.max(np.abs(Fd[failed]))) if failed.any() else 0.0
    over = np.maximum(Fc - hi, lo - Fc)
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(
            Fc >= 0, Fc / np.where(hi > 0, hi, np.inf), Fc / np.where(lo < 0, lo, -np.inf)
        )
    use = np.nanmax(np.where(healthy[:, :pt], share[:, :pt], 0.0), axis=1, initial=0.0)
    m: dict[str, Any] = {
        "ee_error_rms": float(np.sqrt(np.nanmean(err**2))),
        "ee_error_max": float(np.nanmax(err)),
        "ee_error_final": float(err[-1]),
        "energy": float(np.nansum(P.sum(axis=1) * dt)),
        "energy_thrusters": float(np.nansum(P[:, :pt].sum(axis=1) * dt)),
        "energy_joints": float(np.nansum(P[:, pt:].sum(axis=1) * dt)),
        "peak_power": float(np.nanmax(P.sum(axis=1))),
        "drag_norm_integral": float(np.nansum(np.linalg.norm(drag, axis=1) * dt)),
        "thrust_peak": {n: float(v) for n, v in zip(names, peak)},
        "thrust_peak_ratio": {n: float(v) for n, v in zip(names, ratio)},
        "thrust_peak_ratio_max": float(np.nanmax(ratio)),
        "time_at_saturation": {n: float(v) for n, v in zip(names, t_sat)},
        "time_at_saturation_total": float((sat.any(axis=1) * dt).sum()),
        "vehicle_peak_speed": float(np.nanmax(np.linalg.norm(w[:, :3], axis=1))),
        "vehicle_peak_acceleration": float(np.nanmax(np.linalg.norm(w_dot[:, :3], axis=1))),
        "vehicle_peak_angular_acceleration": float(
            np.nanmax(np.linalg.norm(w_dot[:, 3:6], axis=1))
        ),
        "vehicle_acceleration_integral": float(np.nansum(np.sum(w_dot[:, :3] ** 2, axis=1) * dt)),
        "delivered_at_limit_time": {n: float(v) for n, v in zip(names, t_lim)},
        "delivered_at_limit_time_total": float((at_lim.any(axis=1) * dt).sum()),
        "delivered_at_limit_count": {n: int(v) for n, v in zip(names, episodes)},
        "delivered_at_limit_count_total": int(episodes.sum()),
        "failed_delivered_max": failed_max,
        "command_outside_bounds": float(max(0.0, np.nanmax(over))),
        "thrust_use_mean": float(np.nansum(use * dt) / max(float(np.sum(dt)), 1e-12)),
        "time_in_reserve": float(np.sum(dt[use > 1.0 - RESERVE])),
    }
    V = np.abs(np.asarray(r.get("motor_voltage", np.full(1, np.nan)), dtype=float))
    m["motor_voltage_abs_max"] = float(np.nanmax(V)) if np.isfinite(V).any() else float("nan")
    return m

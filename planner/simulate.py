"""Closed-loop simulation of a :class:`~planner.Plan`: controller, allocation, thrusters, plant.

Loop, per control period ``dt_c = control_dt`` [s] (``k = 0 .. K-1``, ``t_k = k dt_c``)::

    y_k      = (q_k, w_k) + noise                          sensors (seeded Gaussian)
    tau_k    = M(q) (w_dot_d + K_d (w_d - w) + K_p e_w + K_i z) + bias(q, w)
                                                           nominal model, e_w = B^-1 (q_d - q)
    F_cmd,k  = AllocationQP.solve(tau_k, mask(t_k), F_prev) known faults, actuator bounds
    x_k+1    = plant_period(x_k, F_cmd,k, masks)           n_sub RK4 steps of dt [s]

That is the ``"computed-torque"`` controller. With ``controller="saturation"`` the first
two lines are replaced by the paper's dynamic-state-feedback law (sec. 5.1, eqs. 30-37,
corrected; see :meth:`ClosedLoop._saturation_loop`), which yields actuator forces directly
(no allocation QP)::

    nu_k     = Gamma eta^T (eta Gamma eta^T)^+ (q^(3)_d + K1 e^(2) + K2 e^(1) + K3 e - gamma)
    F_d      = int nu dt,  Gamma = diag(mask_i / hbar_i(F_d))    (eqs. 32, 35, 37)

The plant (:mod:`planner._sim_plant`) is :class:`models.Dynamics` of a perturbed copy of the
robot (``model_error``), the thruster model between commanded and delivered thrust
(``"healey"``, ``"first-order"`` or ``"ideal"``), saturation of the commands to the actuator
limits, and the fault schedule: a failed actuator delivers exactly 0 from the first plant
step that starts at or after its fault time, whatever is commanded.

Electrical power: thrusters from the thruster model (``P = V_m i_m`` for Healey; the
calibrated ``k |F|^{3/2}`` for the others); joint motors ``P = |tau qdot| / 0.8`` (a drive
efficiency of 0.8, no copper loss model). The electrical energy counts positive power only
(drives are assumed not to regenerate): ``E = int sum_i max(P_i, 0) dt`` [J], rectangle rule
on the control grid.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from models._arrays import readonly as _ro
from models.dynamics import Dynamics
from models.errors import InvalidRequestError, UnknownNameError
from models.robot import Robot
from planner._sim_plant import (
    JOINT_MOTOR_EFFICIENCY,
    build_controller,
    build_plant,
    build_saturation_terms,
    perturbed_robot,
)
from planner.plan_result import Plan

__all__ = [
    "CONTROLLERS",
    "NOISE_CHANNELS",
    "PAPER_NOISE",
    "THRUSTER_MODELS",
    "ClosedLoop",
    "Rollout",
    "add_simulate_arguments",
    "default_gains",
    "rollout_metrics",
    "run_simulate",
    "saturation_constants",
    "simulate",
]

THRUSTER_MODELS = ("healey", "first-order", "ideal")
CONTROLLERS = ("computed-torque", "saturation")

#: channel -> (unit, how it enters): noise is added to the measured state.
NOISE_CHANNELS = MappingProxyType(
    {
        "position": "m, on x, y, z",
        "angle_deg": "deg, on roll, pitch, yaw",
        "joint_deg": "deg, on the joint angles",
        "velocity": "m/s, on u, v, w",
        "angular_rate_deg": "deg/s, on p, q, r",
        "joint_rate_deg": "deg/s, on the joint rates",
    }
)

#: The paper's sensor noise (sec. 7.3): 1 mm mean / 1 mm std on positions,
#: 0.01 deg mean / 0.05 deg std on angles (vehicle and joints).
PAPER_NOISE: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "position": (1e-3, 1e-3),
        "angle_deg": (0.01, 0.05),
        "joint_deg": (0.01, 0.05),
    }
)

_SAT_TOL = 1e-3  # relative: |F| >= (1 - tol) |limit| counts as saturated
#: The saturation controller keeps its F_d this fraction of the half range inside the
#: limits (inside _SAT_TOL, so a clipped command counts as saturated in the metrics).
_SAT_CLIP_MARGIN = 5e-4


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


def default_gains(robot: Robot, controller: str = "computed-torque") -> dict[str, np.ndarray]:
    """Default gains per generalised coordinate.

    Natural frequency ``omega_n`` = 1.5 rad/s for the vehicle's translation, 3 rad/s for
    its rotation, 6 rad/s for the joints.

    ``"computed-torque"``: critically damped PD, ``k_p = omega_n^2`` [1/s^2],
    ``k_d = 2 omega_n`` [1/s], ``k_i = 0``.

    ``"saturation"``: the error dynamics ``e^(3) + K1 e'' + K2 e' + K3 e = 0`` (eq. 36,
    whose OCR drops the ``e^(3)`` term) get a triple real pole at ``-omega_n``,
    ``(s + omega_n)^3``: ``k_1 = 3 omega_n`` [1/s], ``k_2 = 3 omega_n^2`` [1/s^2],
    ``k_3 = omega_n^3`` [1/s^3] (Hurwitz: all > 0 and ``k_1 k_2 > k_3``, here
    ``9 omega_n^3 > omega_n^3``; "positive gains" alone, as the paper says, is not
    enough), and ``k_sat = 1`` (dimensionless scale of the saturation weights, see
    :func:`saturation_constants`).
    """
    wn = np.concatenate([np.full(3, 1.5), np.full(3, 3.0), np.full(robot.n_joints, 6.0)])
    if controller == "saturation":
        return {
            "k_1": 3.0 * wn,
            "k_2": 3.0 * wn**2,
            "k_3": wn**3,
            "k_sat": np.array(1.0),
        }
    return {"k_p": wn**2, "k_d": 2.0 * wn, "k_i": np.zeros(robot.n_dof)}


def saturation_constants(limits: np.ndarray, k_sat: float) -> np.ndarray:
    """The constants ``C_i`` of eq. (33) from a dimensionless scale ``k_sat > 0``.

    ``C_i = 1 / (k_sat r_i^2)`` with ``r_i = (F_max - F_min) / 2`` the half range
    [N or N m]. With ``x = (F - mid) / r`` in ``(-1, 1)`` the weight of eq. (35) becomes
    dimensionless and the same function for every actuator::

        hbar_i = 1 + |dH/dF_i| = 1 + 4 k_sat |x| / (1 - x^2)^2

    (``k_sat = 1``: 4.6 at half range, 26 at 80 %, 100 at 90 %). ``C_i = 1`` (no
    normalisation) would leave ``hbar ~ 1`` until within ~1 N of a 400 N limit.
    """
    lim = np.asarray(limits, dtype=np.float64)
    r = 0.5 * (lim[:, 1] - lim[:, 0])
    return 1.0 / (k_sat * r**2)


def _gains(
    robot: Robot, gains: Mapping | None, controller: str = "computed-torque"
) -> dict[str, np.ndarray]:
    out = default_gains(robot, controller)
    if gains is None:
        return out
    allowed = ", ".join(out)
    if not isinstance(gains, Mapping):
        raise InvalidRequestError(f"gains: must be a dict with {allowed}", field="gains")
    for key, val in gains.items():
        if key not in out:
            raise InvalidRequestError(
                f"gains.{key}: unknown key for controller {controller!r}; allowed: {allowed}",
                field=f"gains.{key}",
            )
        shape = () if key == "k_sat" else (robot.n_dof,)
        try:
            arr = np.broadcast_to(np.asarray(val, dtype=float), shape).copy()
        except (TypeError, ValueError):
            raise InvalidRequestError(
                f"gains.{key}: must be a number or {robot.n_dof} numbers, got {val!r}",
                field=f"gains.{key}",
            ) from None
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            what = "a scalar" if key == "k_sat" else f"scalar or {robot.n_dof} values"
            raise InvalidRequestError(
                f"gains.{key}: must be >= 0 ({what}), got {val!r}",
                field=f"gains.{key}",
            )
        out[key] = arr
    if controller == "saturation":
        k1, k2, k3 = out["k_1"], out["k_2"], out["k_3"]
        bad = ~((k1 > 0) & (k2 > 0) & (k3 > 0) & (k1 * k2 > k3))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InvalidRequestError(
                f"gains: s^3 + k_1 s^2 + k_2 s + k_3 must be Hurwitz (all > 0 and "
                f"k_1 k_2 > k_3); coordinate {i} has k_1 = {k1[i]:g}, k_2 = {k2[i]:g}, "
                f"k_3 = {k3[i]:g}",
                field="gains",
            )
    return out


def _noise(robot: Robot, noise: Any) -> tuple[np.ndarray, np.ndarray, dict]:
    """Mean and std vectors over the measured ``[q, w]`` (2 (6+n),)."""
    nd = robot.n_dof
    mean, std = np.zeros(2 * nd), np.zeros(2 * nd)
    if noise is None:
        return mean, std, {}
    if isinstance(noise, str):
        if noise != "paper":
            raise UnknownNameError(
                f"noise: unknown preset {noise!r}; available: ['paper'] or a dict of "
                f"channel -> (mean, std) with channels {list(NOISE_CHANNELS)}",
                field="noise",
            )
        noise = PAPER_NOISE
    if not isinstance(noise, Mapping):
        raise InvalidRequestError("noise: must be None, 'paper' or a dict", field="noise")
    d2r = np.pi / 180.0
    slots = {
        "position": (slice(0, 3), 1.0),
        "angle_deg": (slice(3, 6), d2r),
        "joint_deg": (slice(6, nd), d2r),
        "velocity": (slice(nd, nd + 3), 1.0),
        "angular_rate_deg": (slice(nd + 3, nd + 6), d2r),
        "joint_rate_deg": (slice(nd + 6, 2 * nd), d2r),
    }
    clean = {}
    for key, val in noise.items():
        if key not in slots:
            raise InvalidRequestError(
                f"noise.{key}: unknown channel; allowed: {list(NOISE_CHANNELS)}",
                field=f"noise.{key}",
            )
        try:
            m, s = (float(v) for v in val)
        except (TypeError, ValueError):
            raise InvalidRequestError(
                f"noise.{key}: must be (mean, std), got {val!r}", field=f"noise.{key}"
            ) from None
        if not (np.isfinite(m) and np.isfinite(s) and s >= 0):
            raise InvalidRequestError(
                f"noise.{key}: mean must be finite and std >= 0, got {val!r}",
                field=f"noise.{key}",
            )
        sl, k = slots[key]
        mean[sl], std[sl] = m * k, s * k
        clean[key] = [m, s]
    return mean, std, clean


def _interp(t_plan: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t, t_plan, y[:, j]) for j in range(y.shape[1])])


class ClosedLoop:
    """The closed loop of one robot, built once (CasADi plant, controller, allocation QP)
    and run on many plans with :meth:`run`.

    Parameters
    ----------
    robot
        The robot (with any actuator-limit overrides); the controller's nominal model.
    model_error
        Relative scale ``e`` of the plant's parameter errors, in ``[0, 0.9]`` (see
        :func:`planner._sim_plant.perturbed_robot`).
    seed
        Seed of the model error and the sensor noise.
    thrusters
        ``"healey"``, ``"first-order"`` or ``"ideal"``.
    dt
        Plant RK4 step [s] (default 0.002 s; the Healey model's stability limit is ~0.06 s
        for the presets, its time constant ~0.1 s).
    control_dt
        Control period [s], a multiple of ``dt`` (default 0.01 s).
    allocation_backend
        Backend of :class:`problems.allocation.AllocationQP` (default ``"osqp"``).
    controller
        ``"computed-torque"`` or ``"saturation"`` (see :func:`simulate`).
    dynamics_options
        Switches passed to :class:`models.Dynamics` for both the plant and the controller
        (``added_mass``, ``drag``, ``restoring``).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        model_error: float = 0.0,
        seed: int = 0,
        thrusters: str = "healey",
        dt: float = 0.002,
        control_dt: float = 0.01,
        allocation_backend: str = "osqp",
        controller: str = "computed-torque",
        dynamics_options: Mapping[str, bool] | None = None,
    ) -> None:
        from problems.allocation import AllocationQP

        t0 = time.perf_counter()
        if thrusters not in THRUSTER_MODELS:
            raise UnknownNameError(
                f"thrusters: unknown model {thrusters!r}; available: {list(THRUSTER_MODELS)}",
                field="thrusters",
            )
        if controller not in CONTROLLERS:
            raise UnknownNameError(
                f"controller: unknown controller {controller!r}; available: {list(CONTROLLERS)}",
                field="controller",
            )
        if not (isinstance(model_error, int | float) and 0.0 <= model_error <= 0.9):
            raise InvalidRequestError(
                f"model_error: must be in [0, 0.9], got {model_error!r}", field="model_error"
            )
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidRequestError(f"dt: must be > 0 s, got {dt!r}", field="dt")
        n_sub = round(control_dt / dt)
        if n_sub < 1 or abs(n_sub * dt - control_dt) > 1e-9 * control_dt:
            raise InvalidRequestError(
                f"control_dt: must be a positive multiple of dt = {dt:g} s, got {control_dt!r}",
                field="control_dt",
            )
        opts = dict(dynamics_options or {})
        unknown = set(opts) - {"added_mass", "drag", "restoring"}
        if unknown:
            raise InvalidRequestError(
                f"dynamics_options.{sorted(unknown)[0]}: unknown; allowed: added_mass, drag, "
                "restoring",
                field="dynamics_options",
            )
        self.robot = robot
        self.model_error = float(model_error)
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise InvalidRequestError(f"seed: must be an integer >= 0, got {seed!r}", field="seed")
        self.seed = int(seed)
        self.thrusters = thrusters
        self.controller_name = controller
        self.dt = float(dt)
        self.control_dt = float(control_dt)
        self.n_sub = n_sub
        self.dynamics_options = opts
        self.nominal = Dynamics(robot, **opts)
        self.plant_robot = perturbed_robot(robot, self.model_error, self.seed)
        self.plant_dyn = (
            self.nominal if self.plant_robot is robot else Dynamics(self.plant_robot, **opts)
        )
        self._plant = build_plant(self.plant_robot, self.plant_dyn, thrusters, self.dt, n_sub)
        self._ctrl = build_controller(self.nominal)
        self._sat_terms = (
            build_saturation_terms(self.nominal, np.asarray(robot.allocation_matrix))
            if controller == "saturation"
            else None
        )
        self._qp = AllocationQP(
            robot.allocation_matrix, robot.actuator_limits, backend=allocation_backend
        )
        self.allocation_backend = allocation_backend
        self.build_time = time.perf_counter() - t0

    @property
    def functions(self) -> dict:
        """The CasADi Functions: ``plant_rhs``, ``plant_period``, ``plant_outputs``,
        ``computed_torque`` and, for the saturation controller, ``saturation_terms``."""
        f = {k: v for k, v in self._plant.items() if k.startswith("plant_")}
        f["computed_torque"] = self._ctrl
        if self._sat_terms is not None:
            f["saturation_terms"] = self._sat_terms
        return f

    def _saturation_loop(
        self,
        plan: Plan,
        t: np.ndarray,
        q_ref: np.ndarray,
        X: np.ndarray,
        F_cmd: np.ndarray,
        tau: np.ndarray,
        unmet: np.ndarray,
        statuses: dict[str, int],
        g: Mapping[str, np.ndarray],
        ctrl_masks: np.ndarray,
        plant_masks: np.ndarray,
        meas_noise: np.ndarray,
    ) -> dict[str, Any]:
        """The paper's dynamic-state-feedback saturation law (eqs. 30-37), corrected.

        Per control step ``k`` with the measured ``(q, w)`` and the controller's own state
        ``F_d`` (the integral of ``nu``, eq. 32)::

            eta, lam, gamma  = saturation_terms(q, w, F_d)      nominal model, exact jtimes
            q''_hat          = eta F_d + lam                    (eq. 27; no acceleration sensor)
            e = q_d - q,  e' = q'_d - B(q) w,  e'' = q''_d - q''_hat
            v                = q'''_d + K1 e'' + K2 e' + K3 e
            Gamma            = diag(mask_i / hbar_i)             fault-saturation matrix (eq. 37)
            nu               = Gamma eta^T (eta Gamma eta^T)^+ (v - gamma)
            F_cmd,k          = clip(F_d + nu dt_c / 2)           held on [t_k, t_k+1)
            F_d              <- clip(F_d + nu dt_c)              (eq. 32, forward Euler)

        ``gamma`` is subtracted *inside* the pseudoinverse (the OCR'd eqs. 31 and 37 subtract
        it outside, which adds a jerk [m/s^3] to a force rate [N/s]); then
        ``q''' = eta nu + gamma = v`` and ``e''' + K1 e'' + K2 e' + K3 e = 0`` (eq. 36).
        The weights ``hbar_i`` are :func:`problems.allocation_closed_form.saturation_weights`
        of ``F_d`` with ``C_i`` of :func:`saturation_constants` and the
        approaching/departing rule (gradient of the previous step); ``k_sat = 0`` gives
        ``hbar = 1`` (fault-tolerant dynamic feedback without saturation weights).
        ``F_cmd`` is the interval mean of the ramp ``F_d + nu (t - t_k)``.

        ``clip`` keeps ``F_d`` a margin ``5e-4`` of the half range inside the limits: a
        discrete step can overshoot a limit, and beyond a limit ``hbar = inf`` forever
        (the actuator would freeze). Time with the clip active is reported
        (``saturation_clip_time``): the weights alone do not guarantee the limits.

        Initial and fault transitions: ``F_d = Psi eta^T (eta Psi eta^T)^+ (q''_d - lam)``
        at ``t_0`` (eq. 29), and at each change of the known mask ``F_d`` is re-allocated
        to the healthy actuators keeping the current ``q''_hat`` (bumpless; the paper does
        not say). A failed actuator has ``Gamma_ii = 0`` and ``F_d,i = 0`` from then on.

        Reference derivatives: ``q'_d = B(q_d) w_d``, ``q''_d = B w_dot_d + B' w_d`` on
        the plan's grid, ``q'''_d`` by central differences (``numpy.gradient``) of ``q''_d``
        on the plan's grid, all interpolated linearly; ``q'''_d = 0`` after the plan ends.
        """
        from problems.allocation.closed_form import (
            saturation_gradient,
            saturation_weights,
            weighted_pseudoinverse,
        )

        robot = self.robot
        nd, p = robot.n_dof, robot.n_actuators
        K = t.size - 1
        dtc = self.control_dt
        E = np.asarray(robot.allocation_matrix)
        lim = np.asarray(robot.actuator_limits, dtype=np.float64)
        half = 0.5 * (lim[:, 1] - lim[:, 0])
        lo_in = lim[:, 0] + _SAT_CLIP_MARGIN * half
        hi_in = lim[:, 1] - _SAT_CLIP_MARGIN * half
        k1, k2, k3 = g["k_1"], g["k_2"], g["k_3"]
        k_sat = float(g["k_sat"])
        C = saturation_constants(lim, k_sat) if k_sat > 0 else None

        fn = self.nominal.functions
        n_plan = plan.t.size
        t_plan = plan.t - plan.t[0]
        qp, wp, ap = (np.asarray(a, dtype=float).T for a in (plan.q, plan.w, plan.w_dot))
        qd1_p = np.asarray(fn["qdot"].map(n_plan)(qp, wp)).T
        qd2_p = np.asarray(fn["qddot"].map(n_plan)(qp, wp, ap)).T
        qd3_p = np.gradient(qd2_p, t_plan, axis=0) if n_plan > 2 else np.zeros_like(qd2_p)
        qd1 = _interp(t_plan, qd1_p, t)
        qd2 = _interp(t_plan, qd2_p, t)
        qd3 = _interp(t_plan, qd3_p, t)
        qd3[t > t_plan[-1]] = 0.0

        terms = self._sat_terms
        period = self._plant["plant_period"]
        x = X[0].copy()

        def evaluate(y: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, ...]:
            eta, lam, gam, qdot = terms(y[:nd], y[nd:], F)
            return (
                np.asarray(eta),
                np.asarray(lam).ravel(),
                np.asarray(gam).ravel(),
                np.asarray(qdot).ravel(),
            )

        y = x[: 2 * nd] + meas_noise[0]
        mask = ctrl_masks[0]
        eta, lam, _, _ = evaluate(y, np.zeros(p))
        F_d = mask * np.clip(weighted_pseudoinverse(eta, mask) @ (qd2[0] - lam), lo_in, hi_in)
        prev_grad = None
        clipped = np.zeros(K, dtype=bool)
        hbar_max = np.ones(p)
        for k in range(K):
            y = x[: 2 * nd] + meas_noise[k]
            eta, lam, gam, qdot = evaluate(y, F_d)
            if k > 0 and np.any(ctrl_masks[k] != mask):  # a known fault: re-allocate
                mask = ctrl_masks[k]
                qdd_hat = eta @ F_d + lam
                F_d = mask * np.clip(
                    weighted_pseudoinverse(eta, mask) @ (qdd_hat - lam), lo_in, hi_in
                )
                eta, lam, gam, qdot = evaluate(y, F_d)
                prev_grad = None
            if C is None:
                hbar = np.ones(p)
            else:
                hbar = saturation_weights(F_d, lim, C, prev_grad)
                prev_grad = saturation_gradient(F_d, lim, C)
            hbar_max = np.maximum(hbar_max, np.where(mask > 0.5, hbar, 1.0))
            Gamma = mask / hbar
            e = q_ref[k] - y[:nd]
            e[3:6] = np.arctan2(np.sin(e[3:6]), np.cos(e[3:6]))
            v = qd3[k] + k1 * (qd2[k] - (eta @ F_d + lam)) + k2 * (qd1[k] - qdot) + k3 * e
            nu = weighted_pseudoinverse(eta, Gamma) @ (v - gam)  # (p,) [N/s, N m/s]
            unmet[k] = float(np.linalg.norm(eta @ nu + gam - v))
            F_next = F_d + dtc * nu
            clipped[k] = bool(np.any((F_next < lo_in) | (F_next > hi_in)))
            F_k = mask * np.clip(F_d + 0.5 * dtc * nu, lo_in, hi_in)
            F_d = mask * np.clip(F_next, lo_in, hi_in)
            statuses["saturation-law"] = statuses.get("saturation-law", 0) + 1
            tau_k = E @ F_k
            x = np.asarray(period(x, F_k, plant_masks[k].T)).ravel()
            if not np.all(np.isfinite(x)):
                X[k + 1 :] = np.nan
                F_cmd[k:] = np.nan
                tau[k:] = np.nan
                F_cmd[k], tau[k] = F_k, tau_k
                break
            X[k + 1] = x
            F_cmd[k] = F_k
            tau[k] = tau_k
        return {
            "saturation_clip_time": float(clipped.sum() * dtc),
            "saturation_weight_max": float(np.max(hbar_max)),
            "jerk_unmet_max": float(np.nanmax(unmet)),
        }

    def run(
        self,
        plan: Plan,
        *,
        faults: Any = None,
        noise: Any = None,
        gains: Mapping | None = None,
        duration: float | None = None,
        initial_state: Mapping[str, Any] | None = None,
    ) -> Rollout:
        """Simulate ``plan`` in closed loop; see :func:`simulate` for the arguments."""
        robot = self.robot
        nd, pt, p = robot.n_dof, robot.n_thrusters, robot.n_actuators
        if plan.q.shape[1] != nd or plan.F.shape[1] != p:
            raise InvalidRequestError(
                f"plan: a plan for robot {plan.robot_name!r} ({plan.q.shape[1]} dof, "
                f"{plan.F.shape[1]} actuators) cannot be flown by robot {robot.name!r} "
                f"({nd} dof, {p} actuators)",
                field="plan",
            )
        faults = robot.normalize_faults(plan.faults if faults is None else faults)
        mean, std, noise_clean = _noise(robot, noise)
        g = _gains(robot, gains, self.controller_name)
        T = plan.duration if duration is None else float(duration)
        if not (np.isfinite(T) and T > 0):
            raise InvalidRequestError(
                f"duration: must be > 0 s, got {duration!r}", field="duration"
            )
        dtc = self.control_dt
        K = max(1, round(T / dtc))
        t = np.arange(K + 1) * dtc
        t_plan = plan.t - plan.t[0]
        q_ref = _interp(t_plan, plan.q, t)
        w_ref = _interp(t_plan, plan.w, t)
        a_ref = _interp(t_plan, plan.w_dot, t)
        ee_ref = _interp(t_plan, plan.ee_ref, t)

        q0 = np.array(plan.q[0], dtype=float)
        w0 = np.array(plan.w[0], dtype=float)
        if initial_state is not None:
            q0 = np.asarray(initial_state.get("q", q0), dtype=float)
            w0 = np.asarray(initial_state.get("w", w0), dtype=float)
        model = self._plant["model"]
        s0 = model.initial_state()
        x = np.concatenate([q0, w0, s0])

        sub_t = t[:-1, None] + self.dt * np.arange(self.n_sub)[None, :]  # (K, n_sub)
        plant_masks = robot.fault_mask(faults, sub_t.ravel()).reshape(K, self.n_sub, p)
        ctrl_masks = robot.fault_mask(faults, t[:-1]).reshape(K, p)
        rng = np.random.default_rng(self.seed)
        meas_noise = mean + std * rng.standard_normal((K, 2 * nd))

        X = np.empty((K + 1, x.size))
        X[0] = x
        F_cmd = np.empty((K, p))
        tau = np.empty((K, nd))
        unmet = np.empty(K)
        statuses: dict[str, int] = {}
        z = np.zeros(nd)
        F_prev = np.zeros(p)
        period = self._plant["plant_period"]
        ctrl = self._ctrl
        t_wall = time.perf_counter()
        extra: dict[str, Any] = {}
        if self.controller_name == "saturation":
            extra = self._saturation_loop(
                plan,
                t,
                q_ref,
                X,
                F_cmd,
                tau,
                unmet,
                statuses,
                g,
                ctrl_masks,
                plant_masks,
                meas_noise,
            )
        else:
            kp, kd, ki = g["k_p"], g["k_d"], g["k_i"]
            use_int = bool(np.any(ki))
            for k in range(K):
                y = x[: 2 * nd] + meas_noise[k]
                tau_k, e_w = ctrl(y[:nd], y[nd:], q_ref[k], w_ref[k], a_ref[k], kp, kd, ki, z)
                tau_k = np.asarray(tau_k).ravel()
                if use_int:
                    z = z + np.asarray(e_w).ravel() * dtc
                res = self._qp.solve(tau_k, mask=ctrl_masks[k], F_prev=F_prev)
                F_k = np.asarray(res.F)
                statuses[res.status] = statuses.get(res.status, 0) + 1
                unmet[k] = res.unmet_norm
                x = np.asarray(period(x, F_k, plant_masks[k].T)).ravel()
                if not np.all(np.isfinite(x)):
                    X[k + 1 :] = np.nan
                    F_cmd[k:] = np.nan
                    tau[k:] = np.nan
                    F_cmd[k], tau[k] = F_k, tau_k
                    break
                X[k + 1] = x
                F_cmd[k] = F_k
                tau[k] = tau_k
                F_prev = F_k
        wall = time.perf_counter() - t_wall

        outs = self._plant["plant_outputs"].map(K)
        F_del, i_m, V_m, P, drag, _, w_dot = (
            np.asarray(o).T for o in outs(X[:-1].T, F_cmd.T, plant_masks[:, 0, :].T)
        )
        ee = np.asarray(self.nominal.functions["ee_position"].map(K + 1)(X[:, :nd].T)).T
        if self.plant_robot is not robot:
            ee = np.asarray(self.plant_dyn.functions["ee_position"].map(K + 1)(X[:, :nd].T)).T
        settings = {
            "dt": self.dt,
            "control_dt": dtc,
            "thrusters": self.thrusters,
            "controller": self.controller_name,
            "allocation_backend": self.allocation_backend,
            "noise": noise_clean,
            "model_error": self.model_error,
            "seed": self.seed,
            "gains": {k: v.tolist() for k, v in g.items()},
            "dynamics_options": dict(self.dynamics_options),
            "joint_motor_efficiency": JOINT_MOTOR_EFFICIENCY,
        }
        ro = Rollout(
            t=_ro(t),
            q=_ro(X[:, :nd]),
            w=_ro(X[:, nd : 2 * nd]),
            q_ref=_ro(q_ref),
            w_ref=_ro(w_ref),
            ee=_ro(ee),
            ee_ref=_ro(ee_ref),
            F_cmd=_ro(F_cmd),
            F_delivered=_ro(F_del),
            tau_cmd=_ro(tau),
            motor_current=_ro(i_m.reshape(K, pt)),
            motor_voltage=_ro(V_m.reshape(K, pt)),
            power=_ro(P),
            drag=_ro(drag),
            w_dot=_ro(w_dot),
            mask=_ro(ctrl_masks),
            method=plan.method,
            robot_name=robot.name,
            task_name=plan.task_name,
            faults=tuple(faults),
            actuator_names=tuple(robot.actuator_names),
            actuator_limits=_ro(np.array(robot.actuator_limits)),
            settings=settings,
        )
        metrics = rollout_metrics(ro, plant_masks[:, 0, :])
        metrics.update(
            {
                "wall_time": wall,
                "wall_time_ratio": wall / ro.duration,
                "build_time": self.build_time,
                "allocation_unmet_max": float(np.nanmax(unmet)),
                "allocation_status": statuses,
                "diverged": bool(not np.all(np.isfinite(X))),
                **extra,
            }
        )
        object.__setattr__(ro, "metrics", metrics)
        return ro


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
    (largest excursion of ``F_cmd`` beyond the limits [N]).
    """
    t = ro.t
    dt = np.diff(t)
    names = ro.actuator_names
    lim = ro.actuator_limits
    err = np.linalg.norm(ro.ee - ro.ee_ref, axis=1)
    P = np.clip(ro.power, 0.0, None)
    pt = ro.motor_current.shape[1]
    Fc, Fd = ro.F_cmd, ro.F_delivered
    lo, hi = lim[:, 0], lim[:, 1]
    peak = np.nanmax(np.abs(Fd), axis=0)
    pos = np.nanmax(Fd, axis=0)
    neg = np.nanmin(Fd, axis=0)
    ratio = np.maximum(
        np.where(hi > 0, pos / np.where(hi > 0, hi, 1.0), 0.0),
        np.where(lo < 0, neg / np.where(lo < 0, lo, -1.0), 0.0),
    )
    healthy = ro.mask > 0.5
    sat = healthy & (
        ((hi > 0) & (Fc >= (1 - _SAT_TOL) * hi)) | ((lo < 0) & (Fc <= (1 - _SAT_TOL) * lo))
    )
    t_sat = (sat * dt[:, None]).sum(axis=0)
    mask = ro.mask if plant_mask is None else plant_mask
    failed = mask < 0.5
    failed_max = float(np.max(np.abs(Fd[failed]))) if failed.any() else 0.0
    over = np.maximum(Fc - hi, lo - Fc)
    m: dict[str, Any] = {
        "ee_error_rms": float(np.sqrt(np.nanmean(err**2))),
        "ee_error_max": float(np.nanmax(err)),
        "ee_error_final": float(err[-1]),
        "energy": float(np.nansum(P.sum(axis=1) * dt)),
        "energy_thrusters": float(np.nansum(P[:, :pt].sum(axis=1) * dt)),
        "energy_joints": float(np.nansum(P[:, pt:].sum(axis=1) * dt)),
        "peak_power": float(np.nanmax(P.sum(axis=1))),
        "drag_norm_integral": float(np.nansum(np.linalg.norm(ro.drag, axis=1) * dt)),
        "thrust_peak": {n: float(v) for n, v in zip(names, peak)},
        "thrust_peak_ratio": {n: float(v) for n, v in zip(names, ratio)},
        "thrust_peak_ratio_max": float(np.nanmax(ratio)),
        "time_at_saturation": {n: float(v) for n, v in zip(names, t_sat)},
        "time_at_saturation_total": float((sat.any(axis=1) * dt).sum()),
        "vehicle_peak_speed": float(np.nanmax(np.linalg.norm(ro.w[:, :3], axis=1))),
        "vehicle_peak_acceleration": float(np.nanmax(np.linalg.norm(ro.w_dot[:, :3], axis=1))),
        "vehicle_peak_angular_acceleration": float(
            np.nanmax(np.linalg.norm(ro.w_dot[:, 3:6], axis=1))
        ),
        "vehicle_acceleration_integral": float(
            np.nansum(np.sum(ro.w_dot[:, :3] ** 2, axis=1) * dt)
        ),
        "failed_delivered_max": failed_max,
        "command_outside_bounds": float(max(0.0, np.nanmax(over))),
    }
    return m


def simulate(
    robot: Robot,
    plan: Plan,
    *,
    faults: Any = None,
    noise: Any = None,
    model_error: float = 0.0,
    seed: int = 0,
    thrusters: str = "healey",
    controller: str = "computed-torque",
    allocation_backend: str = "osqp",
    dt: float = 0.002,
    control_dt: float = 0.01,
    gains: Mapping | None = None,
    duration: float | None = None,
    dynamics_options: Mapping[str, bool] | None = None,
    initial_state: Mapping[str, Any] | None = None,
) -> Rollout:
    """Simulate ``plan`` on ``robot`` in closed loop.

    Parameters
    ----------
    robot
        The robot the plan was made for (with the same actuator-limit overrides).
    plan
        The plan: joint references ``q, w, w_dot`` are tracked (linear interpolation).
    faults
        ``[(actuator, time_s), ...]``; default ``plan.faults``. Known to the controller
        (the allocation zeroes failed actuators) and enforced in the plant.
    noise
        ``None``, ``"paper"`` (:data:`PAPER_NOISE`) or ``{channel: (mean, std)}`` with the
        channels of :data:`NOISE_CHANNELS` (units there), added to the measured state at
        every control step.
    model_error
        Relative parameter error ``e`` of the plant in ``[0, 0.9]`` (0.1 = 10 %).
    seed
        Seeds the model error and the noise: same seed, same rollout.
    thrusters
        ``"healey"`` (default), ``"first-order"`` or ``"ideal"``.
    controller
        ``"computed-torque"`` (default: computed torque + allocation QP) or
        ``"saturation"`` (the paper's dynamic-state-feedback law with the fault-saturation
        matrix, eqs. 30-37; see :meth:`ClosedLoop._saturation_loop`).
    allocation_backend
        :class:`problems.allocation.AllocationQP` backend (default ``"osqp"``).
    dt, control_dt
        Plant RK4 step and control period [s].
    gains
        ``{"k_p", "k_d", "k_i"}`` (computed torque) or ``{"k_1", "k_2", "k_3", "k_sat"}``
        (saturation law; ``k_1 k_2 > k_3`` required, ``k_sat`` a scalar >= 0, 0 switches the
        saturation weights off) as scalars or (6+n,) arrays; default :func:`default_gains`.
    duration
        Simulated time [s]; default the plan's duration (references held at the end).
    dynamics_options
        ``added_mass``, ``drag``, ``restoring`` switches for plant and controller.
    initial_state
        ``{"q": ..., "w": ...}`` of the plant; default the plan's start.

    Returns
    -------
    Rollout
        Time series and :func:`rollout_metrics`, plus ``wall_time`` [s] of the loop,
        ``wall_time_ratio`` (wall / simulated time) and ``build_time`` [s]. The saturation
        controller adds ``saturation_clip_time`` [s] (time its ``F_d`` was clipped at the
        limit margin), ``saturation_weight_max`` (largest ``hbar_i`` of a healthy actuator)
        and ``jerk_unmet_max`` (``max |eta nu + gamma - v|`` [m/s^3, rad/s^3]; its
        ``allocation_unmet_max`` is the same number, there being no QP).
    """
    loop = ClosedLoop(
        robot,
        model_error=model_error,
        seed=seed,
        thrusters=thrusters,
        dt=dt,
        control_dt=control_dt,
        allocation_backend=allocation_backend,
        controller=controller,
        dynamics_options=dynamics_options,
    )
    return loop.run(
        plan,
        faults=faults,
        noise=noise,
        gains=gains,
        duration=duration,
        initial_state=initial_state,
    )


def add_simulate_arguments(parser: Any) -> None:
    """Arguments of ``uvms-plan simulate`` (see :func:`planner.compare.add_simulate_arguments`)."""
    from planner.compare import add_simulate_arguments as add

    add(parser)


def run_simulate(args: Any) -> int:
    """Run ``uvms-plan simulate`` (see :func:`planner.compare.run_simulate`)."""
    from planner.compare import run_simulate as run

    return run(args)

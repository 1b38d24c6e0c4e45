"""The paper's dynamic-state-feedback saturation controller (sec. 5.1, eqs. 27-37), corrected.

It yields actuator forces directly (no allocation QP)::

    nu_k     = Gamma eta^T (eta Gamma eta^T)^+ (q^(3)_d + K1 e^(2) + K2 e^(1) + K3 e - gamma)
    F_d      = int nu dt,  Gamma = diag(mask_i / hbar_i(F_d))    (eqs. 32, 35, 37)

:func:`build_saturation_terms` is the CasADi Function of ``eta, lambda, gamma`` on the
nominal model, :class:`JerkReferences` the reference and its derivatives up to the jerk,
and :class:`SaturationLaw` the per-run controller (its state is ``F_d``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from planner.plan_result import Plan
from planner.simulation.control import Command
from planner.simulation.gains import saturation_constants
from planner.simulation.references import References, interp_columns
from problems.allocation.closed_form import (
    saturation_gradient,
    saturation_weights,
    weighted_pseudoinverse,
)

__all__ = ["JerkReferences", "SaturationLaw", "build_saturation_terms"]

#: The law keeps its F_d this fraction of the half range inside the limits (inside the
#: rollout metrics' saturation tolerance 1e-3, so a clipped command counts as saturated).
_SAT_CLIP_MARGIN = 5e-4


def build_saturation_terms(dyn: Dynamics, E: np.ndarray, current: bool = False) -> ca.Function:
    """The terms of the paper's dynamic-state-feedback law (eqs. 27, 30) on the nominal model
    (``saturation_terms_in_current`` with ``current``: the bias in a constant current
    ``v_c`` (3,) NED [m/s], the last input).

    ``saturation_terms(q, w, F) -> (eta, lam, gamma, q_dot)``::

        w'     = M(q)^-1 (E F - bias(q, w))                     (eq. 25)
        q''    = B(q) w' + B'(q, q') w  = eta F + lam          (eq. 27)
        eta    = d q'' / d F = B M^-1 E                         (6+n, p)
        lam    = B' w - B M^-1 bias                              (6+n,)
        gamma  = eta' F + lam'  = (d q''/d(q, w)) . (q', w')     (6+n,)  at fixed F (eq. 30)
        q'     = B(q) w

    ``gamma`` is the time derivative of ``q''`` along the motion with the actuator forces
    held, i.e. ``q''' = eta F' + gamma``. It is computed exactly with CasADi's forward-mode
    directional derivative (``jtimes``) on the nominal model, not by finite differences.
    """
    nd = dyn.n_dof
    p = E.shape[1]
    f = dyn.functions
    q, w = ca.SX.sym("q", nd), ca.SX.sym("w", nd)
    F = ca.SX.sym("F", p)
    v_c = ca.SX.sym("v_c", 3)
    tau = ca.mtimes(ca.DM(np.asarray(E)), F)
    bias = f["bias_in_current"](q, w, v_c) if current else f["bias"](q, w)
    w_dot = ca.solve(f["mass_matrix"](q), tau - bias)
    q_dot = f["qdot"](q, w)
    qdd = f["qddot"](q, w, w_dot)
    eta = ca.jacobian(qdd, F)
    lam = ca.substitute(qdd, F, ca.DM.zeros(p))
    gamma = ca.jtimes(qdd, ca.vertcat(q, w), ca.vertcat(q_dot, w_dot))
    extra = [v_c] if current else []
    return ca.Function(
        "saturation_terms_in_current" if current else "saturation_terms",
        [q, w, F, *extra],
        [eta, lam, gamma, q_dot],
        ["q", "w", "F", *(["v_c"] * current)],
        ["eta", "lam", "gamma", "q_dot"],
    )


@dataclass(frozen=True)
class JerkReferences:
    """The reference configuration and its time derivatives at the control instants.

    ``q_dot = B(q_d) w_d``, ``q_ddot = B w_dot_d + B' w_d`` on the plan's grid,
    ``q_dddot`` by central differences (:func:`numpy.gradient`) of ``q_ddot`` on the
    plan's grid, all interpolated linearly; ``q_dddot = 0`` after the plan ends.

    Attributes
    ----------
    q, q_dot, q_ddot, q_dddot : (K+1, 6+n)
        [m, rad], [m/s, rad/s], [m/s^2, rad/s^2], [m/s^3, rad/s^3].
    """

    q: np.ndarray
    q_dot: np.ndarray
    q_ddot: np.ndarray
    q_dddot: np.ndarray

    @classmethod
    def from_plan(cls, dyn: Dynamics, plan: Plan, refs: References) -> JerkReferences:
        """Derivatives of ``plan`` through the nominal model's ``qdot`` and ``qddot``."""
        fn = dyn.functions
        t = refs.t
        n_plan = plan.t.size
        t_plan = plan.t - plan.t[0]
        qp, wp, ap = (np.asarray(a, dtype=float).T for a in (plan.q, plan.w, plan.w_dot))
        qd1_p = np.asarray(fn["qdot"].map(n_plan)(qp, wp)).T
        qd2_p = np.asarray(fn["qddot"].map(n_plan)(qp, wp, ap)).T
        qd3_p = np.gradient(qd2_p, t_plan, axis=0) if n_plan > 2 else np.zeros_like(qd2_p)
        qd3 = interp_columns(t_plan, qd3_p, t)
        qd3[t > t_plan[-1]] = 0.0
        return cls(
            q=refs.q,
            q_dot=interp_columns(t_plan, qd1_p, t),
            q_ddot=interp_columns(t_plan, qd2_p, t),
            q_dddot=qd3,
        )


class SaturationLaw:
    """The dynamic-state-feedback saturation law for one run.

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
    The weights ``hbar_i`` are :func:`problems.allocation.closed_form.saturation_weights`
    of ``F_d`` with ``C_i`` of :func:`planner.simulation.gains.saturation_constants` and
    the approaching/departing rule (gradient of the previous step); ``k_sat = 0`` gives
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

    Parameters
    ----------
    terms
        :func:`build_saturation_terms` of the nominal model.
    robot
        The nominal robot (allocation matrix, actuator limits [N, N m]).
    gains
        ``k_1`` [1/s], ``k_2`` [1/s^2], ``k_3`` [1/s^3] (each (6+n,)) and the scalar
        ``k_sat`` (0 switches the saturation weights off).
    refs
        Reference and derivatives at the control instants.
    control_dt
        Control period [s].
    current
        The current the law knows, (3,) NED [m/s], for ``terms`` built with ``current``
        (None: still water).
    """

    def __init__(
        self,
        terms: ca.Function,
        robot: Robot,
        gains: Mapping[str, np.ndarray],
        refs: JerkReferences,
        control_dt: float,
        current: np.ndarray | None = None,
    ) -> None:
        self._terms = terms
        self._extra = () if current is None else (np.asarray(current, dtype=float),)
        self._refs = refs
        self._dt = control_dt
        self._nd, self._p = robot.n_dof, robot.n_actuators
        self._E = np.asarray(robot.allocation_matrix)
        lim = np.asarray(robot.actuator_limits, dtype=np.float64)
        half = 0.5 * (lim[:, 1] - lim[:, 0])
        self._lim = lim
        self._lo_in = lim[:, 0] + _SAT_CLIP_MARGIN * half
        self._hi_in = lim[:, 1] - _SAT_CLIP_MARGIN * half
        self._k1, self._k2, self._k3 = gains["k_1"], gains["k_2"], gains["k_3"]
        k_sat = float(gains["k_sat"])
        self._C = saturation_constants(lim, k_sat) if k_sat > 0 else None
        # controller state: F_d (None until the first step), the mask it was allocated
        # for, the previous saturation gradient; and what the metrics report
        self._F_d: np.ndarray | None = None
        self._mask = np.ones(self._p)
        self._prev_grad: np.ndarray | None = None
        self._n_clipped = 0
        self._hbar_max = np.ones(self._p)

    def _terms_at(self, y: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(eta, lam, gamma, q_dot)`` at the measurement ``y`` and forces ``F``."""
        eta, lam, gam, qdot = self._terms(y[: self._nd], y[self._nd :], F, *self._extra)
        return (
            np.asarray(eta),
            np.asarray(lam).ravel(),
            np.asarray(gam).ravel(),
            np.asarray(qdot).ravel(),
        )

    def _allocate(
        self, eta: np.ndarray, lam: np.ndarray, q_ddot: np.ndarray, mask: np.ndarray
    ) -> np.ndarray:
        """``F_d`` giving ``q''`` on the healthy actuators (eq. 29), inside the margin."""
        F = weighted_pseudoinverse(eta, mask) @ (q_ddot - lam)
        return mask * np.clip(F, self._lo_in, self._hi_in)

    def command(self, k: int, y: np.ndarray, mask: np.ndarray) -> Command:
        """One step of the law at ``t_k``: ``F_cmd,k`` and the update of ``F_d``."""
        r = self._refs
        if self._F_d is None:  # t_0: F_d from the reference acceleration (eq. 29)
            self._mask = mask
            eta, lam, _, _ = self._terms_at(y, np.zeros(self._p))
            self._F_d = self._allocate(eta, lam, r.q_ddot[0], mask)
        F_d = self._F_d
        eta, lam, gam, qdot = self._terms_at(y, F_d)
        if np.any(mask != self._mask):  # a known fault: re-allocate, keeping q''_hat
            self._mask = mask
            qdd_hat = eta @ F_d + lam
            F_d = self._allocate(eta, lam, qdd_hat, mask)
            eta, lam, gam, qdot = self._terms_at(y, F_d)
            self._prev_grad = None
        mask = self._mask
        if self._C is None:
            hbar = np.ones(self._p)
        else:
            hbar = saturation_weights(F_d, self._lim, self._C, self._prev_grad)
            self._prev_grad = saturation_gradient(F_d, self._lim, self._C)
        self._hbar_max = np.maximum(self._hbar_max, np.where(mask > 0.5, hbar, 1.0))
        Gamma = mask / hbar
        e = r.q[k] - y[: self._nd]
        e[3:6] = np.arctan2(np.sin(e[3:6]), np.cos(e[3:6]))
        v = (
            r.q_dddot[k]
            + self._k1 * (r.q_ddot[k] - (eta @ F_d + lam))
            + self._k2 * (r.q_dot[k] - qdot)
            + self._k3 * e
        )
        nu = weighted_pseudoinverse(eta, Gamma) @ (v - gam)  # (p,) [N/s, N m/s]
        unmet = float(np.linalg.norm(eta @ nu + gam - v))
        F_next = F_d + self._dt * nu
        lo, hi = self._lo_in, self._hi_in
        self._n_clipped += bool(np.any((F_next < lo) | (F_next > hi)))
        F_k = mask * np.clip(F_d + 0.5 * self._dt * nu, lo, hi)
        self._F_d = mask * np.clip(F_next, lo, hi)
        return Command(F_k, self._E @ F_k, unmet, "saturation-law")

    def metrics(self, unmet: np.ndarray) -> dict[str, float]:
        """``saturation_clip_time`` [s], ``saturation_weight_max``, ``jerk_unmet_max``
        [m/s^3, rad/s^3] (``unmet`` is every step's ``|eta nu + gamma - v|``)."""
        return {
            "saturation_clip_time": float(self._n_clipped * self._dt),
            "saturation_weight_max": float(np.max(self._hbar_max)),
            "jerk_unmet_max": float(np.nanmax(unmet)),
        }

"""What a closed-loop controller is, and the default one: computed torque + allocation QP.

A controller is built per run (it holds the references and its own state) and asked once
per control step for the actuator forces::

    command(k, y, mask) -> Command(F, tau, unmet, status)

with ``y = (q, w) + noise`` the measurement at ``t_k`` and ``mask`` the health mask known
at ``t_k``. :class:`ComputedTorque` is ``"computed-torque"``; the paper's saturation law
is :class:`planner.simulation.saturation.SaturationLaw`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple, Protocol

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from planner.simulation.references import References
from problems.allocation import AllocationQP

__all__ = ["Command", "ComputedTorque", "Controller", "build_computed_torque"]


class Command(NamedTuple):
    """A controller's output for one control period ``[t_k, t_k+1)``.

    Attributes
    ----------
    F : (p,) [N, N m]
        Commanded actuator forces, held over the period.
    tau : (6+n,) [N, N m]
        The generalised force the controller asked for.
    unmet : float
        ``|E F - tau|`` of the allocation, or the saturation law's unmet jerk
        [m/s^3, rad/s^3].
    status : str
        Counted per run in the rollout's ``allocation_status``.
    """

    F: np.ndarray
    tau: np.ndarray
    unmet: float
    status: str


class Controller(Protocol):
    """A per-run controller: one :class:`Command` per control step, then its metrics."""

    def command(self, k: int, y: np.ndarray, mask: np.ndarray) -> Command:
        """Forces for step ``k`` from the measured ``y = [q, w]`` and the known ``mask``."""
        ...

    def metrics(self, unmet: np.ndarray) -> dict[str, float]:
        """Controller-specific figures of the run, given every step's ``unmet``."""
        ...


def build_computed_torque(dyn: Dynamics, current: bool = False) -> ca.Function:
    """Computed torque in quasi-velocity space on the nominal model.

    ``computed_torque(q, w, q_d, w_d, w_dot_d, k_p, k_d, k_i, z) -> (tau, e_w)``::

        e_q  = q_d - q            (Euler angles wrapped to (-pi, pi])
        e_w  = B(q)^-1 e_q        (configuration error in w coordinates)
        tau  = M(q) (w_dot_d + k_d (w_d - w) + k_p e_w + k_i z) + bias(q, w)

    with ``z`` the integral of ``e_w`` [m s, rad s] kept by the caller. With ``current``,
    ``computed_torque_in_current`` takes the current the controller knows, ``v_c`` (3,)
    NED [m/s], as its last input and uses the bias in it.
    """
    nd = dyn.n_dof
    f = dyn.functions
    q, w, qd, wd, ad = (ca.SX.sym(n, nd) for n in ("q", "w", "q_d", "w_d", "w_dot_d"))
    kp, kd, ki, z = (ca.SX.sym(n, nd) for n in ("k_p", "k_d", "k_i", "z"))
    v_c = ca.SX.sym("v_c", 3)
    e = qd - q
    ang = e[3:6]
    e = ca.vertcat(e[:3], ca.atan2(ca.sin(ang), ca.cos(ang)), e[6:])
    B = f["velocity_transform"](q)
    J1 = B[:3, :3]
    J2 = B[3:6, 3:6]
    e_w = ca.vertcat(ca.mtimes(J1.T, e[:3]), ca.solve(J2, e[3:6]), e[6:])
    a = ad + kd * (wd - w) + kp * e_w + ki * z
    bias = f["bias_in_current"](q, w, v_c) if current else f["bias"](q, w)
    tau = ca.mtimes(f["mass_matrix"](q), a) + bias
    extra = [v_c] if current else []
    return ca.Function(
        "computed_torque_in_current" if current else "computed_torque",
        [q, w, qd, wd, ad, kp, kd, ki, z, *extra],
        [tau, e_w],
        ["q", "w", "q_d", "w_d", "w_dot_d", "k_p", "k_d", "k_i", "z", *(["v_c"] * current)],
        ["tau", "e_w"],
    )


class ComputedTorque:
    """``tau = computed_torque(y, references)``, then ``F = AllocationQP.solve(tau, mask)``.

    Parameters
    ----------
    function
        :func:`build_computed_torque` of the nominal model.
    allocation
        A :class:`problems.allocation.AllocationQP` (warm-started across steps).
    gains
        ``k_p`` [1/s^2], ``k_d`` [1/s], ``k_i`` [1/s^3], each (6+n,); a non-zero ``k_i``
        integrates ``e_w`` (forward Euler).
    refs
        The references at the control instants.
    control_dt
        Control period [s].
    current
        The current the controller knows, (3,) NED [m/s], for a ``function`` built with
        ``current`` (None: still water).
    """

    def __init__(
        self,
        function: ca.Function,
        allocation: AllocationQP,
        gains: Mapping[str, np.ndarray],
        refs: References,
        control_dt: float,
        current: np.ndarray | None = None,
    ) -> None:
        self._function = function
        self._extra = () if current is None else (np.asarray(current, dtype=float),)
        self._allocation = allocation
        self._kp, self._kd, self._ki = gains["k_p"], gains["k_d"], gains["k_i"]
        self._integrate = bool(np.any(self._ki))
        self._refs = refs
        self._dt = control_dt
        nd = refs.q.shape[1]
        self._z = np.zeros(nd)  # integral of e_w [m s, rad s]
        self._F_prev: np.ndarray = np.zeros(allocation.n_actuators)

    def command(self, k: int, y: np.ndarray, mask: np.ndarray) -> Command:
        """Computed torque on the measurement, then the allocation QP with ``mask``."""
        r = self._refs
        nd = r.q.shape[1]
        tau, e_w = self._function(
            y[:nd],
            y[nd:],
            r.q[k],
            r.w[k],
            r.w_dot[k],
            self._kp,
            self._kd,
            self._ki,
            self._z,
            *self._extra,
        )
        tau = np.asarray(tau).ravel()
        if self._integrate:
            self._z = self._z + np.asarray(e_w).ravel() * self._dt
        res = self._allocation.solve(tau, mask=mask, F_prev=self._F_prev)
        F = np.asarray(res.F)
        self._F_prev = F
        return Command(F, tau, res.unmet_norm, res.status)

    def metrics(self, unmet: np.ndarray) -> dict[str, float]:
        """None beyond the loop's own (``allocation_unmet_max`` is ``max |E F - tau|``)."""
        return {}

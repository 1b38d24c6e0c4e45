"""Feedforward actuator forces of a joint reference: inverse dynamics + allocation.

``tau_k = M(q_k) w'_k + C w_k + D w_k + G`` at every node, then the fault-aware weighted
pseudoinverse of eq. (29), ``F = Psi E^T (E Psi E^T)^+ tau`` with
``Psi = diag(mask / hbar)`` and the saturation weights ``hbar`` of eqs. (33)-(35)
computed from the previous interval's forces. Forces are *not* clipped: a closed-form
plan reports where it needs more than its actuators give (see the plan metrics).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from problems.allocation.closed_form import (
    allocate_closed_form,
    saturation_gradient,
    saturation_weights,
)

__all__ = ["Feedforward", "feedforward_forces"]


@dataclass(frozen=True)
class Feedforward:
    F: np.ndarray  # (N, p)
    tau: np.ndarray  # (N, 6+n)
    masks: np.ndarray  # (N, p)
    unmet: np.ndarray  # (N, 6+n): tau - E F
    unmet_max: float


def feedforward_forces(
    robot: Robot,
    dyn: Dynamics,
    t: np.ndarray,
    q: np.ndarray,
    w: np.ndarray,
    w_dot: np.ndarray,
    faults=(),
    saturation: bool = True,
) -> Feedforward:
    """Actuator forces on the intervals ``[t_k, t_k+1)`` (N, p) from the node states."""
    N = len(t) - 1
    tau = dyn.inverse_dynamics(q[:N], w[:N], w_dot[:N])
    # An actuator failing at t_f gives no force on any interval that ends after t_f
    # (t_k+1 > t_f), the same rule as the NLP: "from that time on, zero".
    masks = np.ones((N, robot.n_actuators))
    for idx, tf in robot.normalize_faults(faults):
        masks[t[1:] > tf, idx] = 0.0
    E = robot.allocation_matrix
    limits = robot.actuator_limits
    span = limits[:, 1] - limits[:, 0]
    F = np.zeros((N, robot.n_actuators))
    unmet = np.zeros_like(tau)
    prev_grad = None
    hbar = np.ones(robot.n_actuators)
    for k in range(N):
        F[k], unmet[k] = allocate_closed_form(E, tau[k], masks[k], hbar)
        if saturation:
            # eqs. (33)-(35) are defined inside the limits: evaluate them at the forces
            # clipped to 99 % of the range.
            Fc = np.clip(F[k], limits[:, 0] + 0.005 * span, limits[:, 1] - 0.005 * span)
            hbar = saturation_weights(Fc, limits, previous_grad=prev_grad)
            prev_grad = saturation_gradient(Fc, limits)
    return Feedforward(
        F=F, tau=tau, masks=masks, unmet=unmet, unmet_max=float(np.abs(unmet).max()) if N else 0.0
    )

"""Feedforward actuator forces of a joint reference: inverse dynamics + allocation.

``tau_k = M(q_k) w'_k + C w_k + D w_k + G`` at every node, then the fault-aware weighted
pseudoinverse of eq. (29), ``F = Psi E^T (E Psi E^T)^+ tau`` with
``Psi = diag(mask / hbar)`` and the saturation weights ``hbar`` of eqs. (33)-(35)
computed from the previous interval's forces. Forces are *not* clipped: a closed-form
plan reports where it needs more than its actuators give (see the plan metrics).

In an ocean current the inverse dynamics are those in the current (hydrodynamic terms at
the velocity relative to the water, :mod:`models.currents`), the current (NED, m/s)
being three more numbers of the scan's parameters (one compiled scan serves every current;
still water keeps the scan of before).

The intervals depend on each other through ``hbar``, so the whole grid runs as one
compiled sequential scan (:func:`feedforward_block`: a CasADi ``mapaccum`` of one
interval's inverse dynamics, allocation and saturation update), a few calls per plan with
numbers only (:mod:`planner.compiled`). The pseudoinverse is the Jacobi SVD of
:func:`problems.allocation.symbolic.weighted_pseudoinverse_sx`, with the numpy version's
rank cut-off.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from planner.compiled import block_function, closed_form_functions, padded_length, scan_blocks
from problems.allocation.symbolic import saturation_weights_sx, weighted_pseudoinverse_sx

__all__ = ["FEEDFORWARD_BLOCK", "Feedforward", "feedforward_block", "feedforward_forces"]

#: Intervals per call of the compiled scan.
FEEDFORWARD_BLOCK = 64


@dataclass(frozen=True)
class Feedforward:
    F: np.ndarray  # (N, p)
    tau: np.ndarray  # (N, 6+n)
    masks: np.ndarray  # (N, p)
    unmet: np.ndarray  # (N, 6+n): tau - E F
    unmet_max: float


def feedforward_block(
    dyn: Dynamics, block: int = FEEDFORWARD_BLOCK, current: bool = False
) -> ca.Function:
    """``(s0, U, p) -> (S, Y)`` over ``block`` intervals, ``feedforward_block<block>``
    (``feedforward_current_block<block>`` with ``current``).

    One interval: ``s = [hbar; |dH/dF|_prev]`` (2p), ``u = [q; w; w_dot; mask]``
    (3 nd + p), ``p = [F_min; F_max; saturation (; v_c)]`` (2p + 1 (+ 3), saturation 0 or
    1, ``v_c`` the current NED [m/s]); ``y = [F; tau - E F; tau]`` (p + 2 nd). Start from
    ``s0 = [1..1; 0..0]``.
    """
    nd, na = dyn.n_dof, dyn.n_actuators
    E = dyn.robot.allocation_matrix
    s = ca.SX.sym("s", 2 * na)
    u = ca.SX.sym("u", 3 * nd + na)
    p = ca.SX.sym("p", 2 * na + 1 + (3 if current else 0))
    hbar, g_prev = s[:na], s[na:]
    q, w, w_dot, mask = u[:nd], u[nd : 2 * nd], u[2 * nd : 3 * nd], u[3 * nd :]
    limits = ca.horzcat(p[:na], p[na : 2 * na])
    saturation = p[2 * na]
    if current:
        tau = dyn.functions["inverse_dynamics_in_current"](q, w, w_dot, p[2 * na + 1 :])
    else:
        tau = dyn.functions["inverse_dynamics"](q, w, w_dot)
    X = weighted_pseudoinverse_sx(E, mask / hbar)  # (p, nd)
    F = ca.mtimes(X, tau)
    unmet = tau - ca.mtimes(ca.DM(E), F)
    hbar_next, g = saturation_weights_sx(F, limits, g_prev)
    s_next = ca.vertcat(
        ca.if_else(saturation, hbar_next, ca.DM.ones(na)), ca.if_else(saturation, g, 0 * g)
    )
    name = "feedforward_current" if current else "feedforward"
    step = ca.Function(name, [s, u, p], [s_next, ca.vertcat(F, unmet, tau)])
    return block_function(step, block)


def feedforward_forces(
    robot: Robot,
    dyn: Dynamics,
    t: np.ndarray,
    q: np.ndarray,
    w: np.ndarray,
    w_dot: np.ndarray,
    faults=(),
    saturation: bool = True,
    current: np.ndarray | None = None,
    between_blocks: Callable[[], None] | None = None,
) -> Feedforward:
    """Actuator forces on the intervals ``[t_k, t_k+1)`` (N, p) from the node states.

    ``robot`` may differ from ``dyn.robot`` in its actuator limits only; ``current`` (3,)
    NED [m/s] is the ocean current (None: still water); ``between_blocks()`` is called
    before every block of :data:`FEEDFORWARD_BLOCK` steps (a deadline check: it may
    raise).
    """
    N = len(t) - 1
    nd, na = robot.n_dof, robot.n_actuators
    # An actuator failing at t_f gives no force on any interval that ends after t_f
    # (t_k+1 > t_f), the same rule as the NLP: "from that time on, zero".
    masks = np.ones((N, na))
    for idx, tf in robot.normalize_faults(faults):
        masks[t[1:] > tf, idx] = 0.0
    if N == 0:
        empty = np.zeros((0, nd))
        return Feedforward(F=np.zeros((0, na)), tau=empty, masks=masks, unmet=empty, unmet_max=0.0)
    K = FEEDFORWARD_BLOCK
    if not all(np.isfinite(a[:N]).all() for a in (q, w, w_dot)):
        dyn.inverse_dynamics(q[:N], w[:N], w_dot[:N])  # raises, naming the argument
    in_current = current is not None
    config: dict = {"feedforward": K, **({"current": True} if in_current else {})}
    name = f"feedforward{'_current' if in_current else ''}_block{K}"
    fn = closed_form_functions(
        dyn, config, lambda: [feedforward_block(dyn, K, in_current)], (__name__,)
    )[name]
    U = np.zeros((padded_length(N, K), 3 * nd + na))
    U[:N] = np.hstack([q[:N], w[:N], w_dot[:N], masks])
    U[N:, : 3 * nd] = U[N - 1, : 3 * nd]  # padding: the last state, no actuator
    limits = robot.actuator_limits
    P = np.r_[limits[:, 0], limits[:, 1], float(saturation)]
    if in_current:
        P = np.r_[P, np.asarray(current, dtype=float)]
    before = None if between_blocks is None else (lambda _row: between_blocks())
    _, Y = scan_blocks(fn, np.r_[np.ones(na), np.zeros(na)], U, P, before_block=before)
    F, unmet, tau = Y[:N, :na].copy(), Y[:N, na : na + nd].copy(), Y[:N, na + nd :].copy()
    return Feedforward(F=F, tau=tau, masks=masks, unmet=unmet, unmet_max=float(np.abs(unmet).max()))

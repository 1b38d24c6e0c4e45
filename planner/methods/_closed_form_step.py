"""The closed-form resolution step as one CasADi Function (then compiled and cached).

One integration step of the multi-level resolution of :mod:`planner.methods._closed_form`
(kinematics, Jacobian and its derivative, the band-wise weighted damped pseudoinverses,
the null-space drag gradient, the task-space feedback, the explicit Euler update), written
once with SX symbols for a *configuration* (:class:`StepConfig`: bands, drag gradient on
or off, how the pseudoinverses are factorised); every other option, the weights and the
start state are numeric inputs, so one compiled library serves every request of that
configuration. The statements follow the interpreted loop they replaced line by line (kept
in ``benchmarks/closed_form.py``).

Signatures (``nd = 6+n``, ``nb`` bands; units m, rad, s)::

    step:  (x, u, p) -> (x_next, y)
      x = [q; q_dot_1; ..; q_dot_nb]                 (nd (1+nb),) state
      u = [x_ref; v_ref; a_1; ..; a_nb; h]            (7+3nb,)     one step's numbers
      p = [q0; W_1^-1; ..; W_nb^-1; W_all^-1; gains   see GAINS
           (; v_c)]                                   the current, NED [m/s] (config.current)
      y = [q_dot; q_ddot; p_ee]                        (2nd+3,)     at the step's start
    block: (x0, U, p) -> (X, Y)   K steps (mapaccum): U (nu, K), X and Y (., K)
    node_rates: (q, q_dot, q_ddot) -> (w, w_dot)       w = B^-1 q', w' = B^-1 (q'' - B' w)
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from planner.compiled import block_function, closed_form_functions
from planner.requests.options import ClosedFormOptions
from problems.allocation.symbolic import damped_pseudoinverse_sx, weighted_pseudoinverse_sx

__all__ = [
    "BLOCK_STEPS",
    "GAINS",
    "NORMAL_EQUATIONS_MIN_DAMPING",
    "StepConfig",
    "drag_potential_gradient",
    "node_rates_function",
    "resolution_block",
    "resolution_functions",
    "step_parameters",
]

#: The scalar inputs at the end of ``p``, in this order.
GAINS = ("kp", "kd", "k_null", "k_posture", "damping", "drag_gain", "inv_drag_scale2", "route")

#: Smallest ``damping`` that uses the normal equations (see :class:`StepConfig`) [m/rad].
NORMAL_EQUATIONS_MIN_DAMPING = 0.01

#: Integration steps per call of the block function (``benchmarks/closed_form.py``).
BLOCK_STEPS = 64


def drag_potential_gradient(dyn: Dynamics, q: ca.SX, qd: ca.SX, v_c: ca.SX | None = None) -> ca.SX:
    """``grad (D^T D)`` w.r.t. ``q`` plus w.r.t. ``q_dot`` (eq. 41, ``W_D = I``), with
    ``D = D(q, w)``, ``w = B(q)^-1 q_dot``; scale by ``1 / drag_scale^2`` for ``W_D``. In a
    current ``v_c`` (NED, m/s) ``D`` is the drag at the velocity relative to the water."""
    fns, nd = dyn.functions, dyn.n_dof
    qs, qds = ca.SX.sym("q", nd), ca.SX.sym("q_dot", nd)
    w = ca.solve(fns["velocity_transform"](qs), qds)
    if v_c is None:
        D = fns["drag_vector"](qs, w)
        ins = [qs, qds]
    else:
        cs = ca.SX.sym("v_c", 3)
        D = fns["drag_vector_in_current"](qs, w, cs)
        ins = [qs, qds, cs]
    p = ca.dot(D, D)
    grad = ca.Function("drag_gradient", ins, [ca.gradient(p, qs) + ca.gradient(p, qds)])
    return grad(q, qd) if v_c is None else grad(q, qd, v_c)


@dataclass(frozen=True)
class StepConfig:
    """What changes the step's expression (everything else is a numeric input).

    Attributes
    ----------
    n_bands
        Task bands (1: ``pseudoinverse``, 2: ``udmp-closed-form``).
    drag
        Null-space drag gradient on (``drag_gain > 0``).
    normal_equations
        Damped pseudoinverses through their normal equations (``damping >=``
        :data:`NORMAL_EQUATIONS_MIN_DAMPING`), else through the Jacobi SVD (truncated
        when ``damping = 0``).
    current
        The drag gradient in an ocean current, given as the last three numbers of ``p``
        (a new current never recompiles; still water keeps the step of before). Only with
        ``drag``: without the drag gradient the resolution is kinematic.
    """

    n_bands: int
    drag: bool
    normal_equations: bool
    current: bool = False

    @classmethod
    def of(
        cls, n_bands: int, drag_gain: float, damping: float, current: bool = False
    ) -> StepConfig:
        """The configuration of a request's options (``current``: planned in a current)."""
        drag = drag_gain > 0
        return cls(n_bands, drag, damping >= NORMAL_EQUATIONS_MIN_DAMPING, current and drag)

    @property
    def name(self) -> str:
        """``closed_form_step_<bands>[_drag[_current]]_<ne|svd>`` (a C identifier)."""
        drag = ("_drag_current" if self.current else "_drag") if self.drag else ""
        return f"closed_form_step_{self.n_bands}{drag}_{'ne' if self.normal_equations else 'svd'}"

    def key(self) -> dict:
        """What enters the cache key (``current`` only when on: still-water keys unchanged)."""
        d = asdict(self)
        if not self.current:
            del d["current"]
        return d


def _step(dyn: Dynamics, config: StepConfig) -> ca.Function:
    fns, nd, nb = dyn.functions, dyn.n_dof, config.n_bands
    x = ca.SX.sym("x", nd * (1 + nb))
    u = ca.SX.sym("u", 7 + 3 * nb)
    n_gains = nd * (2 + nb) + len(GAINS)
    p = ca.SX.sym("p", n_gains + (3 if config.current else 0))
    q = x[:nd]
    qd_b = [x[nd * (1 + b) : nd * (2 + b)] for b in range(nb)]
    x_ref, v_ref, h = u[0:3], u[3:6], u[6 + 3 * nb]
    acc = [u[6 + 3 * b : 9 + 3 * b] for b in range(nb)]
    q0 = p[:nd]
    winv = [p[nd * (1 + b) : nd * (2 + b)] for b in range(nb)]
    winv_all = p[nd * (1 + nb) : nd * (2 + nb)]
    g = dict(zip(GAINS, ca.vertsplit(p[nd * (2 + nb) : n_gains])))
    v_c = p[n_gains:] if config.current else None
    posture = ca.DM((np.arange(nd) >= 6).astype(float))
    pinv = damped_pseudoinverse_sx if config.normal_equations else weighted_pseudoinverse_sx

    J = fns["ee_jacobian"](q)  # (3, nd)
    qd = sum(qd_b[1:], qd_b[0])
    Jdot = fns["ee_jacobian_dot"](q, qd)
    p_ee = fns["ee_position"](q)
    residual = g["kp"] * (x_ref - p_ee) + g["kd"] * (v_ref - ca.mtimes(J, qd))
    grad = g["inv_drag_scale2"] * drag_potential_gradient(dyn, q, qd, v_c) if config.drag else None
    qdd_b: list[ca.SX] = [None] * nb  # type: ignore[list-item]
    for b in range(nb - 1, -1, -1):  # highest band first: its leftovers cascade down
        Jp = pinv(J, winv[b], g["damping"])
        demand = acc[b] - ca.mtimes(Jdot, qd_b[b])
        if b == 0:
            demand = demand + residual
            residual = ca.SX.zeros(3)
        qdd = ca.mtimes(Jp, demand)
        residual = residual + g["route"] * (demand - ca.mtimes(J, qdd))
        N_proj = ca.SX.eye(nd) - ca.mtimes(Jp, J)
        phi = -g["k_null"] * qd_b[b] - g["k_posture"] * posture * (q - q0) / nb
        if grad is not None:
            phi = phi - g["drag_gain"] * grad
        qdd_b[b] = qdd + ca.mtimes(N_proj, (winv[b] > 0) * phi)
    Jp_all = pinv(J, winv_all, g["damping"])
    qdd_b[0] = qdd_b[0] + ca.mtimes(Jp_all, residual)
    qd_next = [qd_b[b] + h * qdd_b[b] for b in range(nb)]
    q_next = q + h * sum(qd_next[1:], qd_next[0])
    y = ca.vertcat(qd, sum(qdd_b[1:], qdd_b[0]), p_ee)
    return ca.Function(
        config.name,
        [x, u, p],
        [ca.vertcat(q_next, *qd_next), y],
        ["x", "u", "p"],
        ["x_next", "y"],
    )


def resolution_block(dyn: Dynamics, config: StepConfig, block: int = BLOCK_STEPS) -> ca.Function:
    """``block`` resolution steps per call, ``<config.name>_block<block>`` (module docstring)."""
    return block_function(_step(dyn, config), block)


def node_rates_function(dyn: Dynamics) -> ca.Function:
    """``(q, q_dot, q_ddot) -> (w, w_dot)`` at one node (call it with ``(nd, n)`` columns)."""
    fns, nd = dyn.functions, dyn.n_dof
    q, qd, qdd = (ca.SX.sym(n, nd) for n in ("q", "q_dot", "q_ddot"))
    B = fns["velocity_transform"](q)
    w = ca.solve(B, qd)
    Bdot_w = fns["qddot"](q, w, ca.SX.zeros(nd))
    w_dot = ca.solve(B, qdd - Bdot_w)
    return ca.Function(
        "closed_form_node_rates", [q, qd, qdd], [w, w_dot], ["q", "q_dot", "q_ddot"], ["w", "w_dot"]
    )


def step_parameters(
    q0: np.ndarray,
    weights_inv: list[np.ndarray],
    winv_all: np.ndarray,
    opts: ClosedFormOptions,
    current: np.ndarray | None = None,
) -> np.ndarray:
    """The step's numeric parameters ``p``: start coordinates, weights, :data:`GAINS` and,
    for a configuration with a current, the current (3,) NED [m/s]."""
    gains = {
        "kp": opts.kp,
        "kd": opts.kd,
        "k_null": opts.k_null,
        "k_posture": opts.k_posture,
        "damping": opts.damping,
        "drag_gain": opts.drag_gain,
        "inv_drag_scale2": 1.0 / opts.drag_scale**2,
        "route": float(opts.route_residual),
    }
    tail = [] if current is None else [np.asarray(current, dtype=float)]
    return np.concatenate([q0, *weights_inv, winv_all, [gains[k] for k in GAINS], *tail])


def resolution_functions(dyn: Dynamics, config: StepConfig) -> dict[str, ca.Function]:
    """``{"block": resolution_block, "node_rates": node_rates_function}`` of ``config`` with
    :data:`BLOCK_STEPS` steps per block, compiled and cached (:mod:`planner.compiled`)."""
    block = BLOCK_STEPS
    fns = closed_form_functions(
        dyn,
        {"resolution": config.key(), "block": block},
        lambda: [resolution_block(dyn, config, block), node_rates_function(dyn)],
        (__name__,),
    )
    return {
        "block": fns[f"{config.name}_block{block}"],
        "node_rates": fns["closed_form_node_rates"],
    }

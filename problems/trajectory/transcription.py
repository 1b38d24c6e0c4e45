"""The symbolic transcription: node and interval functions of the multiple-shooting NLP.

Discretisation (``h`` = interval length [s], ``k = 0..N``)
---------------------------------------------------------
Decision variables at every node are the coordinates ``q_k``, quasi-velocities ``w_k``,
accelerations ``a_k = w_dot_k`` and actuator forces ``F_k`` (normalised ``f = F / F_s``).
The thrust is **continuous and piecewise linear** in time (its rate is piecewise
constant), so the accelerations are continuous too and the equations of motion are
imposed where they hold exactly, at the collocation points, in *inverse-dynamics* form:

.. math::
    r_k = \\frac{M(q_k) a_k + C w_k + D w_k + G - E F_k}{\\tau_s} = 0

(``tau_s`` = generalised force capacity per coordinate, so the rows are O(1); ``tau_s`` and
the force scale ``F_s`` come in the parameter vector, computed from the request's actuator
limits, so new limits never rebuild). In a build with a current (``layout.current``) the
rows use the dynamics in the current ``v_c`` of the parameter vector (hydrodynamic terms
at the velocity relative to the water, :mod:`models.currents`), and so does the drag
term of the objective: a motion that drifts with the water costs no drag. No forward
dynamics (a 9x9 solve) appears anywhere: the accelerations are *lifted* to decision
variables, which keeps every derivative small (the lesson of the prototype).

Node rows besides the dynamics: the end-effector offset ``e_k = p_ee(q_k) - r_k`` from the
reference ``r_k`` (node variables fixed by their bounds) along 13 directions
(``EE_DIRECTIONS``: the axes and the face and body diagonals of a cube), each bounded by
``tol_k / EE_RHO``: a 26-face polytope inscribed in the Euclidean ball of radius ``tol_k``
(so the error never exceeds ``tol_k``; the old per-axis box allowed ``sqrt(3) tol``) and
containing the ball of radius ``0.886 tol_k``. Linear rows in ``e`` keep IPOPT's steps well
conditioned: a curved ball row (squared or smoothed norm) made the solves of the ramped
square diverge. ``tol_k`` may vary along the task. Then the clearances of
:class:`models.geometry.CollisionModel` (links against the hull and each other, every body
against the seabed and the obstacles of the environment vector ``env`` in ``P``), each
``>= 0``.

``"trapezoidal"`` (second order): per interval

.. math::
    q_{k+1} - q_k - \\tfrac h2 (B(q_k) w_k + B(q_{k+1}) w_{k+1}) = 0, \\qquad
    w_{k+1} - w_k - \\tfrac h2 (a_k + a_{k+1}) = 0 .

``"hermite-simpson"`` (fourth order, separated form): a midpoint ``(q_m, w_m, a_m)`` per
interval with ``F_m = (F_k + F_k+1) / 2``,

.. math::
    q_m = \\tfrac12 (q_k + q_{k+1}) + \\tfrac h8 (\\dot q_k - \\dot q_{k+1}), \\quad
    q_{k+1} - q_k = \\tfrac h6 (\\dot q_k + 4 \\dot q_m + \\dot q_{k+1})

(and the same for ``w`` with ``a``), plus the inverse-dynamics residual at the midpoint.

Objective terms (each reported separately; ``c_*`` come in the parameter vector, so
weights change without a rebuild; quadrature weights ``omega_k`` of the scheme)
---------------------------------------------------------------------------------
* ``acceleration`` = ``sum_k omega_k h sum_i c_acc,i a_k,i^2``, ``c_acc,i = w / omega_i^4``
  with the vehicle bandwidth for the vehicle coordinates and the arm bandwidth for the
  joints: a motion of amplitude ``A`` at frequency ``omega`` costs ``(A omega^2 /
  omega_i^2)^2``, i.e. motion above a subsystem's bandwidth is penalised (the frequency
  split of the paper, recast). The vehicle is ``(omega_arm / omega_vehicle)^4`` times
  more expensive to accelerate than the arm.
* ``jerk`` = ``sum_k h sum_{i<6} c_jerk,i ((a_k+1,i - a_k,i) / h)^2`` (vehicle only).
* ``drag`` = ``sum_k omega_k h sum_i c_drag,i D_k,i^2`` with ``D = D(q, w) w / tau_s``
  (``c_drag`` carries the normalisation by a reference drag, see ``NLPWeights``).
* ``effort`` = ``sum_k omega_k h sum_j c_effort,j f_k,j^2``.
* ``smoothness`` = ``sum_k h sum_j c_smooth,j ((f_k+1,j - f_k,j) / h)^2``.
* ``velocity`` = ``sum_k omega_k h sum_i c_vel,i w_k,i^2``, ``c_vel,i = w / omega_i^2``: the
  low-frequency end of the same split (a slow drift of amplitude rate ``v`` costs
  ``(v / omega_i)^2``); without it nothing but drag opposes a steady vehicle drift.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.geometry import CollisionModel
from problems.trajectory.layout import NLPLayout

__all__ = [
    "EE_DIRECTIONS",
    "EE_RHO",
    "TERM_NAMES",
    "BlockFunctions",
    "Transcription",
    "scales",
    "transcribe",
]


def _ball_directions() -> np.ndarray:
    """The 13 unit directions (axes, face and body diagonals of a cube) of the end-effector
    rows: ``|u . e| <= d`` for all of them is a 26-face polytope between the balls of
    radius ``d`` and ``EE_RHO d``."""
    dirs: list[np.ndarray] = []
    for v in itertools.product((-1.0, 0.0, 1.0), repeat=3):
        u = np.asarray(v)
        if u.any() and not any(np.allclose(u / np.linalg.norm(u), -d) for d in dirs):
            dirs.append(u / np.linalg.norm(u))
    return np.array(dirs)


#: (13, 3) directions of the end-effector rows.
EE_DIRECTIONS = _ball_directions()
#: Largest |e| inside ``|EE_DIRECTIONS e| <= 1`` (its vertices' norm): rows bounded by
#: ``tol / EE_RHO`` keep the Euclidean error within ``tol`` and allow at least
#: ``tol / EE_RHO = 0.886 tol`` in every direction.
EE_RHO = 1.1280928107595818

TERM_NAMES = ("acceleration", "jerk", "drag", "effort", "smoothness", "velocity")


@dataclass(frozen=True)
class BlockFunctions:
    """One kind of stage function and its derivatives (CasADi SX Functions).

    ``value(v, P[, c]) -> (g, terms)``; ``jac(v, P[, c]) -> (g, J_g, l, grad_l)``;
    ``hess(v, P[, c], sigma, lam) -> triu(d^2 (sigma l + lam^T g) / dv^2)``, where
    ``l = sum(terms)`` and ``c`` is the per-instance quadrature weight (node blocks).
    """

    name: str
    value: ca.Function
    jac: ca.Function
    hess: ca.Function
    has_weight: bool

    def functions(self) -> list[ca.Function]:
        return [self.value, self.jac, self.hess]


@dataclass(frozen=True)
class Transcription:
    """The node and interval blocks."""

    layout: NLPLayout
    node: BlockFunctions
    interval: BlockFunctions

    def blocks(self) -> list[BlockFunctions]:
        return [self.node, self.interval]


def scales(E: np.ndarray, limits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(F_scale (p,), tau_scale (n,))`` [N, N m] for actuator ``limits`` (p, 2): the largest
    |limit| per actuator, and the generalised force capacity ``|E| F_scale`` per coordinate
    (row scaling)."""
    F_scale = np.maximum(np.abs(np.asarray(limits, dtype=float)).max(axis=1), 1e-9)
    return F_scale, np.maximum(np.abs(np.asarray(E, dtype=float)) @ F_scale, 1e-9)


def _derivatives(name: str, v, P, extra: list, g, terms) -> BlockFunctions:
    l = ca.sum1(terms)
    lam = ca.SX.sym("lam", g.shape[0])
    sigma = ca.SX.sym("sigma")
    H = ca.triu(ca.hessian(sigma * l + ca.dot(lam, g), v)[0])
    ins = [v, P, *extra]
    names = ["v", "p"] + (["c"] if extra else [])
    value = ca.Function(f"{name}_value", ins, [g, terms], names, ["g", "terms"])
    jac = ca.Function(
        f"{name}_jac",
        ins,
        [g, ca.jacobian(g, v), l, ca.gradient(l, v)],
        names,
        ["g", "jac_g", "l", "grad_l"],
    )
    hess = ca.Function(f"{name}_hess", [*ins, sigma, lam], [H], [*names, "sigma", "lam"], ["hess"])
    return BlockFunctions(name, value, jac, hess, bool(extra))


def transcribe(
    dyn: Dynamics, layout: NLPLayout, collision: CollisionModel | None = None
) -> Transcription:
    """Build the symbolic node and interval functions for ``dyn.robot`` and ``layout``
    (with the clearance rows of ``collision`` when given; ``layout.n_clear`` must match)."""
    robot = dyn.robot
    fn = dyn.functions
    E = ca.DM(np.asarray(robot.allocation_matrix, dtype=float))  # (n, p)
    ys, ms, ps = layout.y_slices, layout.m_slices, layout.p_slices

    P = ca.SX.sym("P", layout.n_p)
    h = P[ps["h"]]
    c_acc, c_jerk, c_drag = P[ps["c_acc"]], P[ps["c_jerk"]], P[ps["c_drag"]]
    c_eff, c_sm, c_vel = P[ps["c_effort"]], P[ps["c_smooth"]], P[ps["c_vel"]]
    F_scale, inv_tau, env = P[ps["F_scale"]], P[ps["inv_tau"]], P[ps["env"]]

    v_c = P[ps["current"]] if layout.current else None

    def inverse_dynamics(q, w, a):
        if v_c is None:
            return fn["inverse_dynamics"](q, w, a)
        return fn["inverse_dynamics_in_current"](q, w, a, v_c)

    def drag(q, w):
        return fn["drag_vector"](q, w) if v_c is None else fn["drag_vector_in_current"](q, w, v_c)

    def residual(q, w, a, f):
        return (inverse_dynamics(q, w, a) - ca.mtimes(E, F_scale * f)) * inv_tau

    def point_terms(q, w, a, f, weight):
        """The acceleration, drag and effort terms at one collocation point."""
        D = drag(q, w) * inv_tau
        wh = weight * h
        return ca.vertcat(
            wh * ca.dot(c_acc, a * a),
            0,
            wh * ca.dot(c_drag, D * D),
            wh * ca.dot(c_eff, f * f),
            0,
            wh * ca.dot(c_vel, w * w),
        )

    # ---- node block: v = y_k
    v = ca.SX.sym("y", layout.n_y)
    q, w, a, f, r = (v[ys[k]] for k in ("q", "w", "a", "f", "r"))
    c = ca.SX.sym("c")
    offset = fn["ee_position"](q) - r
    rows_node = [residual(q, w, a, f), ca.mtimes(ca.DM(EE_DIRECTIONS), offset)]
    if collision is not None:
        if collision.n_rows != layout.n_clear or collision.layout.size != layout.n_env:
            raise ValueError("layout.n_clear / n_env do not match the collision model")
        rows_node.append(collision.functions["clearance"](q, env))
    g_node = ca.vertcat(*rows_node)
    terms = point_terms(q, w, a, f, c)
    node = _derivatives("node", v, P, [c], g_node, terms)

    # ---- interval block: v = [y_k, m_k, y_k+1]
    vi = ca.SX.sym("yy", layout.stride + layout.n_y)
    y0, y1 = vi[: layout.n_y], vi[layout.stride :]
    q0, w0, a0, f0 = (y0[ys[k]] for k in ("q", "w", "a", "f"))
    q1, w1, a1, f1 = (y1[ys[k]] for k in ("q", "w", "a", "f"))
    qd0, qd1 = fn["qdot"](q0, w0), fn["qdot"](q1, w1)
    rows = []
    terms = ca.vertcat(
        0,
        ca.dot(c_jerk, (a1[:6] - a0[:6]) ** 2) / h,
        0,
        0,
        ca.dot(c_sm, (f1 - f0) ** 2) / h,
        0,
    )
    if layout.midpoints:
        m = vi[layout.n_y : layout.stride]
        qm, wm, am = (m[ms[k]] for k in ("q", "w", "a"))
        fm = 0.5 * (f0 + f1)
        qdm = fn["qdot"](qm, wm)
        rows += [
            q1 - q0 - h / 6 * (qd0 + 4 * qdm + qd1),
            w1 - w0 - h / 6 * (a0 + 4 * am + a1),
            residual(qm, wm, am, fm),
            qm - 0.5 * (q0 + q1) - h / 8 * (qd0 - qd1),
            wm - 0.5 * (w0 + w1) - h / 8 * (a0 - a1),
        ]
        terms = terms + point_terms(qm, wm, am, fm, 4.0 / 6.0)
    else:
        rows += [q1 - q0 - h / 2 * (qd0 + qd1), w1 - w0 - h / 2 * (a0 + a1)]
    if layout.rate_rows:
        rows.append(f1 - f0)
    interval = _derivatives("interval", vi, P, [], ca.vertcat(*rows), terms)

    return Transcription(layout, node, interval)

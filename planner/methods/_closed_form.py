"""The resolution shared by the closed-form planners ``pseudoinverse`` and ``udmp-closed-form``.

Both resolve the end-effector task at the acceleration level in the coordinates ``q``
(paper eqs. 8-9, 11-13, 38-39) and integrate the result on a fine grid:

.. math::
    \\ddot q = \\sum_i J^+_{W_i}(\\ddot x_{d_i} - \\dot J \\dot q_i)
              + (I - J^+_{W_i} J)\\,\\ddot\\phi_i

* ``pseudoinverse``: one level, Moore-Penrose (``W = I``), the task as straight
  segments with parabolic blends (conventional planning, Craig/Fu) through its corner
  points, no null-space objective.
* ``udmp-closed-form``: the task's Fourier series split into a low band (harmonics
  ``<= r1``) and a high band; band 1 mapped with ``W_1``, band 2 with ``W_2``:
  Case I (``case=1``, partial) ``W_1 = diag(h)``, ``W_2 = diag(0.., h_arm)``;
  Case II (``case=2``, total) ``W_1 = diag(h_vehicle, 0..)``, ``W_2`` as in Case I;
  weights ``h_i = f(zeta_i)`` from :func:`models.modal_analysis`; null-space drag
  gradient ``phi_i = -kappa grad p``, ``p = D^T W_D D`` (eqs. 40-42).

Robustness (documented departures):

* Closed-loop inverse kinematics: a task-space feedback ``K_p e + K_d e'`` is added to
  the demand so that integration drift does not accumulate.
* Weighted pseudoinverses are truncated-SVD (``problems.weighted_pseudoinverse``): with
  ``W_2`` only the arm moves, and the paper's planar arm cannot move the end-effector
  sideways. The part of a band that its level cannot produce is routed to the next
  level (band 2 -> ``W_1`` -> all coordinates with ``diag(h)``) when
  ``route_residual=True`` (default), else it is dropped and shows up as task error.
* Acceleration-level resolution lets null-space velocities drift; each band's
  null-space velocity is damped by ``-k_null q_dot_i``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.errors import SolverError
from models.modal import ModalAnalysis, modal_analysis
from models.robot import Robot
from planner.feedforward import feedforward_forces
from planner.methods.base import MethodResult
from planner.methods.context import Deadline, PlanningContext
from planner.requests.options import ClosedFormOptions
from problems.allocation.closed_form import weighted_pseudoinverse
from problems.trajectory import interval_masks
from problems.trajectory.diagnosis import check_authority

__all__ = [
    "DragGradient",
    "JointTrajectory",
    "closed_form_result",
    "resolve_closed_form",
    "udmp_weights",
]

#: Integration steps between two deadline checks (a check costs ~1 us, a step ~100 us).
_CHECK_EVERY = 64


@dataclass(frozen=True)
class JointTrajectory:
    """Joint references on a grid, with the residual task error of the resolution."""

    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    q_ddd: np.ndarray
    ee: np.ndarray
    ee_ref: np.ndarray
    solve_time: float
    steps: int


class DragGradient:
    """``grad p`` of ``p = D(q, w)^T W_D D(q, w)`` with ``w = B(q)^-1 q_dot`` (eq. 41)."""

    def __init__(self, dyn: Dynamics, scale: float) -> None:
        nd = dyn.n_dof
        q = ca.SX.sym("q", nd)
        qd = ca.SX.sym("q_dot", nd)
        B = dyn.functions["velocity_transform"](q)
        w = ca.solve(B, qd)
        D = dyn.functions["drag_vector"](q, w)
        p = ca.dot(D, D) / scale**2
        self.fn = ca.Function(
            "drag_potential_gradient", [q, qd], [ca.gradient(p, q) + ca.gradient(p, qd)]
        )

    def __call__(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        return np.asarray(self.fn(q, qd)).ravel()


def _winv(h: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Diagonal of ``W^-1`` scaled to a largest entry of 1.

    ``J_W^+`` does not change when ``W`` is scaled, but the damping of the damped
    least-squares inverse acts on the singular values of ``J W^-1/2``; normalising keeps
    ``damping`` meaningful whatever the units of the weights.
    """
    winv = np.where(active, 1.0 / h, 0.0)
    top = winv.max()
    return winv / top if top > 0 else winv


def resolve_closed_form(
    robot: Robot,
    dyn: Dynamics,
    bands: list[Any],
    weights_inv: list[np.ndarray],
    t: np.ndarray,
    q0: np.ndarray,
    w0: np.ndarray,
    reference: Any,
    opts: ClosedFormOptions,
    winv_all: np.ndarray,
    drag_gradient: DragGradient | None = None,
    deadline: Deadline | None = None,
) -> JointTrajectory:
    """Integrate the multi-level resolution on the grid ``t``.

    Parameters
    ----------
    bands
        Task bands (objects with ``acceleration(t)`` (len(t), 3), NED offsets); band ``i``
        is mapped with ``weights_inv[i]`` (the diagonal of ``W_i^{-1}``).
    reference
        The total reference: ``position(t)``, ``velocity(t)``, ``acceleration(t)``
        (absolute NED, already anchored).
    winv_all
        ``W^{-1}`` of the last level (all coordinates) that takes feedback and residuals.
    deadline
        Checked every few integration steps (:class:`~models.errors.PlanningTimeout`).

    Raises
    ------
    SolverError
        The integration diverged (non-finite coordinates), with the time it did.
    """
    t0 = time.perf_counter()
    fns = dyn.functions
    nd = robot.n_dof
    N = len(t) - 1
    sub = opts.substeps
    # fine grid for integration
    tf = np.concatenate(
        [np.linspace(t[k], t[k + 1], sub, endpoint=False) for k in range(N)] + [t[-1:]]
    )
    x_ref = reference.position(tf)
    v_ref = reference.velocity(tf)
    band_acc = [b.acceleration(tf) for b in bands]
    B0 = np.asarray(fns["velocity_transform"](q0))
    qd_bands = [np.zeros(nd) for _ in bands]
    qd_bands[0] = np.linalg.solve(B0, w0)
    q = np.array(q0, dtype=float)
    eye = np.eye(nd)
    posture = (np.arange(nd) >= 6).astype(float)
    qs = np.zeros((len(tf), nd))
    qds = np.zeros((len(tf), nd))
    qdds = np.zeros((len(tf), nd))
    ee = np.zeros((len(tf), 3))
    for i in range(len(tf)):
        if deadline is not None and i % _CHECK_EVERY == 0:
            deadline.check(f"in the closed-form resolution at t = {tf[i]:.3f} s")
        J = np.asarray(fns["ee_jacobian"](q))
        qd = sum(qd_bands)
        Jdot = np.asarray(fns["ee_jacobian_dot"](q, qd))
        x = np.asarray(fns["ee_position"](q)).ravel()
        e = x_ref[i] - x
        ed = v_ref[i] - J @ qd
        residual = opts.kp * e + opts.kd * ed
        qdd_total = np.zeros(nd)
        grad = drag_gradient(q, qd) if drag_gradient is not None and opts.drag_gain > 0 else None
        # highest band first: its leftovers cascade down to the lower levels
        qdd_bands = [np.zeros(nd) for _ in bands]
        for b in range(len(bands) - 1, -1, -1):
            Jp = weighted_pseudoinverse(J, weights_inv[b], damping=opts.damping)
            jdot = Jdot @ qd_bands[b]  # the bands add up to Jdot(q, q_dot) q_dot
            demand = band_acc[b][i] - jdot
            if b == 0:
                demand = demand + residual
                residual = np.zeros(3)
            qdd = Jp @ demand
            left = demand - J @ qdd
            if opts.route_residual:
                residual = residual + left
            N_proj = eye - Jp @ J
            phi = -opts.k_null * qd_bands[b] - opts.k_posture * posture * (q - q0) / len(bands)
            if grad is not None:
                phi = phi - opts.drag_gain * grad
            qdd_bands[b] = qdd + N_proj @ ((weights_inv[b] > 0) * phi)
        if np.linalg.norm(residual) > 0:
            Jp_all = weighted_pseudoinverse(J, winv_all, damping=opts.damping)
            qdd_bands[0] = qdd_bands[0] + Jp_all @ residual
        qdd_total = sum(qdd_bands)
        qs[i], qds[i], qdds[i], ee[i] = q, qd, qdd_total, x
        if i == len(tf) - 1:
            break
        h = tf[i + 1] - tf[i]
        for b in range(len(bands)):
            qd_bands[b] = qd_bands[b] + h * qdd_bands[b]
        q = q + h * sum(qd_bands)
        if not np.all(np.isfinite(q)):
            raise SolverError(f"closed-form resolution diverged at t = {tf[i]:.3f} s")
    idx = np.arange(0, len(tf), sub)
    q_g, qd_g, qdd_g = qs[idx], qds[idx], qdds[idx]
    # quasi-velocities: w = B^-1 q', w' = B^-1 (q'' - B' w)
    w = np.array(
        [
            np.linalg.solve(np.asarray(fns["velocity_transform"](qk)), qdk)
            for qk, qdk in zip(q_g, qd_g)
        ]
    )
    Bdw = np.asarray(fns["qddot"](q_g.T, w.T, np.zeros_like(w).T)).T
    w_dot = np.array(
        [
            np.linalg.solve(np.asarray(fns["velocity_transform"](qk)), r)
            for qk, r in zip(q_g, qdd_g - Bdw)
        ]
    )
    dt = np.gradient(t)
    q_ddd = np.gradient(qdd_g, axis=0) / dt[:, None]
    return JointTrajectory(
        t=t,
        q=q_g,
        w=w,
        w_dot=w_dot,
        q_ddd=q_ddd,
        ee=ee[idx],
        ee_ref=x_ref[idx],
        solve_time=time.perf_counter() - t0,
        steps=len(tf),
    )


def udmp_weights(
    robot: Robot, dyn: Dynamics, opts: ClosedFormOptions, q0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, ModalAnalysis]:
    """``(W_1^-1, W_2^-1, W_all^-1, modal)`` diagonals for Case I / II."""
    modal = modal_analysis(robot, q0, dynamics=dyn)
    h = np.asarray(modal.weights)
    nd = robot.n_dof
    usable = np.ones(nd, bool)
    if opts.lock_roll_pitch:
        usable[3:5] = False
    vehicle = (np.arange(nd) < 6) & usable
    arm = np.arange(nd) >= 6
    winv_all = _winv(h, usable)
    w1 = _winv(h, usable if opts.case == 1 else vehicle)
    w2 = _winv(h, arm) if robot.n_joints else _winv(h, vehicle)
    return w1, w2, winv_all, modal


#: A resolution whose end-effector error exceeds this many times the task's size (plus
#: 1 m) has diverged: it is not a plan.
_DIVERGENCE_FACTOR = 10.0


def _check_divergence(traj: JointTrajectory) -> None:
    """Raise :class:`~models.errors.SolverError` naming the time the resolution diverged:
    non-finite numbers, or an end-effector error far beyond the task's size."""
    with np.errstate(over="ignore", invalid="ignore"):
        err = np.linalg.norm(traj.ee - traj.ee_ref, axis=1)
    size = float(np.max(np.linalg.norm(traj.ee_ref - traj.ee_ref[0], axis=1))) + 1.0
    bad = ~np.isfinite(err) | (err > _DIVERGENCE_FACTOR * size)
    for name in ("q", "w", "w_dot"):
        bad |= ~np.all(np.isfinite(getattr(traj, name)), axis=1)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise SolverError(
            f"the closed-form resolution diverged at t = {traj.t[k]:.3f} s (end-effector "
            f"error {err[k]:.4g} m against a task of {size - 1.0:.4g} m): the task is too "
            "fast for this robot and method (try a longer period, or udmp-nlp)",
            field="task",
        )


def closed_form_result(
    ctx: PlanningContext,
    opts: ClosedFormOptions,
    bands: list[Any],
    weights_inv: list[np.ndarray],
    winv_all: np.ndarray,
    reference: Any,
    stats: dict[str, Any],
) -> MethodResult:
    """Resolve, integrate and allocate: the shared tail of both closed-form methods.

    The feedforward forces are inverse dynamics plus the fault-aware allocation of
    eq. (29) (with the saturation weights of eqs. 33-35 when ``opts.saturation_weights``).
    """
    dyn = ctx.dynamics
    # the same authority check as the NLP: faults that leave a direction uncontrollable
    check_authority(ctx.robot, interval_masks(ctx.robot, ctx.faults, ctx.t), ctx.t)
    drag = DragGradient(dyn, opts.drag_scale) if opts.drag_gain > 0 else None
    traj = resolve_closed_form(
        ctx.robot,
        dyn,
        bands,
        weights_inv,
        ctx.t,
        ctx.q0,
        ctx.w0,
        reference,
        opts,
        winv_all,
        drag,
        ctx.deadline,
    )
    ctx.deadline.check("after the closed-form resolution")
    _check_divergence(traj)
    ff = feedforward_forces(
        ctx.robot,
        dyn,
        traj.t,
        traj.q,
        traj.w,
        traj.w_dot,
        ctx.faults,
        saturation=opts.saturation_weights,
    )
    return MethodResult(
        t=traj.t,
        q=traj.q,
        w=traj.w,
        w_dot=traj.w_dot,
        F=ff.F,
        options=opts.model_dump(),
        stats={
            "status": "ok",
            "resolve_time": traj.solve_time,
            "integration_steps": traj.steps,
            "allocation_unmet_max": ff.unmet_max,
            **stats,
        },
        reference=reference if reference is not ctx.task else None,
    )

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
* Weighted pseudoinverses are damped least squares (``damping``), or truncated SVDs with
  ``damping = 0`` (``problems.allocation.symbolic``, the SX form of
  ``problems.weighted_pseudoinverse``): with
  ``W_2`` only the arm moves, and the paper's planar arm cannot move the end-effector
  sideways. The part of a band that its level cannot produce is routed to the next
  level (band 2 -> ``W_1`` -> all coordinates with ``diag(h)``) when
  ``route_residual=True`` (default), else it is dropped and shows up as task error.
* Acceleration-level resolution lets null-space velocities drift; each band's
  null-space velocity is damped by ``-k_null q_dot_i``.

The integration runs as compiled code (:mod:`planner.methods._closed_form_step`: one
CasADi Function per configuration, a block of steps per call, numbers only); this module
prepares its inputs, keeps the deadline and divergence checks between blocks, and turns
the result into quasi-velocities and feedforward forces.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from models.dynamics import Dynamics
from models.errors import SolverError
from models.modal import ModalAnalysis, modal_analysis
from models.robot import Robot
from planner.compiled import padded_length, scan_blocks
from planner.feedforward import feedforward_forces
from planner.methods._closed_form_step import StepConfig, resolution_functions, step_parameters
from planner.methods.base import CostEstimate, MethodResult, PlanningMethod
from planner.methods.catch_up import task_window
from planner.methods.context import Deadline, PlanningContext
from planner.requests.options import ClosedFormOptions, UDMPClosedFormOptions
from problems.trajectory import interval_masks
from problems.trajectory.diagnosis import check_request_authority

__all__ = [
    "CHECK_TIME",
    "INTERVAL_TIME",
    "ClosedFormMethod",
    "JointTrajectory",
    "closed_form_cost",
    "closed_form_result",
    "resolve_closed_form",
    "udmp_weights",
]

# Cost model (CostEstimate), measured on the 2-core reference machine with the compiled
# closed forms (paper-uvms and odin, both methods, dt 0.05 to 0.002 s, 1 to 16 substeps):
# 0.6-1 us per integration step for the pseudoinverse, 5.7-21 us for UDMP (its
# frequency bands are evaluated on the fine grid), and per grid interval 9-10 us for the
# feedforward allocation, task and metrics plus ~19 us per arm joint for the collision
# check of the finished plan (planner.violations, 21 points per link). The constants are
# about half the fastest figures: a lower bound even on a machine twice as fast.

#: Lower bound of the feedforward allocation's (and metrics') time per grid interval [s].
INTERVAL_TIME = 4.0e-6
#: Lower bound of the collision check's time per grid interval and arm joint [s].
CHECK_TIME = 9.0e-6


class ClosedFormMethod(PlanningMethod):
    """A closed-form planner (compiled CasADi calls, which release the GIL), with the cost
    model above: a subclass sets :attr:`step_time`."""

    holds_gil = False  # compiled CasADi calls release the GIL (benchmarks/closed_form.py)
    #: Lower bound of the time per integration step [s].
    step_time: ClassVar[float] = 0.0

    def cost(self, robot: Robot, duration: float, dt: float, options: Any) -> CostEstimate:
        """:func:`closed_form_cost` with this method's :attr:`step_time`."""
        return closed_form_cost(robot, duration, dt, options.substeps, self.step_time)


def closed_form_cost(
    robot: Robot, duration: float, dt: float, substeps: int, step_time: float
) -> CostEstimate:
    """:class:`CostEstimate` of a closed-form plan: ``duration / dt x substeps``
    integration steps of ``step_time`` [s] each, and per grid interval the allocation
    (after the resolution's last deadline check: the reserve) and the collision check."""
    intervals = duration / dt
    steps = intervals * substeps + 1
    reserve = intervals * INTERVAL_TIME
    least = steps * step_time + reserve + intervals * robot.n_joints * CHECK_TIME
    return CostEstimate(least=least, reserve=reserve)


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


def _winv(h: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Diagonal of ``W^-1`` scaled to a largest entry of 1.

    ``J_W^+`` does not change when ``W`` is scaled, but the damping of the damped
    least-squares inverse acts on the singular values of ``J W^-1/2``; normalising keeps
    ``damping`` meaningful whatever the units of the weights.
    """
    winv = np.where(active, 1.0 / h, 0.0)
    top = winv.max()
    return winv / top if top > 0 else winv


def _fine_grid(t: np.ndarray, substeps: int) -> np.ndarray:
    """``substeps`` equal steps per interval of ``t`` and its last node (the values of
    ``np.linspace(t_k, t_k+1, substeps, endpoint=False)``, interval by interval)."""
    step = np.diff(t) / substeps
    inner = np.arange(substeps)[None, :] * step[:, None] + t[:-1, None]
    return np.concatenate([inner.ravel(), t[-1:]])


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
    deadline: Deadline | None = None,
    current: np.ndarray | None = None,
) -> JointTrajectory:
    """Integrate the multi-level resolution on the grid ``t``.

    ``opts.substeps`` explicit Euler steps per interval, a block of them per call of the
    compiled step (:mod:`planner.methods._closed_form_step`).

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
        Checked before every block of steps (:class:`~models.errors.PlanningTimeout`).
    current
        (3,) ocean current, NED [m/s] (None: still water): the null-space drag gradient
        acts on the drag relative to the water.

    Raises
    ------
    SolverError
        The integration diverged (non-finite coordinates), with the time it did.
    """
    t0 = time.perf_counter()
    nd, nb = robot.n_dof, len(bands)
    config = StepConfig.of(nb, opts.drag_gain, opts.damping, current is not None)
    fns = resolution_functions(dyn, config)
    tf = _fine_grid(t, opts.substeps)
    n = len(tf)

    def check_deadline(start: int) -> None:
        if deadline is not None:
            deadline.check(f"in the closed-form resolution at t = {tf[start]:.3f} s")

    U = np.zeros((padded_length(n, fns["block"].size2_in(1)), 7 + 3 * nb))
    curves = [reference.position, reference.velocity] + [b.acceleration for b in bands]
    for start in range(0, n, _EVAL_CHUNK):  # the task's series on the fine grid, in chunks
        check_deadline(start)
        rows = slice(start, min(start + _EVAL_CHUNK, n))
        for c, curve in enumerate(curves):
            U[rows, 3 * c : 3 * c + 3] = curve(tf[rows])
    U[: n - 1, 6 + 3 * nb] = np.diff(tf)  # the last step (and the padding) does not move
    x0 = np.zeros(nd * (1 + nb))
    x0[:nd] = q0
    x0[nd : 2 * nd] = np.asarray(dyn.functions["velocity_transform"](q0)) @ w0  # q' = B w

    def check_finite(start: int, X: np.ndarray) -> None:
        moved = X[: max(0, min(len(X), n - 1 - start)), :nd]  # steps that update q
        finite = np.isfinite(moved).all(axis=1)
        if not finite.all():
            i = start + int(np.argmin(finite))
            raise SolverError(f"closed-form resolution diverged at t = {tf[i]:.3f} s")

    P = step_parameters(q0, weights_inv, winv_all, opts, current if config.current else None)
    X, Y = scan_blocks(fns["block"], x0, U, P, check_deadline, check_finite)
    check_deadline(n - 1)  # once more before the rates of every node (0.2 s for 4e5 steps)
    qs = np.vstack([q0, X[: n - 1, :nd]])  # q at the start of every step
    idx = np.arange(0, n, opts.substeps)
    q_g, qd_g, qdd_g, ee = qs[idx], Y[idx, :nd], Y[idx, nd : 2 * nd], Y[idx, 2 * nd :]
    w, w_dot = (a.full().T for a in fns["node_rates"](q_g.T, qd_g.T, qdd_g.T))
    dt = np.gradient(t)
    q_ddd = np.gradient(qdd_g, axis=0) / dt[:, None]
    return JointTrajectory(
        t=t,
        q=q_g,
        w=np.ascontiguousarray(w),
        w_dot=np.ascontiguousarray(w_dot),
        q_ddd=q_ddd,
        ee=ee,
        ee_ref=U[idx, 0:3],
        solve_time=time.perf_counter() - t0,
        steps=n,
    )


def udmp_weights(
    robot: Robot, dyn: Dynamics, opts: UDMPClosedFormOptions, q0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, ModalAnalysis]:
    """``(W_1^-1, W_2^-1, W_all^-1, modal)`` diagonals for Case I / II, from the weights
    ``opts.weights`` names (:mod:`models.modal`)."""
    modal = modal_analysis(
        robot,
        q0,
        dynamics=dyn,
        vehicle_frequency_hz=opts.vehicle_frequency_hz,
        arm_frequency_hz=opts.arm_frequency_hz,
    )
    h = np.asarray(modal.weights_for(opts.weights))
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


#: Fine-grid points per evaluation of the task's series (a deadline check between them).
_EVAL_CHUNK = 16384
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
    In a current (``ctx.environment.current``) both use the dynamics in it, after the
    check that the healthy actuators can hold station against it at some heading (the
    closed forms do not clip: only a current beyond the limits at every heading is
    refused); ``stats["current"]`` reports the station-keeping load.
    """
    dyn = ctx.dynamics
    # the same authority check as the NLP: faults that leave a direction uncontrollable
    masks = interval_masks(ctx.robot, ctx.faults, ctx.t)
    current = ctx.environment.current_ned
    holding = check_request_authority(dyn, ctx.q0, masks, ctx.t, ctx.robot.actuator_limits, current)
    if holding is not None:
        stats = {**stats, "current": holding.stats()}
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
        ctx.deadline,
        current,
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
        current=current,
        between_blocks=lambda: ctx.deadline.check("computing the feedforward forces"),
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
        task_tolerance=opts.task_tolerance,
        task_window=task_window(ctx, traj.t, ctx.task.position(traj.t[:1]), opts.task_tolerance),
    )

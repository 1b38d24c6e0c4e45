"""The closed forms' former interpreted implementation and the frozen cases: the oracle of
``test_closed_form_reference.py`` (and of ``benchmarks/closed_form.py``, which times the
compiled product against it and writes the frozen file with ``--freeze``).

"before" is the implementation the compiled one replaced: a per-step Python loop around
CasADi calls and numpy SVDs, and a per-interval Python allocation. Inside
:func:`before`, ``planner.plan`` runs it instead of the product.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from typing import Any
from unittest import mock

import casadi as ca
import numpy as np

import models
import planner
import planner.methods.pseudoinverse as _pi_module
import planner.methods.udmp_closed_form as _udmp_module
from models.errors import SolverError
from planner.methods.base import MethodResult
from problems.allocation.closed_form import (
    allocate_closed_form,
    saturation_gradient,
    saturation_weights,
    weighted_pseudoinverse,
)

FAULTS = [(0, 6.0), (4, 6.0)]
RAMPED_SQUARE = {"name": "square", "params": {"ramp": True}}


# ----------------------------------------------------------------------------- before
class _LegacyDragGradient:
    """``grad p`` of ``p = D(q, w)^T W_D D(q, w)`` with ``w = B(q)^-1 q_dot`` (eq. 41)."""

    def __init__(self, dyn: models.Dynamics, scale: float) -> None:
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


def _legacy_resolve(ctx, bands, weights_inv, reference, opts, winv_all, drag, deadline):
    """The interpreted multi-level resolution (one Python iteration per step)."""
    fns, nd, t, q0, w0 = ctx.dynamics.functions, ctx.robot.n_dof, ctx.t, ctx.q0, ctx.w0
    N = len(t) - 1
    sub = opts.substeps
    tf = np.concatenate(
        [np.linspace(t[k], t[k + 1], sub, endpoint=False) for k in range(N)] + [t[-1:]]
    )
    x_ref = reference.position(tf)
    v_ref = reference.velocity(tf)
    band_acc = [b.acceleration(tf) for b in bands]
    B0 = np.asarray(fns["velocity_transform"](q0))
    qd_bands = [np.zeros(nd) for _ in bands]
    qd_bands[0] = B0 @ w0  # q' = B w
    q = np.array(q0, dtype=float)
    eye = np.eye(nd)
    posture = (np.arange(nd) >= 6).astype(float)
    qs, qds, qdds = (np.zeros((len(tf), nd)) for _ in range(3))
    for i in range(len(tf)):
        if i % 64 == 0:
            deadline.check(f"in the closed-form resolution at t = {tf[i]:.3f} s")
        J = np.asarray(fns["ee_jacobian"](q))
        qd = sum(qd_bands)
        Jdot = np.asarray(fns["ee_jacobian_dot"](q, qd))
        x = np.asarray(fns["ee_position"](q)).ravel()
        residual = opts.kp * (x_ref[i] - x) + opts.kd * (v_ref[i] - J @ qd)
        grad = drag(q, qd) if drag is not None and opts.drag_gain > 0 else None
        qdd_bands = [np.zeros(nd) for _ in bands]
        for b in range(len(bands) - 1, -1, -1):
            Jp = weighted_pseudoinverse(J, weights_inv[b], damping=opts.damping)
            demand = band_acc[b][i] - Jdot @ qd_bands[b]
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
        qs[i], qds[i], qdds[i] = q, qd, sum(qdd_bands)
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
    Bs = [np.asarray(fns["velocity_transform"](qk)) for qk in q_g]
    w = np.array([np.linalg.solve(B, qdk) for B, qdk in zip(Bs, qd_g)])
    Bdw = np.asarray(fns["qddot"](q_g.T, w.T, np.zeros_like(w).T)).T
    w_dot = np.array([np.linalg.solve(B, r) for B, r in zip(Bs, qdd_g - Bdw)])
    return q_g, w, w_dot, len(tf)


def _legacy_feedforward(robot, dyn, t, q, w, w_dot, faults, saturation):
    """Inverse dynamics, then eq. (29) with eqs. (33)-(35), one Python call per interval."""
    N = len(t) - 1
    tau = dyn.inverse_dynamics(q[:N], w[:N], w_dot[:N])
    masks = np.ones((N, robot.n_actuators))
    for idx, tf in robot.normalize_faults(faults):
        masks[t[1:] > tf, idx] = 0.0
    E, limits = robot.allocation_matrix, robot.actuator_limits
    span = limits[:, 1] - limits[:, 0]
    F = np.zeros((N, robot.n_actuators))
    unmet = np.zeros_like(tau)
    prev_grad = None
    hbar = np.ones(robot.n_actuators)
    for k in range(N):
        F[k], unmet[k] = allocate_closed_form(E, tau[k], masks[k], hbar)
        if saturation:
            Fc = np.clip(F[k], limits[:, 0] + 0.005 * span, limits[:, 1] - 0.005 * span)
            hbar = saturation_weights(Fc, limits, previous_grad=prev_grad)
            prev_grad = saturation_gradient(Fc, limits)
    return F, float(np.abs(unmet).max()) if N else 0.0


def _legacy_closed_form_result(ctx, opts, bands, weights_inv, winv_all, reference, stats):
    """The interpreted tail shared by both closed-form methods (same signature)."""
    t0 = time.perf_counter()
    drag = _LegacyDragGradient(ctx.dynamics, opts.drag_scale) if opts.drag_gain > 0 else None
    q, w, w_dot, steps = _legacy_resolve(
        ctx, bands, weights_inv, reference, opts, winv_all, drag, ctx.deadline
    )
    resolve_time = time.perf_counter() - t0
    ctx.deadline.check("after the closed-form resolution")
    F, unmet_max = _legacy_feedforward(
        ctx.robot, ctx.dynamics, ctx.t, q, w, w_dot, ctx.faults, opts.saturation_weights
    )
    return MethodResult(
        t=ctx.t,
        q=q,
        w=w,
        w_dot=w_dot,
        F=F,
        options=opts.model_dump(),
        stats={
            "status": "ok",
            "resolve_time": resolve_time,
            "integration_steps": steps,
            "allocation_unmet_max": unmet_max,
            **stats,
        },
        reference=reference if reference is not ctx.task else None,
    )


@contextlib.contextmanager
def before() -> Iterator[None]:
    """``planner.plan`` runs the interpreted implementation inside this block."""
    with (
        mock.patch.object(_pi_module, "closed_form_result", _legacy_closed_form_result),
        mock.patch.object(_udmp_module, "closed_form_result", _legacy_closed_form_result),
    ):
        yield


# ----------------------------------------------------------------------------- cases
_CIRCLE_LIMITS = {f"T{i}": [-50.0, 50.0] for i in (1, 2, 3, 4)} | {
    f"T{i}": [-150.0, 150.0] for i in (5, 6, 7, 8)
}
_UNIFIED_LIMITS = (
    {f"T{i}": [-400.0, 400.0] for i in (1, 2, 3, 4)}
    | {f"T{i}": [-200.0, 200.0] for i in (5, 6, 7, 8)}
    | {"J1": [-200.0, 200.0], "J2": [-100.0, 100.0], "J3": [-50.0, 50.0]}
)
_ODIN_FAULTS = [["T6", 260.0], ["T2", 300.0]]
_START = {"q": [0.1, -0.2, 0.3, 0.05, -0.04, 0.3, 0.2, -0.3, 0.4], "w": [0.1, 0.0, -0.05] + [0] * 6}

#: The frozen cases: the scenarios' tasks, both methods, faults on and off, and the
#: options that change the compiled configuration (bands, drag, damping) or its inputs.
CASES: list[dict[str, Any]] = [
    {"id": "square-pi", "task": "square", "method": "pseudoinverse", "faults": FAULTS},
    {"id": "square-udmp", "task": "square", "method": "udmp-closed-form", "faults": FAULTS},
    {"id": "ramp-pi", "task": RAMPED_SQUARE, "method": "pseudoinverse", "faults": FAULTS},
    {"id": "ramp-udmp", "task": RAMPED_SQUARE, "method": "udmp-closed-form", "faults": FAULTS},
    {"id": "ramp-udmp-case2", "task": RAMPED_SQUARE, "method": "udmp-closed-form",
     "options": {"case": 2}},
    {"id": "ramp-udmp-unified", "task": RAMPED_SQUARE, "method": "udmp-closed-form",
     "faults": FAULTS, "actuator_limits": _UNIFIED_LIMITS},
    {"id": "ramp-udmp-free-roll-no-route", "task": RAMPED_SQUARE, "method": "udmp-closed-form",
     "options": {"lock_roll_pitch": False, "route_residual": False}},
    {"id": "square-udmp-nodrag-sub2", "task": "square", "method": "udmp-closed-form",
     "faults": FAULTS, "options": {"drag_gain": 0.0, "substeps": 2, "saturation_weights": False}},
    {"id": "square-pi-undamped", "task": "square", "method": "pseudoinverse",
     "options": {"damping": 0.0}},
    {"id": "ramp-udmp-undamped", "task": RAMPED_SQUARE, "method": "udmp-closed-form",
     "options": {"damping": 0.0, "drag_gain": 0.5}},
    {"id": "line-pi", "task": "line", "method": "pseudoinverse"},
    {"id": "line-pi-drag", "task": "line", "method": "pseudoinverse",
     "options": {"drag_gain": 10.0, "drag_scale": 500.0}, "faults": [["T2", 6.01]]},
    {"id": "line-udmp-start", "task": "line", "method": "udmp-closed-form",
     "start_state": _START, "options": {"kp": 16.0, "kd": 8.0, "k_null": 1.0}},
    {"id": "circle-odin-pi", "robot": "odin", "task": {"name": "circle", "params": {"ramp": True}},
     "method": "pseudoinverse", "faults": [["T5", 7.0], ["T1", 12.0]],
     "actuator_limits": _CIRCLE_LIMITS, "options": {"saturation_weights": False}},
    {"id": "circle-odin-udmp", "robot": "odin",
     "task": {"name": "circle", "params": {"ramp": True}}, "method": "udmp-closed-form",
     "faults": [["T5", 7.0], ["T1", 12.0]], "actuator_limits": _CIRCLE_LIMITS},
    {"id": "odin-pi", "robot": "odin", "task": "odin-depth-sway-surge",
     "method": "pseudoinverse", "faults": _ODIN_FAULTS},
    {"id": "odin-udmp", "robot": "odin", "task": "odin-depth-sway-surge",
     "method": "udmp-closed-form", "faults": _ODIN_FAULTS},
]  # fmt: skip

#: Node stride of the stored rows (every 5th node and the last).
STRIDE = 5


#: Options every case runs with, per method: the defaults when the reference was frozen
#: (issue 13 changed both; tests/test_closed_form_reference.py applies the same).
LEGACY_OPTIONS = {
    "pseudoinverse": {"timing": "waypoints"},
    "udmp-closed-form": {"weights": "damping-ratio", "k_posture": 1.0},
}


def plan_case(case: dict[str, Any], dynamics: dict[str, Any]) -> planner.Plan:
    """``planner.plan`` of one case (``dynamics``: prebuilt per robot name), with the
    :data:`LEGACY_OPTIONS` of its method."""
    name = case.get("robot", "paper-uvms")
    if name not in dynamics:
        dynamics[name] = models.Dynamics(models.load_robot(name))
    dyn = dynamics[name]
    kwargs = {
        k: case[k] for k in ("method", "options", "start_state", "actuator_limits") if k in case
    }
    kwargs["options"] = {**LEGACY_OPTIONS[case["method"]], **case.get("options", {})}
    faults = [tuple(f) for f in case.get("faults", ())]
    return planner.plan(dyn.robot, case["task"], faults=faults, dynamics=dyn, **kwargs)


def rows(n_nodes: int) -> np.ndarray:
    """The stored node indices of a grid of ``n_nodes``."""
    return np.unique(np.r_[np.arange(0, n_nodes, STRIDE), n_nodes - 1])


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def _differences(a: planner.Plan, b: planner.Plan) -> dict[str, float]:
    """Largest difference per array, relative to the peak of ``b`` (at least 1)."""
    return {k: _relative(getattr(a, k), getattr(b, k)) for k in ("q", "w", "w_dot", "F")}

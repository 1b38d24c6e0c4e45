"""A request as numbers for the built NLP: variable bounds, row bounds, parameters.

* variables: the start state fixed, joint and roll/pitch limits at every node (and
  midpoint), actuator bounds masked by the faults (a failed actuator is fixed at 0),
  optionally the first thrust fixed at ``F_prev`` and the end at rest;
* rows: the end-effector band ``ee_ref +- ee_tolerance`` (free at node 0, where ``q0``
  fixes it), the thrust-rate window ``+- rate h`` (inactive at fault transitions), every
  other row an equality;
* parameters: ``h`` and the objective coefficients of :class:`NLPWeights`, normalised as
  documented in :mod:`problems.trajectory.transcription`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from problems.trajectory.inputs import Request, as_array
from problems.trajectory.options import NLPSettings, NLPWeights

if TYPE_CHECKING:
    from problems.trajectory.built import BuiltNLP

__all__ = ["Bounds", "make_bounds"]


@dataclass(frozen=True)
class Bounds:
    """Bounds and parameters of one solve.

    ``node_masks`` (N+1, p) health at the nodes (a node touching a failed interval is 0);
    ``F_lo, F_hi`` (N+1, p) node force bounds [N, N m]; ``lbx, ubx`` (n_z,), ``lbg, ubg``
    (n_g,) in the scaled variables and rows; ``P`` (n_p,) the parameter vector.
    """

    node_masks: np.ndarray
    F_lo: np.ndarray
    F_hi: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    P: np.ndarray


def make_bounds(core: BuiltNLP, req: Request, st: NLPSettings, F_prev: Any) -> Bounds:
    """The bounds and parameters of ``req`` (``F_prev``: (p,) forces at ``t[0]`` or
    ``None``)."""
    N, p = core.layout.N, core.robot.n_actuators
    node_masks = np.ones((N + 1, p))
    node_masks[:-1] *= req.masks
    node_masks[1:] *= req.masks
    F_lo = req.limits[:, 0][None, :] * node_masks
    F_hi = req.limits[:, 1][None, :] * node_masks
    lbx, ubx = _variable_bounds(core, req, F_lo, F_hi, st, F_prev)
    lbg, ubg = _row_bounds(core, req, st, node_masks)
    P = _parameters(core, req.h, req.limits, st.weights)
    return Bounds(node_masks, F_lo, F_hi, lbx, ubx, lbg, ubg, P)


def _variable_bounds(
    core: BuiltNLP, req: Request, F_lo: np.ndarray, F_hi: np.ndarray, st: NLPSettings, F_prev
) -> tuple[np.ndarray, np.ndarray]:
    lay, robot = core.layout, core.robot
    lbx = np.full(lay.n_z, -np.inf)
    ubx = np.full(lay.n_z, np.inf)
    jl = np.asarray(robot.joint_limits)
    qs = [lay.node_index("q")] + ([lay.mid_index("q")] if lay.midpoints else [])
    for Q in qs:
        lbx[Q[:, 3:5]], ubx[Q[:, 3:5]] = -st.roll_pitch_limit, st.roll_pitch_limit
        lbx[Q[:, 6:]], ubx[Q[:, 6:]] = jl[:, 0], jl[:, 1]
    Fi = lay.node_index("f")
    lbx[Fi] = F_lo / core.F_scale
    ubx[Fi] = F_hi / core.F_scale
    Q, W, A = lay.node_index("q"), lay.node_index("w"), lay.node_index("a")
    lbx[Q[0]] = ubx[Q[0]] = req.q0
    lbx[W[0]] = ubx[W[0]] = req.w0
    if F_prev is not None:
        Fp = as_array(F_prev, (robot.n_actuators,), "F_prev")
        f0 = np.clip(Fp, F_lo[0], F_hi[0]) / core.F_scale
        lbx[Fi[0]] = ubx[Fi[0]] = f0
    if st.terminal_rest:
        lbx[W[-1]] = ubx[W[-1]] = 0.0
        lbx[A[-1]] = ubx[A[-1]] = 0.0
    return lbx, ubx


def _row_bounds(
    core: BuiltNLP, req: Request, st: NLPSettings, node_masks: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    lay = core.layout
    lbg = np.zeros(lay.n_g)
    ubg = np.zeros(lay.n_g)
    EE = lay.node_rows("ee")
    lbg[EE] = req.ee_ref - st.ee_tolerance
    ubg[EE] = req.ee_ref + st.ee_tolerance
    lbg[EE[0]], ubg[EE[0]] = -np.inf, np.inf  # q0 is fixed (checked beforehand)
    if lay.rate_rows:
        R = lay.interval_rows("rate")
        bound = np.broadcast_to(req.rates * req.h / core.F_scale, R.shape).copy()
        bound[node_masks[1:] != node_masks[:-1]] = np.inf  # fault transitions
        lbg[R], ubg[R] = -bound, bound
    return lbg, ubg


def _parameters(core: BuiltNLP, h: float, lim: np.ndarray, wt: NLPWeights) -> np.ndarray:
    sl = core.layout.p_slices
    P = np.zeros(core.layout.n_p)
    F_max = np.maximum(np.abs(lim).max(axis=1), 1e-9)
    ratio2 = (core.F_scale / F_max) ** 2
    P[sl["h"]] = h
    P[sl["c_acc"]] = wt.acceleration / core.omega**4
    P[sl["c_jerk"]] = wt.jerk / core.omega[:6] ** 6
    P[sl["c_drag"]] = wt.drag * (core.tau_scale / core.D_ref) ** 2
    P[sl["c_effort"]] = wt.effort * ratio2
    P[sl["c_smooth"]] = wt.smoothness * ratio2  # times (1 s)^2
    P[sl["c_vel"]] = wt.velocity / core.omega**2
    return P

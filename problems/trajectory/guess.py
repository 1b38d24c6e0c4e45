"""Initial guesses for the trajectory NLP, as node arrays ``(q, w, a, F)`` on its grid.

* :func:`ik_guess` -- a crude kinematic start when nothing better is given: weighted
  damped least-squares inverse kinematics along the reference (the vehicle ten times
  dearer than the arm, roll and pitch very dear), velocities and accelerations by finite
  differences, forces by least squares on ``E F = tau`` over the healthy actuators,
  clipped to the bounds.
* :func:`resample_guess` -- any trajectory ``(t, q, w, w_dot, F)`` (a closed-form
  ``Plan``, a previous result on another grid) moved onto the NLP's grid; ``F`` given per
  interval (``N`` rows) becomes node values (mean of the adjacent intervals).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.dynamics import Dynamics
from models.errors import InvalidRequestError
from models.interpolation import interp_columns

__all__ = ["NodeGuess", "ik_guess", "resample_guess"]


@dataclass(frozen=True)
class NodeGuess:
    """Node arrays on the NLP grid: ``q, w, a`` (N+1, n), ``F`` (N+1, p) [SI]."""

    q: np.ndarray
    w: np.ndarray
    a: np.ndarray
    F: np.ndarray


def _velocities(dyn: Dynamics, q: np.ndarray, h: float, w0: np.ndarray) -> np.ndarray:
    qd = np.gradient(q, h, axis=0)
    B = dyn.velocity_transform(q)  # (N+1, n, n)
    w = np.linalg.solve(B, qd[..., None])[..., 0]
    w[0] = w0
    return w


def _forces(dyn: Dynamics, q, w, a, node_masks, F_lo, F_hi, current=None) -> np.ndarray:
    E = np.asarray(dyn.robot.allocation_matrix)
    tau = dyn.inverse_dynamics(q, w, a, current=current)  # (N+1, n)
    F = np.zeros((q.shape[0], E.shape[1]))
    for k in range(q.shape[0]):
        on = node_masks[k] > 0.5
        if on.any():
            F[k, on] = np.linalg.lstsq(E[:, on], tau[k], rcond=None)[0]
    return np.clip(F, F_lo, F_hi)


def ik_guess(
    dyn: Dynamics,
    t: np.ndarray,
    ee_ref: np.ndarray,
    q0: np.ndarray,
    w0: np.ndarray,
    node_masks: np.ndarray,
    F_lo: np.ndarray,
    F_hi: np.ndarray,
    roll_pitch_limit: float,
    current: np.ndarray | None = None,
) -> NodeGuess:
    """Kinematic initial guess along ``ee_ref`` (N+1, 3) from ``q0`` (see module doc).

    ``F_lo, F_hi`` are (N+1, p) node bounds (already masked); the forces are those of the
    dynamics in ``current`` (3,) NED [m/s] when given.
    """
    robot = dyn.robot
    n = robot.n_dof
    h = float(t[1] - t[0])
    cost = np.ones(n)
    cost[:6] = 10.0
    cost[3:5] = 1e4
    W_inv = np.diag(1.0 / cost)
    jl = np.asarray(robot.joint_limits)
    q = np.empty((t.shape[0], n))
    q[0] = q0
    qk = np.array(q0, dtype=float)
    for k in range(1, t.shape[0]):
        for _ in range(3):
            J = dyn.ee_jacobian(qk)
            e = ee_ref[k] - dyn.ee_position(qk)
            dq = W_inv @ J.T @ np.linalg.solve(J @ W_inv @ J.T + 1e-6 * np.eye(3), e)
            qk = qk + dq
            qk[6:] = np.clip(qk[6:], jl[:, 0], jl[:, 1])
            qk[3:5] = np.clip(qk[3:5], -roll_pitch_limit, roll_pitch_limit)
        q[k] = qk
    w = _velocities(dyn, q, h, w0)
    a = np.gradient(w, h, axis=0)
    return NodeGuess(q, w, a, _forces(dyn, q, w, a, node_masks, F_lo, F_hi, current))


def resample_guess(
    t_dst: np.ndarray,
    t: np.ndarray,
    q: np.ndarray,
    w: np.ndarray,
    w_dot: np.ndarray,
    F: np.ndarray,
) -> NodeGuess:
    """Move a trajectory onto the grid ``t_dst`` (linear interpolation in time).

    ``F`` may be given at the nodes (``len(t)`` rows) or per interval (``len(t) - 1``
    rows, piecewise constant; node values are the means of the adjacent intervals).
    """
    t = np.asarray(t, dtype=float).ravel()
    arrays = {"q": q, "w": w, "w_dot": w_dot}
    out = {}
    for name, x in arrays.items():
        x = np.asarray(x, dtype=float)
        if x.ndim != 2 or x.shape[0] != t.shape[0]:
            raise InvalidRequestError(
                f"warm_start.{name}: must have shape ({t.shape[0]}, n), got {x.shape}",
                field=f"warm_start.{name}",
            )
        out[name] = interp_columns(t, x, t_dst)
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[0] not in (t.shape[0], t.shape[0] - 1):
        raise InvalidRequestError(
            f"warm_start.F: must have {t.shape[0] - 1} (intervals) or {t.shape[0]} (nodes) "
            f"rows, got {F.shape}",
            field="warm_start.F",
        )
    if F.shape[0] == t.shape[0] - 1:
        nodes = np.empty((t.shape[0], F.shape[1]))
        nodes[0], nodes[-1] = F[0], F[-1]
        nodes[1:-1] = 0.5 * (F[:-1] + F[1:])
        F = nodes
    return NodeGuess(out["q"], out["w"], out["w_dot"], interp_columns(t, F, t_dst))

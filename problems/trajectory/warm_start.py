"""The initial point of a solve, by what the caller gives as ``warm_start``:

* an :class:`~problems.trajectory.result.NLPResult` of the same NLP (same layout):
  its primal and dual vectors (``"primal-dual"``);
* any trajectory with ``t, q, w, w_dot, F`` (attributes or keys, e.g. a closed-form
  ``Plan``, or a result of another NLP): resampled onto the grid (``"primal"``);
* ``None``: the kinematic guess of :func:`~problems.trajectory.guess.ik_guess`
  (``"none"``).

A primal start's forces are its own (clipped to the bounds) or, with
``settings.guess_thrust = "centre"``, the centre of each actuator's bounds
(:class:`~problems.trajectory.options.NLPSettings`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from models.errors import InvalidRequestError
from problems.trajectory.bounds import Bounds
from problems.trajectory.guess import NodeGuess, ik_guess, resample_guess
from problems.trajectory.inputs import Request
from problems.trajectory.options import NLPSettings
from problems.trajectory.result import NLPResult

if TYPE_CHECKING:
    from problems.trajectory.built import BuiltNLP

__all__ = ["InitialPoint", "initial_point"]

_TRAJECTORY = ("t", "q", "w", "w_dot", "F")


class InitialPoint(NamedTuple):
    """``z`` (n_z,) clipped to the variable bounds; ``lam_x``, ``lam_g`` the duals of a
    primal-dual warm start (else ``None``); ``kind`` as in ``NLPResult.warm_start``."""

    z: np.ndarray
    lam_x: np.ndarray | None
    lam_g: np.ndarray | None
    kind: str


def initial_point(
    core: BuiltNLP, warm: Any, req: Request, bounds: Bounds, st: NLPSettings
) -> InitialPoint:
    """The initial point for ``warm`` (see the module doc).

    Raises
    ------
    InvalidRequestError
        ``warm`` is neither ``None``, a result of this NLP, nor a full trajectory.
    """
    lay = core.layout
    same_nlp = isinstance(warm, NLPResult) and warm.layout_key == core.layout_key
    if same_nlp and warm.z.shape == (lay.n_z,):
        z = np.clip(np.array(warm.z), bounds.lbx, bounds.ubx)
        return InitialPoint(z, np.array(warm.lam_x), np.array(warm.lam_g), "primal-dual")
    if warm is None:
        guess = ik_guess(
            core.dyn,
            req.t,
            req.ee_ref,
            req.q0,
            req.w0,
            bounds.node_masks,
            bounds.F_lo,
            bounds.F_hi,
            st.roll_pitch_limit,
            req.current if np.any(req.current) else None,
        )
        kind = "none"
    else:
        src = _trajectory(warm)
        missing = [k for k in _TRAJECTORY if src.get(k) is None]
        if missing:
            raise InvalidRequestError(
                f"warm_start: needs t, q, w, w_dot and F; missing {missing}", field="warm_start"
            )
        guess = resample_guess(req.t, src["t"], src["q"], src["w"], src["w_dot"], src["F"])
        guess = _same_turn(guess, float(req.q0[5]))
        kind = "primal"
    if st.guess_thrust == "centre":
        guess = NodeGuess(guess.q, guess.w, guess.a, 0.5 * (bounds.F_lo + bounds.F_hi))
    z = _pack(core, guess, bounds.F_scale, req.ee_ref)
    return InitialPoint(np.clip(z, bounds.lbx, bounds.ubx), None, None, kind)


def _same_turn(guess: NodeGuess, yaw0: float) -> NodeGuess:
    """The guess with its yaw moved by the multiple of ``2 pi`` that puts its first node
    nearest the start yaw ``yaw0`` [rad] (a measured yaw read in ``(-pi, pi]`` against a
    plan that turned past ``pi``: the same heading, not a turn of ``2 pi`` to clip)."""
    turns = round((yaw0 - float(guess.q[0, 5])) / (2.0 * np.pi))
    if turns == 0:
        return guess
    q = np.array(guess.q)
    q[:, 5] += 2.0 * np.pi * turns
    return NodeGuess(q, guess.w, guess.a, guess.F)


def _trajectory(warm: Any) -> Mapping[str, Any]:
    """``t, q, w, w_dot, F`` of a result (node thrust), a mapping or an object."""
    if isinstance(warm, NLPResult):
        return {"t": warm.t, "q": warm.q, "w": warm.w, "w_dot": warm.w_dot, "F": warm.F_nodes}
    if isinstance(warm, Mapping):
        return warm
    return {k: getattr(warm, k, None) for k in _TRAJECTORY}


def _pack(core: BuiltNLP, g: NodeGuess, F_scale: np.ndarray, ee_ref: np.ndarray) -> np.ndarray:
    """The decision vector ``z`` of node arrays (midpoints: means of their nodes)."""
    lay = core.layout
    z = np.zeros(lay.n_z)
    z[lay.node_index("q")] = g.q
    z[lay.node_index("w")] = g.w
    z[lay.node_index("a")] = g.a
    z[lay.node_index("f")] = g.F / F_scale
    z[lay.node_index("r")] = ee_ref
    if lay.midpoints:
        z[lay.mid_index("q")] = 0.5 * (g.q[:-1] + g.q[1:])
        z[lay.mid_index("w")] = 0.5 * (g.w[:-1] + g.w[1:])
        z[lay.mid_index("a")] = 0.5 * (g.a[:-1] + g.a[1:])
    return z

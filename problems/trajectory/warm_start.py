"""The initial point of a solve, by what the caller gives as ``warm_start``:

* an :class:`~problems.trajectory.result.NLPResult` of the same NLP (same layout):
  its primal and dual vectors (``"primal-dual"``);
* any trajectory with ``t, q, w, w_dot, F`` (attributes or keys, e.g. a closed-form
  ``Plan``, or a result of another NLP): resampled onto the grid (``"primal"``);
* ``None``: the kinematic guess of :func:`~problems.trajectory.guess.ik_guess`
  (``"none"``);
* a :class:`ShiftedStart`: a trajectory as the primal start and the multipliers of a
  result of another grid (a re-plan's previous solution) moved onto this one in time
  (``"shifted-primal-dual"``, :func:`shift_duals`).

A primal start's forces are its own (clipped to the bounds) or, with
``settings.guess_thrust = "centre"``, the centre of each actuator's bounds
(:class:`~problems.trajectory.options.NLPSettings`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from models.errors import InvalidRequestError
from models.interpolation import interp_columns
from problems.trajectory.bounds import Bounds
from problems.trajectory.guess import NodeGuess, ik_guess, resample_guess
from problems.trajectory.inputs import Request
from problems.trajectory.layout import NLPLayout
from problems.trajectory.options import NLPSettings
from problems.trajectory.result import NLPResult

if TYPE_CHECKING:
    from problems.trajectory.built import BuiltNLP

__all__ = ["InitialPoint", "ShiftedStart", "initial_point", "shift_duals"]

_TRAJECTORY = ("t", "q", "w", "w_dot", "F")


class InitialPoint(NamedTuple):
    """``z`` (n_z,) clipped to the variable bounds; ``lam_x``, ``lam_g`` the duals of a
    primal-dual warm start (else ``None``); ``kind`` as in ``NLPResult.warm_start``."""

    z: np.ndarray
    lam_x: np.ndarray | None
    lam_g: np.ndarray | None
    kind: str


@dataclass(frozen=True)
class ShiftedStart:
    """A primal start with shifted multipliers.

    Attributes
    ----------
    trajectory
        ``t, q, w, w_dot, F`` (a mapping or an object) resampled as the primal start.
    previous
        An :class:`~problems.trajectory.result.NLPResult` whose multipliers are moved onto
        the new grid (:func:`shift_duals`).
    layout
        The :class:`~problems.trajectory.layout.NLPLayout` of ``previous``.
    """

    trajectory: Any
    previous: NLPResult
    layout: NLPLayout


def shift_duals(
    old: NLPLayout, previous: NLPResult, new: NLPLayout, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """``(lam_x, lam_g)`` of ``previous`` (grid ``previous.t``, layout ``old``) on the grid
    ``t`` (layout ``new``): every node row and node variable's multiplier linearly
    interpolated in time at the new nodes and scaled by the ratio of the steps (they are
    quadrature-weighted: ``∝ h``), every interval row's at the new intervals' midpoints
    (the defect multipliers, the costates, unscaled). The same stage layout is assumed
    (robot and build options); outside the old grid the end values are held."""
    t_old = np.asarray(previous.t, dtype=float)
    t = np.asarray(t, dtype=float)
    ratio = float(t[1] - t[0]) / float(t_old[1] - t_old[0])
    mid_old, mid = 0.5 * (t_old[:-1] + t_old[1:]), 0.5 * (t[:-1] + t[1:])

    def moved(values: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
        return interp_columns(src, values, dst)

    lam_x, lam_g = np.zeros(new.n_z), np.zeros(new.n_g)
    for name in ("q", "w", "a", "f"):
        vals = previous.lam_x[old.node_index(name)]
        lam_x[new.node_index(name)] = ratio * moved(vals, t_old, t)
    for name in ("id", "ee", "clear"):
        if name == "clear" and not new.n_clear:
            continue
        vals = previous.lam_g[old.node_rows(name)]
        lam_g[new.node_rows(name)] = ratio * moved(vals, t_old, t)
    for name in ("defect_q", "defect_w") + (("rate",) if new.rate_rows else ()):
        vals = previous.lam_g[old.interval_rows(name)]
        lam_g[new.interval_rows(name)] = (1.0 if name != "rate" else ratio) * moved(
            vals, mid_old, mid
        )
    return lam_x, lam_g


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
    if isinstance(warm, ShiftedStart):
        primal = initial_point(core, warm.trajectory, req, bounds, st)
        lam_x, lam_g = shift_duals(warm.layout, warm.previous, lay, req.t)
        return InitialPoint(primal.z, lam_x, lam_g, "shifted-primal-dual")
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

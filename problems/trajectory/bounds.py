"""A request as numbers for the built NLP: variable bounds, row bounds, parameters.

* variables: the start state fixed, joint and roll/pitch limits and the heading band
  ``yaw_0 +- heading_band`` (``yaw_0`` the start yaw, or the equivalent of
  ``heading_center`` nearest it: yaw is an angle, a start yaw read as ``3.1 - 2 pi`` is
  inside a band around 3.1) at every node (and midpoint); a start outside the band
  (a re-plan of a vehicle that turned) eases its side to ``excess - d(t - t_0)`` beyond
  the band, ``d`` the angle turned from rest at ``ESCAPE_YAW_ACCELERATION`` up to
  ``ESCAPE_YAW_RATE`` (:class:`HeadingBand`), actuator bounds masked by the
  faults (a failed actuator is fixed at 0) and shrunk by the thrust reserve (healthy ones
  within ``(1 - thrust_reserve)`` of their limits), the end-effector reference ``r_k``
  fixed at ``ee_ref[k]``, optionally the first thrust fixed at ``F_prev`` and the end at
  rest;
* rows: the end-effector offset inside the polytope inscribed in the ball of radius
  ``ee_tolerance[k]`` (free at node 0, where ``q0`` fixes it), the clearances ``>= 0``
  (a start inside a clearance, ``c_0 < 0``, eases that row to ``>= min(0, c_0 +
  d(t_k - t_0))``, ``d`` the distance covered from rest at ``ESCAPE_ACCELERATION`` up to
  ``ESCAPE_SPEED``: the plan moves out instead of being infeasible),
  the thrust-rate window ``+- rate h`` (inactive at fault transitions), every other row
  an equality;
* parameters: ``h``, the objective coefficients of :class:`NLPWeights` (normalised as
  documented in :mod:`problems.trajectory.transcription`), the force and row scalings of
  the request's limits, the environment vector and (builds with a current) the current.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from models.spatial import wrap_angle
from problems.trajectory.inputs import Request, as_array
from problems.trajectory.options import NLPSettings, NLPWeights
from problems.trajectory.transcription import EE_RHO, scales

if TYPE_CHECKING:
    from problems.trajectory.built import BuiltNLP

__all__ = [
    "ESCAPE_ACCELERATION",
    "ESCAPE_SPEED",
    "ESCAPE_YAW_ACCELERATION",
    "ESCAPE_YAW_RATE",
    "Bounds",
    "HeadingBand",
    "escape_distance",
    "heading_band",
    "make_bounds",
    "start_heading_band",
]

#: How fast a plan that starts inside a clearance must regain it (module doc): from rest
#: at 0.05 m/s^2 up to 0.1 m/s, so a start 2 cm inside has it back after 0.9 s.
ESCAPE_ACCELERATION = 0.05
ESCAPE_SPEED = 0.1
#: How fast a plan that starts outside its heading band must turn back into it: from rest
#: at 0.05 rad/s^2 up to 0.1 rad/s (3 deg/s^2, 6 deg/s), so a start 0.5 rad outside is back
#: inside after 6 s.
ESCAPE_YAW_ACCELERATION = 0.05
ESCAPE_YAW_RATE = 0.1


def escape_distance(
    tau: np.ndarray, acceleration: float = ESCAPE_ACCELERATION, speed: float = ESCAPE_SPEED
) -> np.ndarray:
    """Distance [m] (or angle [rad]) covered ``tau`` [s] after rest at ``acceleration``,
    capped at ``speed``: ``a tau^2 / 2`` up to ``tau = v / a``, then ``v tau - v^2 / 2a``."""
    a, v = acceleration, speed
    tau = np.asarray(tau, dtype=float)
    return np.where(tau < v / a, 0.5 * a * tau**2, v * tau - 0.5 * v * v / a)


@dataclass(frozen=True)
class HeadingBand:
    """The heading band of one solve [rad].

    ``center`` is the equivalent (modulo ``2 pi``) of the requested centre nearest the
    start yaw, ``band`` the half-width, ``start_offset = yaw_start - center`` (in
    ``[-pi, pi]``), ``outward_rate`` [rad/s] the start's yaw rate away from the centre
    (0 when it turns towards it) and ``excess`` how far beyond the band the yaw gets at
    most: ``|start_offset| + outward_rate^2 / 2a - band`` (stopping the outward turn at
    ``a =`` :data:`ESCAPE_YAW_ACCELERATION` first) when positive, else 0.
    """

    center: float
    band: float
    start_offset: float
    excess: float
    outward_rate: float = 0.0

    @property
    def stop_time(self) -> float:
        """Time [s] to stop the outward turn at :data:`ESCAPE_YAW_ACCELERATION`."""
        return self.outward_rate / ESCAPE_YAW_ACCELERATION

    def limits(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Yaw bounds (lower, upper) [rad] ``tau`` [s] after the start: the band, with the
        start's side eased by ``max(0, excess - d(tau - stop_time))`` (``d``:
        :func:`escape_distance` at :data:`ESCAPE_YAW_ACCELERATION`,
        :data:`ESCAPE_YAW_RATE`, 0 before ``stop_time``)."""
        tau = np.asarray(tau, dtype=float)
        ease = np.zeros_like(tau)
        if self.excess > 0.0:
            back = np.maximum(tau - self.stop_time, 0.0)
            turned = escape_distance(back, ESCAPE_YAW_ACCELERATION, ESCAPE_YAW_RATE)
            ease = np.maximum(self.excess - turned, 0.0)
        lo = np.full_like(tau, self.center - self.band)
        hi = np.full_like(tau, self.center + self.band)
        if self.start_offset < 0.0:
            lo -= ease
        elif self.start_offset > 0.0:
            hi += ease
        return lo, hi

    def back_after(self) -> float:
        """Time [s] after which the eased side is the band again (0 from inside)."""
        a, v, e = ESCAPE_YAW_ACCELERATION, ESCAPE_YAW_RATE, self.excess
        if e <= 0.0:
            return 0.0
        back = float(np.sqrt(2.0 * e / a)) if e <= 0.5 * v * v / a else e / v + 0.5 * v / a
        return self.stop_time + back


def heading_band(
    yaw_start: float, heading_center: float | None, band: float, yaw_rate: float = 0.0
) -> HeadingBand:
    """The :class:`HeadingBand` around ``heading_center`` [rad] (None: the start yaw) for
    a start at ``yaw_start`` [rad] turning at ``yaw_rate`` [rad/s]."""
    if heading_center is None:
        return HeadingBand(float(yaw_start), float(band), 0.0, 0.0)
    offset = float(wrap_angle(yaw_start - heading_center))
    center = float(yaw_start) - offset
    outward = max(float(np.sign(offset)) * float(yaw_rate), 0.0)
    reach = abs(offset) + outward * outward / (2.0 * ESCAPE_YAW_ACCELERATION)
    return HeadingBand(center, float(band), offset, max(reach - band, 0.0), outward)


def start_heading_band(
    dyn: Any, q0: np.ndarray, w0: np.ndarray, heading_center: float | None, band: float
) -> HeadingBand:
    """The :class:`HeadingBand` of a start state ``(q0, w0)``: its yaw, and its yaw rate
    ``(B(q0) w0)_yaw`` [rad/s] (``dyn`` a :class:`models.Dynamics`)."""
    yaw_rate = float(np.asarray(dyn.qdot(q0, w0)).ravel()[5])
    return heading_band(float(q0[5]), heading_center, band, yaw_rate)


@dataclass(frozen=True)
class Bounds:
    """Bounds and parameters of one solve.

    ``node_masks`` (N+1, p) health at the nodes (a node touching a failed interval is 0);
    ``F_lo, F_hi`` (N+1, p) node force bounds [N, N m] (with the reserve); ``lbx, ubx``
    (n_z,), ``lbg, ubg`` (n_g,) in the scaled variables and rows; ``P`` (n_p,) the
    parameter vector; ``F_scale`` (p,), ``tau_scale`` (n,) [N, N m] the scalings of this
    request (``f = F / F_scale``, dynamics rows divided by ``tau_scale``).
    """

    node_masks: np.ndarray
    F_lo: np.ndarray
    F_hi: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    P: np.ndarray
    F_scale: np.ndarray
    tau_scale: np.ndarray


def make_bounds(
    core: BuiltNLP, req: Request, st: NLPSettings, F_prev: Any, scale_limits: np.ndarray
) -> Bounds:
    """The bounds and parameters of ``req`` (``F_prev``: (p,) forces at ``t[0]`` or
    ``None``; ``scale_limits``: (p, 2) the limits the force and row scalings come from,
    the robot file's, so that a request's limits change bounds only)."""
    N, p = core.layout.N, core.robot.n_actuators
    node_masks = np.ones((N + 1, p))
    node_masks[:-1] *= req.masks
    node_masks[1:] *= req.masks
    keep = 1.0 - st.thrust_reserve
    F_lo = keep * req.limits[:, 0][None, :] * node_masks
    F_hi = keep * req.limits[:, 1][None, :] * node_masks
    F_scale, tau_scale = scales(core.robot.allocation_matrix, scale_limits)
    lbx, ubx = _variable_bounds(core, req, F_lo, F_hi, st, F_prev, F_scale)
    lbg, ubg = _row_bounds(core, req, node_masks, F_scale)
    P = _parameters(core, req, st.weights, F_scale, tau_scale)
    return Bounds(node_masks, F_lo, F_hi, lbx, ubx, lbg, ubg, P, F_scale, tau_scale)


def _variable_bounds(
    core: BuiltNLP,
    req: Request,
    F_lo: np.ndarray,
    F_hi: np.ndarray,
    st: NLPSettings,
    F_prev: Any,
    F_scale: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    lay, robot = core.layout, core.robot
    lbx = np.full(lay.n_z, -np.inf)
    ubx = np.full(lay.n_z, np.inf)
    jl = np.asarray(robot.joint_limits)
    qs = [(lay.node_index("q"), req.t)]
    if lay.midpoints:
        qs.append((lay.mid_index("q"), 0.5 * (req.t[:-1] + req.t[1:])))
    heading = start_heading_band(core.dyn, req.q0, req.w0, st.heading_center, st.heading_band)
    for Q, t in qs:
        lbx[Q[:, 3:5]], ubx[Q[:, 3:5]] = -st.roll_pitch_limit, st.roll_pitch_limit
        lbx[Q[:, 5]], ubx[Q[:, 5]] = heading.limits(t - req.t[0])
        lbx[Q[:, 6:]], ubx[Q[:, 6:]] = jl[:, 0], jl[:, 1]
    Fi = lay.node_index("f")
    lbx[Fi] = F_lo / F_scale
    ubx[Fi] = F_hi / F_scale
    Ri = lay.node_index("r")
    lbx[Ri] = ubx[Ri] = req.ee_ref
    Q, W, A = lay.node_index("q"), lay.node_index("w"), lay.node_index("a")
    lbx[Q[0]] = ubx[Q[0]] = req.q0
    lbx[W[0]] = ubx[W[0]] = req.w0
    if F_prev is not None:
        Fp = as_array(F_prev, (robot.n_actuators,), "F_prev")
        f0 = np.clip(Fp, F_lo[0], F_hi[0]) / F_scale
        lbx[Fi[0]] = ubx[Fi[0]] = f0
    if st.terminal_rest:
        lbx[W[-1]] = ubx[W[-1]] = 0.0
        lbx[A[-1]] = ubx[A[-1]] = 0.0
    return lbx, ubx


def _row_bounds(
    core: BuiltNLP, req: Request, node_masks: np.ndarray, F_scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    lay = core.layout
    lbg = np.zeros(lay.n_g)
    ubg = np.zeros(lay.n_g)
    # the offset inside the polytope inscribed in the ball of radius tol (free at node 0:
    # q0 is fixed, checked beforehand)
    EE = lay.node_rows("ee")
    d = (req.ee_tolerance / EE_RHO)[:, None]
    lbg[EE], ubg[EE] = -d, d
    lbg[EE[0]], ubg[EE[0]] = -np.inf, np.inf
    if lay.n_clear:
        C = lay.node_rows("clear")
        lbg[C], ubg[C] = 0.0, np.inf
        if core.collision is not None:  # the start fixes node 0's rows: ease those it breaks
            c0 = core.collision.clearance(req.q0, req.env, fine=False)
            inside = c0 < 0.0
            if inside.any():
                ramp = c0[inside][None, :] + escape_distance(req.t - req.t[0])[:, None]
                lbg[C[:, inside]] = np.minimum(ramp, 0.0)
    if lay.rate_rows:
        R = lay.interval_rows("rate")
        bound = np.broadcast_to(req.rates * req.h / F_scale, R.shape).copy()
        bound[node_masks[1:] != node_masks[:-1]] = np.inf  # fault transitions
        lbg[R], ubg[R] = -bound, bound
    return lbg, ubg


def _parameters(
    core: BuiltNLP, req: Request, wt: NLPWeights, F_scale: np.ndarray, tau_scale: np.ndarray
) -> np.ndarray:
    sl = core.layout.p_slices
    P = np.zeros(core.layout.n_p)
    F_max = np.maximum(np.abs(req.limits).max(axis=1), 1e-9)
    ratio2 = (F_scale / F_max) ** 2  # effort normalised by the request's limits
    P[sl["h"]] = req.h
    P[sl["c_acc"]] = wt.acceleration / core.omega**4
    P[sl["c_jerk"]] = wt.jerk / core.omega[:6] ** 6
    P[sl["c_drag"]] = wt.drag * (tau_scale / core.D_ref) ** 2
    P[sl["c_effort"]] = wt.effort * ratio2
    P[sl["c_smooth"]] = wt.smoothness * ratio2  # times (1 s)^2
    P[sl["c_vel"]] = wt.velocity / core.omega**2
    P[sl["F_scale"]] = F_scale
    P[sl["inv_tau"]] = 1.0 / tau_scale
    P[sl["env"]] = req.env
    if core.layout.current:
        P[sl["current"]] = req.current
    return P

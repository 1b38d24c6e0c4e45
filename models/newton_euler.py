"""The recursive Newton-Euler pass of a UVMS: generalised forces as CasADi expressions.

One pass over the floating base (O(n)) in the ``[linear; angular]`` spatial ordering
(:mod:`models.spatial`): velocities and accelerations outwards, forces back inwards.
Each body ``i`` (vehicle, links) carries a 6x6 inertia ``I_i = I_RB,i + I_A,i`` about its
frame origin (rigid body plus added mass), and feels

.. math::
    f_i = I_i a_i + v_i \\times^* I_i v_i - f^{rest}_i - f^{drag}_i

(Kirchhoff's equations: for a symmetric ``I_A`` the cross term gives the added-mass
Coriolis forces including the Munk moment). Restoring forces are gravity ``m_i g`` at the
centre of gravity and buoyancy ``-rho V_i g`` at the centre of buoyancy, along NED +z.
Drag: the vehicle has ``-(D_l nu + D_q |nu| nu)``; each link is a cylinder along its x
axis whose normal-velocity quadratic drag ``-1/2 rho C_n 2R |v_n| v_n`` is integrated along
the length with Gauss-Legendre quadrature, plus an axial term on the end area. Because
``|.|`` is not differentiable at 0, it is smoothed to ``sqrt(x^2 + eps^2)`` with
``eps = drag_smoothing`` (1e-3 m/s by default), which keeps the drag dissipative.

Ocean currents: with a current ``v_c`` (NED, m/s) the added-mass inertia and
Coriolis/Munk terms, the vehicle damping and each link's strip drag act on every body's
velocity relative to the water (:mod:`models.currents`); the rigid-body terms keep the
absolute velocity.

The frames are those of :class:`models.kinematics.KinematicChain`; :class:`models.Dynamics`
turns the pass into its Functions (every one of them is this pass with some terms off).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from models.currents import added_mass_current_terms, water_velocity
from models.drag import link_drag, vehicle_drag
from models.kinematics import KinematicChain
from models.robot import Robot, link_added_mass
from models.spatial import (
    cross_force,
    cross_motion,
    force_to_parent,
    motion_to_child,
    spatial_inertia,
)

__all__ = ["NewtonEuler"]


@dataclass(frozen=True)
class _Body:
    """One body's numbers: vehicle or link, about its frame origin, in its frame."""

    inertia: np.ndarray  # (6, 6) about the frame origin, rigid + added
    added: np.ndarray | None  # (6, 6) the added part (None without added mass)
    mass: float
    volume: float
    r_cg: np.ndarray
    r_cb: np.ndarray


class NewtonEuler:
    """The Newton-Euler pass of one robot (see the module docstring).

    Parameters
    ----------
    robot
        The description (inertias, volumes, centres, drag coefficients).
    chain
        Its kinematic chain (the frames of every body).
    added_mass
        Add every body's added-mass inertia to its rigid-body inertia.
    drag_smoothing
        ``eps`` [m/s] of the smooth absolute value ``sqrt(x^2 + eps^2)`` of the quadratic
        drag terms.
    """

    def __init__(
        self, robot: Robot, chain: KinematicChain, added_mass: bool, drag_smoothing: float
    ) -> None:
        self.robot = robot
        self.chain = chain
        self.drag_smoothing = float(drag_smoothing)
        self._bodies = self._make_bodies(bool(added_mass))

    def _make_bodies(self, added_mass: bool) -> list[_Body]:
        r, rho = self.robot, self.robot.water_density
        v = r.vehicle
        I0 = spatial_inertia(v.mass, v.r_cg, v.inertia_cg)
        A0 = np.asarray(v.added_mass, dtype=float) if added_mass else None
        if A0 is not None:
            I0 = I0 + A0
        bodies = [_Body(I0, A0, v.mass, v.volume, np.asarray(v.r_cg), np.asarray(v.r_cb))]
        for j in r.joints:
            lk = j.link
            Ii = spatial_inertia(lk.mass, lk.r_cg, lk.inertia_cg)
            Ai = link_added_mass(lk, rho) if added_mass else None
            if Ai is not None:
                Ii = Ii + Ai
            bodies.append(
                _Body(Ii, Ai, lk.mass, lk.volume, np.asarray(lk.r_cg), np.asarray(lk.r_cb))
            )
        return bodies

    def _restoring_force(self, body: _Body, g_dir: Any) -> Any:
        """Gravity + buoyancy wrench on a body, in its frame; ``g_dir`` = NED z in body axes."""
        g = self.robot.gravity
        Fg = body.mass * g * g_dir
        Fb = -self.robot.water_density * body.volume * g * g_dir
        Mo = ca.cross(ca.DM(body.r_cg), Fg) + ca.cross(ca.DM(body.r_cb), Fb)
        return ca.vertcat(Fg + Fb, Mo)

    def tau(
        self,
        q: Any,
        w: Any,
        a: Any,
        inertia: bool,
        drag: bool,
        restoring: bool,
        current: Any = None,
    ) -> Any:
        """Generalised forces ``tau`` (6+n,) [N, N m] at ``(q, w, w_dot = a)`` (SX) with
        the inertial (rigid body and added mass), drag and restoring terms switched on or
        off; with ``current`` (3,) [m/s, NED] the hydrodynamic terms act on each body's
        velocity relative to the water."""
        n = self.robot.n_joints
        chain = self.chain.frames(q)
        frames, rel = chain.bodies, chain.relative
        ez = ca.DM([0.0, 0.0, 1.0])
        vs, fs = [], []
        v = w[0:6]
        acc = a[0:6]
        for i, body in enumerate(self._bodies):
            if i > 0:
                R_rel, p_rel = rel[i - 1]
                axis = ca.DM(np.asarray(self.robot.joints[i - 1].axis))
                S = ca.vertcat(ca.DM.zeros(3), axis)
                v_par = vs[-1][0]
                a_par = vs[-1][1]
                v = motion_to_child(R_rel, p_rel, v_par) + S * w[5 + i]
                acc = (
                    motion_to_child(R_rel, p_rel, a_par)
                    + S * a[5 + i]
                    + cross_motion(v, S * w[5 + i])
                )
            vs.append((v, acc))
            # the water's velocity in this body's coordinates, and the body's relative to it
            d = None if current is None else water_velocity(frames[i][0], current)
            v_rel = v if d is None else v - d
            f = ca.SX.zeros(6)
            if inertia:
                I6 = ca.DM(body.inertia)
                f = f + ca.mtimes(I6, acc) + cross_force(v, ca.mtimes(I6, v))
                if d is not None and body.added is not None:
                    f = f + added_mass_current_terms(body.added, v, d)
            if restoring:
                g_dir = ca.mtimes(frames[i][0].T, ez)
                f = f - self._restoring_force(body, g_dir)
            if drag:
                eps = self.drag_smoothing
                fd = (
                    vehicle_drag(self.robot.vehicle, v_rel, eps)
                    if i == 0
                    else link_drag(
                        self.robot.joints[i - 1].link, self.robot.water_density, v_rel, eps
                    )
                )
                f = f - fd
            fs.append(f)
        tau_joint = [None] * n
        for i in range(n, 0, -1):
            axis = ca.DM(np.asarray(self.robot.joints[i - 1].axis))
            S = ca.vertcat(ca.DM.zeros(3), axis)
            tau_joint[i - 1] = ca.dot(S, fs[i])
            R_rel, p_rel = rel[i - 1]
            fs[i - 1] = fs[i - 1] + force_to_parent(R_rel, p_rel, fs[i])
        return ca.vertcat(fs[0], *tau_joint) if n else fs[0]

"""UVMS dynamics, written once with CasADi symbols (the one source of truth).

The quasi-Lagrange form of the paper's eqs. (1)-(4):

.. math::
    M(q_m)\\,\\dot w + C(q_m, w)\\,w + D(q_m, w)\\,w + G(q) = \\tau, \\qquad \\dot q = B(q)\\,w

with ``q = [eta_1, Theta, q_m]`` (NED position, ZYX Euler angles, joint angles) and
``w = [nu_1, nu_2, dq_m]`` (body-frame linear/angular velocity, joint rates).

It is computed by a recursive Newton-Euler pass over the floating base (O(n)) in the
``[linear; angular]`` spatial ordering. Each body ``i`` (vehicle, links) carries a 6x6
inertia ``I_i = I_RB,i + I_A,i`` about its frame origin (rigid body plus added mass), and
feels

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

Ocean currents (:mod:`models.currents`): the ``*_in_current`` Functions take the current
``v_c`` (NED, m/s) as their last input. The hydrodynamic terms (added-mass inertia and
Coriolis/Munk terms, vehicle damping, each link's strip drag) then act on every body's
velocity relative to the water, ``v_r,i = v_i - [R_i^T v_c; 0]``, with the
constant-current derivative ``nu_dot_c = [-S(omega) v_c^b; 0]`` in the added-mass inertia;
the rigid-body terms keep the absolute velocity (Fossen's relative-velocity model, written
out in :mod:`models.currents`). ``M`` does not depend on the current. The still-water
Functions are the same source without the current's terms (a zero current gives the same
numbers bit for bit).

Every quantity is a named ``casadi.Function`` in ``Dynamics.functions``; the numpy
methods call them and accept one state ``(6+n,)`` or a batch ``(N, 6+n)``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.currents import added_mass_current_terms, water_velocity
from models.drag import link_drag, vehicle_drag
from models.errors import InvalidRequestError
from models.function_table import FunctionTable
from models.robot import Robot, link_added_mass
from models.spatial import (
    axis_rotation,
    cross_force,
    cross_motion,
    euler_rates_matrix,
    force_to_parent,
    motion_to_child,
    rpy_matrix,
    spatial_inertia,
)

__all__ = [
    "CURRENT_FUNCTIONS",
    "Dynamics",
    "euler_rates_matrix",
    "spatial_inertia",
]


@dataclass(frozen=True)
class _Body:
    inertia: np.ndarray  # (6, 6) about the frame origin, rigid + added
    added: np.ndarray | None  # (6, 6) the added part (None without added mass)
    mass: float
    volume: float
    r_cg: np.ndarray
    r_cb: np.ndarray


#: The Functions that take the current ``v_c`` [m/s, NED] as their last input (built on
#: first use).
CURRENT_FUNCTIONS = (
    "inverse_dynamics_in_current",
    "bias_in_current",
    "coriolis_in_current",
    "drag_vector_in_current",
    "forward_dynamics_in_current",
    "relative_velocity",
)


class Dynamics:
    """The UVMS dynamics of one robot as CasADi Functions and numpy methods.

    Parameters
    ----------
    robot
        The validated description.
    added_mass, drag, restoring
        Switch the hydrodynamic added mass, all drag, and gravity+buoyancy on or off.
    drag_smoothing
        ``eps`` [m/s] of the smooth absolute value ``sqrt(x^2 + eps^2)`` used by the
        quadratic drag terms.

    Notes
    -----
    Symbol table (inside the code -> public name):
    ``M`` -> :meth:`mass_matrix`, ``C w + D w + G`` -> :meth:`bias`, ``D w`` ->
    :meth:`drag_vector`, ``G`` -> :meth:`restoring`, ``B`` -> :meth:`velocity_transform`,
    ``p_ee_ned`` -> :meth:`ee_position`, ``J_ee = d p_ee / dq`` -> :meth:`ee_jacobian`.
    """

    def __init__(
        self,
        robot: Robot,
        added_mass: bool = True,
        drag: bool = True,
        restoring: bool = True,
        drag_smoothing: float = 1e-3,
    ) -> None:
        t0 = time.perf_counter()
        self.robot = robot
        self.with_added_mass = bool(added_mass)
        self.with_drag = bool(drag)
        self.with_restoring = bool(restoring)
        self.drag_smoothing = float(drag_smoothing)
        self.n_dof = robot.n_dof
        self.n_actuators = robot.n_actuators
        self._bodies = self._make_bodies()
        self.functions: FunctionTable = FunctionTable(
            self._build(), CURRENT_FUNCTIONS, self._current_functions
        )
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ construction
    def _make_bodies(self) -> list[_Body]:
        r, rho = self.robot, self.robot.water_density
        v = r.vehicle
        I0 = spatial_inertia(v.mass, v.r_cg, v.inertia_cg)
        A0 = np.asarray(v.added_mass, dtype=float) if self.with_added_mass else None
        if A0 is not None:
            I0 = I0 + A0
        bodies = [_Body(I0, A0, v.mass, v.volume, np.asarray(v.r_cg), np.asarray(v.r_cb))]
        for j in r.joints:
            lk = j.link
            Ii = spatial_inertia(lk.mass, lk.r_cg, lk.inertia_cg)
            Ai = link_added_mass(lk, rho) if self.with_added_mass else None
            if Ai is not None:
                Ii = Ii + Ai
            bodies.append(
                _Body(Ii, Ai, lk.mass, lk.volume, np.asarray(lk.r_cg), np.asarray(lk.r_cb))
            )
        return bodies

    def _restoring_force(self, body: _Body, g_dir):
        """Gravity + buoyancy wrench on a body, in its frame; ``g_dir`` = NED z in body axes."""
        g = self.robot.gravity
        Fg = body.mass * g * g_dir
        Fb = -self.robot.water_density * body.volume * g * g_dir
        Mo = ca.cross(ca.DM(body.r_cg), Fg) + ca.cross(ca.DM(body.r_cb), Fb)
        return ca.vertcat(Fg + Fb, Mo)

    def _kinematics(self, q):
        """Frames of every body: (R_ned_i, p_ned_i) and per-link (R_parent_i, p_parent_i)."""
        R_nb = rpy_matrix(q[3], q[4], q[5])
        frames = [(R_nb, q[0:3])]
        rel = []
        for i, j in enumerate(self.robot.joints):
            R_rel = ca.mtimes(ca.DM(j.R_parent_to_joint), axis_rotation(j.axis, q[6 + i]))
            p_rel = ca.DM(np.asarray(j.origin_xyz))
            R_par, p_par = frames[-1]
            frames.append((ca.mtimes(R_par, R_rel), p_par + ca.mtimes(R_par, p_rel)))
            rel.append((R_rel, p_rel))
        return frames, rel

    def _rnea(self, q, w, a, inertia: bool, drag: bool, restoring: bool, current=None):
        """Generalised forces ``tau`` (6+n) for the enabled terms; with ``current`` (3,
        NED) the hydrodynamic terms act on each body's velocity relative to the water."""
        n = self.robot.n_joints
        frames, rel = self._kinematics(q)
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

    def _build(self) -> dict[str, ca.Function]:
        nd = self.n_dof
        q = ca.SX.sym("q", nd)
        w = ca.SX.sym("w", nd)
        a = ca.SX.sym("w_dot", nd)
        zero = ca.SX.zeros(nd)
        rd, rr = self.with_drag, self.with_restoring

        tau_id = self._rnea(q, w, a, True, rd, rr)
        M = ca.jacobian(self._rnea(q, zero, a, True, False, False), a)
        M = 0.5 * (M + M.T)
        bias = self._rnea(q, w, zero, True, rd, rr)
        coriolis = self._rnea(q, w, zero, True, False, False)
        drag_vec = self._rnea(q, w, zero, False, True, False) if rd else ca.SX.zeros(nd)
        restoring = self._rnea(q, zero, zero, False, False, True) if rr else ca.SX.zeros(nd)

        J1 = rpy_matrix(q[3], q[4], q[5])
        J2 = euler_rates_matrix(q[3], q[4])
        B = ca.SX.zeros(nd, nd)
        B[0:3, 0:3] = J1
        B[3:6, 3:6] = J2
        if nd > 6:
            B[6:, 6:] = ca.SX.eye(nd - 6)
        qdot = ca.mtimes(B, w)
        # q'' = B w' + B' w  with  B' = dB/dq q'
        Bdot_w = ca.jtimes(qdot, q, qdot)
        qddot = ca.mtimes(B, a) + Bdot_w

        frames, _ = self._kinematics(q)
        R_last, p_last = frames[-1]
        p_ee = p_last + ca.mtimes(R_last, ca.DM(np.asarray(self.robot.ee_offset)))
        J_ee = ca.jacobian(p_ee, q)
        dq = ca.SX.sym("q_dot", nd)
        Jdot_qdot = ca.jtimes(ca.mtimes(J_ee, dq), q, dq)
        J_ee_dot = ca.reshape(ca.jtimes(ca.reshape(J_ee, -1, 1), q, dq), 3, nd)
        J_ee_w = ca.mtimes(J_ee, B)
        v_ee = ca.mtimes(J_ee_w, w)
        a_ee = ca.mtimes(J_ee_w, a) + ca.jtimes(v_ee, q, qdot)
        kinetic = 0.5 * ca.dot(w, ca.mtimes(M, w))
        link_pos = ca.horzcat(*[f[1] for f in frames], p_ee).T  # (n+2, 3)

        fns = {
            "inverse_dynamics": ca.Function(
                "inverse_dynamics", [q, w, a], [tau_id], ["q", "w", "w_dot"], ["tau"]
            ),
            "mass_matrix": ca.Function("mass_matrix", [q], [M], ["q"], ["M"]),
            "bias": ca.Function("bias", [q, w], [bias], ["q", "w"], ["bias"]),
            "coriolis": ca.Function("coriolis", [q, w], [coriolis], ["q", "w"], ["Cw"]),
            "drag_vector": ca.Function("drag_vector", [q, w], [drag_vec], ["q", "w"], ["Dw"]),
            "restoring": ca.Function("restoring", [q], [restoring], ["q"], ["G"]),
            "velocity_transform": ca.Function("velocity_transform", [q], [B], ["q"], ["B"]),
            "qdot": ca.Function("qdot", [q, w], [qdot], ["q", "w"], ["q_dot"]),
            "qddot": ca.Function("qddot", [q, w, a], [qddot], ["q", "w", "w_dot"], ["q_ddot"]),
            "ee_position": ca.Function("ee_position", [q], [p_ee], ["q"], ["p_ee_ned"]),
            "ee_jacobian": ca.Function("ee_jacobian", [q], [J_ee], ["q"], ["J_ee"]),
            "ee_jacobian_w": ca.Function("ee_jacobian_w", [q], [J_ee_w], ["q"], ["J_ee_w"]),
            "ee_jdot_qdot": ca.Function(
                "ee_jdot_qdot", [q, dq], [Jdot_qdot], ["q", "q_dot"], ["Jdot_qdot"]
            ),
            "ee_jacobian_dot": ca.Function(
                "ee_jacobian_dot", [q, dq], [J_ee_dot], ["q", "q_dot"], ["J_ee_dot"]
            ),
            "ee_velocity": ca.Function("ee_velocity", [q, w], [v_ee], ["q", "w"], ["v_ee_ned"]),
            "ee_acceleration": ca.Function(
                "ee_acceleration", [q, w, a], [a_ee], ["q", "w", "w_dot"], ["a_ee_ned"]
            ),
            "kinetic_energy": ca.Function("kinetic_energy", [q, w], [kinetic], ["q", "w"], ["T"]),
            "link_positions": ca.Function("link_positions", [q], [link_pos], ["q"], ["p_ned"]),
        }
        # Forward dynamics: a numeric linear solve at run time (MX), not a symbolic
        # inverse (which blows up expression sizes and derivatives).
        qm, wm, tm = ca.MX.sym("q", nd), ca.MX.sym("w", nd), ca.MX.sym("tau", nd)
        acc = ca.solve(fns["mass_matrix"](qm), tm - fns["bias"](qm, wm), "qr")
        fns["forward_dynamics"] = ca.Function(
            "forward_dynamics", [qm, wm, tm], [acc], ["q", "w", "tau"], ["w_dot"]
        )
        return fns

    def _current_functions(self) -> dict[str, ca.Function]:
        """:data:`CURRENT_FUNCTIONS`: the current ``v_c`` (NED, m/s) is the last input."""
        nd = self.n_dof
        q, w, a = ca.SX.sym("q", nd), ca.SX.sym("w", nd), ca.SX.sym("w_dot", nd)
        c = ca.SX.sym("v_c", 3)
        zero = ca.SX.zeros(nd)
        rd, rr = self.with_drag, self.with_restoring
        tau_id = self._rnea(q, w, a, True, rd, rr, current=c)
        bias = self._rnea(q, w, zero, True, rd, rr, current=c)
        coriolis = self._rnea(q, w, zero, True, False, False, current=c)
        drag = self._rnea(q, w, zero, False, True, False, current=c) if rd else ca.SX.zeros(nd)
        R_nb = rpy_matrix(q[3], q[4], q[5])
        w_rel = ca.vertcat(w[0:3] - ca.mtimes(R_nb.T, c), w[3:])
        specs = {
            "inverse_dynamics_in_current": ([q, w, a, c], tau_id, ["q", "w", "w_dot"], "tau"),
            "bias_in_current": ([q, w, c], bias, ["q", "w"], "bias"),
            "coriolis_in_current": ([q, w, c], coriolis, ["q", "w"], "Cw"),
            "drag_vector_in_current": ([q, w, c], drag, ["q", "w"], "Dw"),
            "relative_velocity": ([q, w, c], w_rel, ["q", "w"], "w_rel"),
        }
        fns = {
            name: ca.Function(name, ins, [out], [*names, "v_c"], [out_name])
            for name, (ins, out, names, out_name) in specs.items()
        }
        qm, wm, tm, cm = (
            ca.MX.sym(n, k) for n, k in (("q", nd), ("w", nd), ("tau", nd), ("v_c", 3))
        )
        M = self.functions["mass_matrix"](qm)
        acc = ca.solve(M, tm - fns["bias_in_current"](qm, wm, cm), "qr")
        fns["forward_dynamics_in_current"] = ca.Function(
            "forward_dynamics_in_current",
            [qm, wm, tm, cm],
            [acc],
            ["q", "w", "tau", "v_c"],
            ["w_dot"],
        )
        return fns

    # ------------------------------------------------------------------ numpy surface
    def _call(self, name: str, *args: np.ndarray) -> np.ndarray:
        fn = self.functions[name]
        arrs = [np.asarray(x, dtype=float) for x in args]
        batched = arrs[0].ndim == 2
        for i, x in enumerate(arrs):
            want = fn.size1_in(i)
            ok = x.shape in ((want,), (arrs[0].shape[0], want)) if x.ndim in (1, 2) else False
            if not ok:
                raise InvalidRequestError(
                    f"{name}: argument {fn.name_in(i)!r} must have shape ({want},) or "
                    f"(N, {want}) for robot {self.robot.name!r}, got {list(x.shape)}",
                    field=fn.name_in(i),
                )
            if not np.all(np.isfinite(x)):
                raise InvalidRequestError(
                    f"{name}: argument {fn.name_in(i)!r} contains NaN or Inf",
                    field=fn.name_in(i),
                )
        if batched:
            cols = [
                x.T if x.ndim == 2 else np.tile(x[:, None], (1, arrs[0].shape[0])) for x in arrs
            ]
            out = np.asarray(fn(*cols))
            rows = fn.size1_out(0)
            if fn.size2_out(0) == 1:
                return out.T  # (N, rows)
            N = arrs[0].shape[0]
            return out.reshape(rows, N, -1).transpose(1, 0, 2)
        out = np.asarray(fn(*arrs))
        return out[:, 0] if out.shape[1] == 1 else out

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q_m)`` (6+n, 6+n) [kg, kg m, kg m^2], rigid body plus added mass."""
        return self._call("mass_matrix", q)

    def _in(self, name: str, current: np.ndarray | None, *args: np.ndarray) -> np.ndarray:
        """``name`` in still water (``current`` None) or its ``*_in_current`` Function."""
        if current is None:
            return self._call(name, *args)
        return self._call(f"{name}_in_current", *args, current)

    def bias(self, q: np.ndarray, w: np.ndarray, current: np.ndarray | None = None) -> np.ndarray:
        """``C(q,w) w + D(q,w) w + G(q)`` (6+n,) [N, N m]; with ``current`` (3,) or (N, 3)
        [m/s, NED] the hydrodynamic part at the velocity relative to the water, and the
        added-mass term of the constant-current derivative (:mod:`models.currents`)."""
        return self._in("bias", current, q, w)

    def coriolis(
        self, q: np.ndarray, w: np.ndarray, current: np.ndarray | None = None
    ) -> np.ndarray:
        """``C(q,w) w`` (rigid body and added mass) [N, N m]; in a ``current``
        ``C_RB(nu) nu + C_A(nu_r) nu_r - M_A nu_dot_c``."""
        return self._in("coriolis", current, q, w)

    def drag_vector(
        self, q: np.ndarray, w: np.ndarray, current: np.ndarray | None = None
    ) -> np.ndarray:
        """``D(q,w) w``: generalised drag (vehicle and links) [N, N m]; ``w^T D w >= 0``.
        In a ``current`` every body's drag at its velocity relative to the water."""
        return self._in("drag_vector", current, q, w)

    def restoring(self, q: np.ndarray) -> np.ndarray:
        """``G(q)``: generalised gravity and buoyancy [N, N m]."""
        return self._call("restoring", q)

    def inverse_dynamics(
        self,
        q: np.ndarray,
        w: np.ndarray,
        w_dot: np.ndarray,
        current: np.ndarray | None = None,
    ) -> np.ndarray:
        """``tau = M w' + C w + D w + G`` (6+n,) [N, N m] (in a ``current`` [m/s, NED]:
        hydrodynamic terms relative to the water)."""
        return self._in("inverse_dynamics", current, q, w, w_dot)

    def forward_dynamics(
        self,
        q: np.ndarray,
        w: np.ndarray,
        tau: np.ndarray,
        current: np.ndarray | None = None,
    ) -> np.ndarray:
        """``w' = M^{-1} (tau - C w - D w - G)`` [m/s^2, rad/s^2] (in a ``current``
        [m/s, NED]: hydrodynamic terms relative to the water)."""
        return self._in("forward_dynamics", current, q, w, tau)

    def relative_velocity(self, q: np.ndarray, w: np.ndarray, current: np.ndarray) -> np.ndarray:
        """``w_r = w - [R^T v_c; 0; 0]``: the quasi-velocities relative to the water
        (vehicle linear part minus the current in body axes) [m/s, rad/s]."""
        return self._call("relative_velocity", q, w, current)

    def velocity_transform(self, q: np.ndarray) -> np.ndarray:
        """``B(q) = blkdiag(J_1, J_2, I)`` with ``q' = B w`` (paper eqs. 2-4)."""
        return self._call("velocity_transform", q)

    def qdot(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """``q' = B(q) w``."""
        return self._call("qdot", q, w)

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector position in NED [m] (3,) or (N, 3)."""
        return self._call("ee_position", q)

    def ee_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J_ee = d p_ee / d q`` (3, 6+n) (w.r.t. the coordinates ``q``, not ``w``)."""
        return self._call("ee_jacobian", q)

    def ee_jacobian_w(self, q: np.ndarray) -> np.ndarray:
        """``J_ee B``: end-effector NED velocity per quasi-velocity ``w`` (3, 6+n)."""
        return self._call("ee_jacobian_w", q)

    def ee_velocity(self, q: np.ndarray, w: np.ndarray) -> np.ndarray:
        """End-effector NED velocity [m/s]."""
        return self._call("ee_velocity", q, w)

    def kinetic_energy(self, q: np.ndarray, w: np.ndarray) -> float | np.ndarray:
        """``1/2 w^T M w`` [J] (body plus entrained fluid)."""
        out = self._call("kinetic_energy", q, w)
        return float(out[0]) if np.ndim(out) == 1 and out.size == 1 else out.ravel()

    def link_positions(self, q: np.ndarray) -> np.ndarray:
        """NED positions of the vehicle origin, every joint and the end-effector (n+2, 3)."""
        return self._call("link_positions", q)

"""UVMS dynamics, written once with CasADi symbols (the one source of truth).

The quasi-Lagrange form of the paper's eqs. (1)-(4):

.. math::
    M(q_m)\\,\\dot w + C(q_m, w)\\,w + D(q_m, w)\\,w + G(q) = \\tau, \\qquad \\dot q = B(q)\\,w

with ``q = [eta_1, Theta, q_m]`` (NED position, ZYX Euler angles, joint angles) and
``w = [nu_1, nu_2, dq_m]`` (body-frame linear/angular velocity, joint rates).

It is computed by the recursive Newton-Euler pass of :mod:`models.newton_euler` over the
floating base (O(n)), on the frames of :mod:`models.kinematics`; every Function below is
that one pass with some terms switched off (``M`` its Jacobian in ``w_dot`` without
velocity, drag and restoring terms).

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

import casadi as ca
import numpy as np

from models.errors import InvalidRequestError
from models.function_table import FunctionTable
from models.kinematics import KinematicChain
from models.newton_euler import NewtonEuler
from models.robot import Robot
from models.spatial import euler_rates_matrix, rpy_matrix, spatial_inertia

__all__ = [
    "CURRENT_FUNCTIONS",
    "Dynamics",
    "euler_rates_matrix",
    "spatial_inertia",
]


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
        self.chain = KinematicChain(robot)
        self._newton_euler = NewtonEuler(
            robot, self.chain, self.with_added_mass, self.drag_smoothing
        )
        self.functions: FunctionTable = FunctionTable(
            self._build(), CURRENT_FUNCTIONS, self._current_functions
        )
        self.build_time = time.perf_counter() - t0

    def _build(self) -> dict[str, ca.Function]:
        nd = self.n_dof
        q = ca.SX.sym("q", nd)
        w = ca.SX.sym("w", nd)
        a = ca.SX.sym("w_dot", nd)
        zero = ca.SX.zeros(nd)
        rd, rr = self.with_drag, self.with_restoring
        rnea = self._newton_euler.tau

        tau_id = rnea(q, w, a, True, rd, rr)
        M = ca.jacobian(rnea(q, zero, a, True, False, False), a)
        M = 0.5 * (M + M.T)
        bias = rnea(q, w, zero, True, rd, rr)
        coriolis = rnea(q, w, zero, True, False, False)
        drag_vec = rnea(q, w, zero, False, True, False) if rd else ca.SX.zeros(nd)
        restoring = rnea(q, zero, zero, False, False, True) if rr else ca.SX.zeros(nd)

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

        chain = self.chain.frames(q)
        p_ee = self.chain.end_effector(chain)
        J_ee = ca.jacobian(p_ee, q)
        dq = ca.SX.sym("q_dot", nd)
        Jdot_qdot = ca.jtimes(ca.mtimes(J_ee, dq), q, dq)
        J_ee_dot = ca.reshape(ca.jtimes(ca.reshape(J_ee, -1, 1), q, dq), 3, nd)
        J_ee_w = ca.mtimes(J_ee, B)
        v_ee = ca.mtimes(J_ee_w, w)
        a_ee = ca.mtimes(J_ee_w, a) + ca.jtimes(v_ee, q, qdot)
        kinetic = 0.5 * ca.dot(w, ca.mtimes(M, w))
        link_pos = ca.horzcat(*[p for _, p in chain.bodies], p_ee).T  # (n+2, 3)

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
        rnea = self._newton_euler.tau
        tau_id = rnea(q, w, a, True, rd, rr, current=c)
        bias = rnea(q, w, zero, True, rd, rr, current=c)
        coriolis = rnea(q, w, zero, True, False, False, current=c)
        drag = rnea(q, w, zero, False, True, False, current=c) if rd else ca.SX.zeros(nd)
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

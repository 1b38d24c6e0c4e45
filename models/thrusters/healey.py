"""The Healey et al. (1995) thruster model of the paper's section 7.2 (eqs. 44-49).

Written once with CasADi symbols and exposed as named ``casadi.Function`` objects (so the
simulator can embed them in its integrator and differentiate them), with numpy wrappers
on top; vectorised over ``n`` thrusters (parameters:
:class:`~models.thrusters.ThrusterParams`).

The model's equations (paper eqs. 44-49, the corrections to the OCR'd ones, the smoothing
and the drive's speed limit) are :mod:`models.thrusters.healey_terms`; here they become the
thruster model's Functions and numpy methods.

References
----------
Healey, Rock, Cody, Miles, Brown (1995), "Toward an improved understanding of thruster
dynamics for underwater vehicles", IEEE J. Oceanic Eng. 20(4), 354-361.
Podder & Sarkar, "Unified dynamics-based motion planning ..." (the seed paper), sec. 7.2.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from models.errors import InvalidRequestError
from models.thrusters.base import ParamsLike, ThrusterModel, check_n, param_list, rk4
from models.thrusters.healey_terms import HealeyTerms
from models.thrusters.params import ThrusterParams
from models.thrusters.steady_state import SteadyState, newton_speed

__all__ = ["HealeyThruster", "ThrusterOutputs"]


@dataclass(frozen=True)
class ThrusterOutputs:
    """Outputs of the Healey model at one state, arrays of shape ``(n,)`` (or ``(N, n)``).

    Attributes
    ----------
    thrust
        Delivered shaft thrust ``F_act`` [N] (eq. 49).
    current
        Motor current ``i_m`` [A] (eq. 45 corrected, drive-limited).
    voltage
        Motor voltage ``V_m`` [V] (eq. 47).
    power
        Electrical power ``V_m i_m`` [W].
    omega_dot
        ``dOmega/dt`` [rad/s^2] (eq. 46).
    """

    thrust: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    power: np.ndarray
    omega_dot: np.ndarray


class HealeyThruster(ThrusterModel):
    """Healey et al. (1995) thruster dynamics, paper eqs. 44-49 (see module docstring).

    Parameters
    ----------
    params
        One :class:`ThrusterParams` (shared by all thrusters), a sequence of ``n`` of them
        (one per thruster), or a preset name.
    n
        Number of thrusters.

    Attributes
    ----------
    rhs
        ``casadi.Function("healey_rhs", [Omega (n), F_cmd (n), u_a (n)], [Omega_dot (n)])``.
    outputs
        ``casadi.Function("healey_outputs", [Omega, F_cmd, u_a],
        [F_act, i_m, V_m, P_elec])``, all ``(n,)``, in N, A, V, W.
    step_function
        ``casadi.Function("healey_step", [Omega, F_cmd, u_a, dt (1)], [Omega_next])`` (RK4).
    functions
        All of the above plus ``healey_thrust_power``, ``healey_reference_speed``
        (``[F] -> [Omega_r]``) and ``healey_rhs_domega`` (``[Omega, F_cmd, u_a] ->
        [d Omega_dot / d Omega]``, the diagonal of the Jacobian).
    """

    kind = "healey"

    def __init__(self, params: ParamsLike, n: int = 1):
        self.n = check_n(n)
        self.n_states = self.n
        self.params: tuple[ThrusterParams, ...] = tuple(param_list(params, self.n))
        self._build()

    @classmethod
    def from_params(cls, params: ParamsLike, n: int = 1) -> HealeyThruster:
        """The same as ``HealeyThruster(params, n)`` (the uniform constructor)."""
        return cls(params, n)

    # -- symbolic model -------------------------------------------------------------------
    def _build(self) -> None:
        n = self.n
        terms = HealeyTerms(self.params)
        c = terms.c

        Omega = ca.SX.sym("Omega", n)
        F = ca.SX.sym("F_cmd", n)
        u = ca.SX.sym("u_a", n)
        dt = ca.SX.sym("dt")

        Omega_r = terms.reference_speed(F)
        T, Q = terms.blade(Omega, u)
        i_m = terms.current(Omega, F, Omega_r, terms.speed_limit_bounds(Omega, u, Q))
        Omega_dot = (c["torque_constant"] * i_m - c["friction"] * Omega - Q) / c["inertia"]
        V_m = c["resistance"] * i_m + c["emf_constant"] * Omega
        P = V_m * i_m

        rhs = ca.Function(
            "healey_rhs", [Omega, F, u], [Omega_dot], ["Omega", "F_cmd", "u_a"], ["Omega_dot"]
        )
        outputs = ca.Function(
            "healey_outputs",
            [Omega, F, u],
            [T, i_m, V_m, P],
            ["Omega", "F_cmd", "u_a"],
            ["F_act", "i_m", "V_m", "P_elec"],
        )
        thrust_power = ca.Function(
            "healey_thrust_power",
            [Omega, F, u],
            [T, P],
            ["x", "F_cmd", "u_a"],
            ["F_act", "P_elec"],
        )
        step = ca.Function(
            "healey_step",
            [Omega, F, u, dt],
            [rk4(rhs, Omega, F, u, dt)],
            ["Omega", "F_cmd", "u_a", "dt"],
            ["Omega_next"],
        )
        reference = ca.Function("healey_reference_speed", [F], [Omega_r], ["F_cmd"], ["Omega_r"])
        domega = ca.Function(
            "healey_rhs_domega",
            [Omega, F, u],
            [ca.diag(ca.jacobian(Omega_dot, Omega))],
            ["Omega", "F_cmd", "u_a"],
            ["dOmega_dot_dOmega"],
        )
        self.functions = MappingProxyType(
            {f.name(): f for f in (rhs, outputs, thrust_power, step, reference, domega)}
        )

    # -- CasADi accessors -----------------------------------------------------------------
    @property
    def outputs(self) -> ca.Function:
        """``healey_outputs``: ``(Omega, F_cmd, u_a) -> (F_act, i_m, V_m, P_elec)``."""
        return self.functions["healey_outputs"]

    # -- numpy API ------------------------------------------------------------------------
    def initial_state(self, thrust: Any = 0.0) -> np.ndarray:
        """``Omega`` [rad/s]: zeros, or the steady-state speed at ``thrust`` [N]."""
        F = self._vec(thrust, "thrust")
        if not np.any(F):
            return np.zeros(self.n)
        return self.steady_state(F).omega

    def reference_speed(self, F: Any) -> np.ndarray:
        """Reference speed ``Omega_r`` [rad/s] of eq. 44 (smoothed), same shape as ``F``.

        ``Omega_r = sign(F) sqrt(|F| / alpha_2)`` up to a relative ``eps_F^2 / (4 F^2)``.
        """
        F = np.asarray(F, dtype=float)
        a2 = np.array([p.alpha2 for p in self.params])
        eps = np.array([p.eps_F for p in self.params])
        if F.shape[-1:] != (self.n,) and F.ndim > 0:
            raise InvalidRequestError(
                f"F has shape {F.shape}; expected (..., {self.n}) or a scalar", field="F"
            )
        return F / np.sqrt(a2 * np.sqrt(F**2 + eps**2))

    def evaluate(self, Omega: Any, F_cmd: Any, u_a: Any = 0.0) -> ThrusterOutputs:
        """All outputs [numpy]: at one state (``(n,)`` inputs -> ``(n,)`` outputs) or along
        a trajectory (``(N, n)`` inputs, time along axis 0 -> ``(N, n)`` outputs; scalars
        and ``(n,)`` rows broadcast)."""
        if np.ndim(Omega) == 2 or np.ndim(F_cmd) == 2 or np.ndim(u_a) == 2:
            return self._evaluate_batch(Omega, F_cmd, u_a)
        Omega = self._vec(Omega, "Omega")
        F_cmd = self._vec(F_cmd, "F_cmd")
        u_a = self._vec(u_a, "u_a")
        thrust, current, voltage, power = (
            np.asarray(v, dtype=float).ravel() for v in self.outputs(Omega, F_cmd, u_a)
        )
        omega_dot = np.asarray(self.rhs(Omega, F_cmd, u_a), dtype=float).ravel()
        return ThrusterOutputs(thrust, current, voltage, power, omega_dot)

    def _evaluate_batch(self, Omega: Any, F_cmd: Any, u_a: Any) -> ThrusterOutputs:
        arrays = [np.asarray(v, dtype=float) for v in (Omega, F_cmd, u_a)]
        N = max(a.shape[0] for a in arrays if a.ndim == 2)
        try:
            Om, F, U = (np.broadcast_to(a, (N, self.n)) for a in arrays)
        except ValueError as exc:
            raise InvalidRequestError(
                f"Omega, F_cmd, u_a have shapes {[a.shape for a in arrays]}; expected "
                f"(N, {self.n}), ({self.n},) or scalars",
                field="Omega",
            ) from exc
        if not (np.all(np.isfinite(Om)) and np.all(np.isfinite(F)) and np.all(np.isfinite(U))):
            raise InvalidRequestError("Omega, F_cmd and u_a must be finite", field="Omega")
        args = (Om.T, F.T, U.T)
        outs = [np.asarray(v, dtype=float).T for v in self.outputs.map(N)(*args)]
        omega_dot = np.asarray(self.rhs.map(N)(*args), dtype=float).T
        return ThrusterOutputs(*outs, omega_dot)

    def omega_dot(self, Omega: Any, F_cmd: Any, u_a: Any = 0.0) -> np.ndarray:
        """``dOmega/dt`` [rad/s^2], ``(n,)`` [numpy]."""
        Omega = self._vec(Omega, "Omega")
        F_cmd = self._vec(F_cmd, "F_cmd")
        u_a = self._vec(u_a, "u_a")
        return np.asarray(self.rhs(Omega, F_cmd, u_a), dtype=float).ravel()

    def steady_state(
        self, F_cmd: Any, u_a: Any = 0.0, *, tol: float = 1e-9, max_iter: int = 100
    ) -> SteadyState:
        """Solve ``Omega_dot(Omega) = 0`` for a constant command (Newton, per thruster;
        unique at ``u = 0``, see :mod:`models.thrusters.steady_state`).

        Parameters
        ----------
        F_cmd
            Commanded thrust [N], scalar or ``(n,)``.
        u_a
            Ambient axial inflow [m/s], scalar or ``(n,)``.
        tol
            Tolerance on ``|Omega_dot|`` relative to ``max_speed / time_constant``.

        Raises
        ------
        SolverError
            If Newton does not converge within ``max_iter`` iterations.
        """
        F = self._vec(F_cmd, "F_cmd")
        u = self._vec(u_a, "u_a")
        scale = np.array([p.max_speed / p.time_constant for p in self.params])
        x, omega_r, f, it = newton_speed(self.functions, F, u, scale, tol=tol, max_iter=max_iter)
        out = self.evaluate(x, F, u)
        return SteadyState(
            command=F,
            omega=x,
            reference_speed=omega_r,
            thrust=out.thrust,
            current=out.current,
            voltage=out.voltage,
            power=out.power,
            residual=float(np.max(np.abs(f))),
            iterations=it,
        )

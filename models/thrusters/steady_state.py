"""The equilibrium of the Healey model for a constant command (Newton, per thruster).

At ``u = 0``, ``Omega_dot`` is strictly decreasing in ``Omega`` (feedback, friction and the
propeller torque all oppose the speed), so the equilibrium is unique. With inflow the
propeller can windmill and the slope can change sign locally; Newton starts at the
reference speed ``Omega_r`` (eq. 44) and halves steps that do not reduce ``|Omega_dot|``
(converges in 2-5 iterations for ``|u_a| <= 3`` m/s and ``|F| <= F_max``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from models.errors import SolverError

__all__ = ["SteadyState", "newton_speed"]


@dataclass(frozen=True)
class SteadyState:
    """Equilibrium ``dOmega/dt = 0`` of the Healey model for a constant command.

    Attributes
    ----------
    command
        Commanded thrust [N], ``(n,)``.
    omega, reference_speed
        Equilibrium and reference (eq. 44) propeller speeds [rad/s].
    thrust
        Delivered thrust [N]; ``thrust_error = thrust - command`` [N].
    current, voltage, power
        Motor current [A], voltage [V], electrical power [W].
    residual
        ``max |dOmega/dt|`` at the returned speed [rad/s^2].
    iterations
        Newton iterations used.
    """

    command: np.ndarray
    omega: np.ndarray
    reference_speed: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    voltage: np.ndarray
    power: np.ndarray
    residual: float
    iterations: int

    @property
    def thrust_error(self) -> np.ndarray:
        """``thrust - command`` [N]."""
        return self.thrust - self.command


def newton_speed(
    functions: Mapping[str, ca.Function],
    F: np.ndarray,
    u: np.ndarray,
    scale: np.ndarray,
    *,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Solve ``healey_rhs(Omega, F, u) = 0`` for ``Omega`` entry by entry.

    Parameters
    ----------
    functions
        The Healey model's Functions (``healey_rhs``, ``healey_rhs_domega``,
        ``healey_reference_speed``).
    F, u
        Commanded thrust [N] and axial inflow [m/s], ``(n,)``.
    scale
        ``max_speed / time_constant`` [rad/s^2] per thruster, ``(n,)``.
    tol
        Tolerance on ``max |Omega_dot| / scale``.
    max_iter
        Newton iterations allowed.

    Returns
    -------
    omega, omega_r, omega_dot, iterations
        Equilibrium and reference speeds [rad/s], the residual ``Omega_dot``
        [rad/s^2] at ``omega`` (all ``(n,)``) and the iterations used.

    Raises
    ------
    SolverError
        If Newton does not converge within ``max_iter`` iterations.
    """
    rhs = functions["healey_rhs"]
    jac = functions["healey_rhs_domega"]
    omega_r = np.asarray(functions["healey_reference_speed"](F), dtype=float).ravel()
    x = omega_r.copy()
    f = np.asarray(rhs(x, F, u), dtype=float).ravel()
    it = 0
    while np.max(np.abs(f) / scale) > tol:
        if it >= max_iter:
            raise SolverError(
                f"Healey steady state did not converge in {max_iter} Newton iterations "
                f"(max |Omega_dot| = {np.max(np.abs(f)):.3g} rad/s^2) for F_cmd = {F}",
                field="F_cmd",
            )
        it += 1
        d = np.asarray(jac(x, F, u), dtype=float).ravel()
        d = np.where(d < 0.0, d, -1e-12)  # monotone decreasing; guard a flat spot
        step = -f / d
        lam = np.ones(F.size)
        for _ in range(40):
            x_new = x + lam * step
            f_new = np.asarray(rhs(x_new, F, u), dtype=float).ravel()
            worse = np.abs(f_new) > np.abs(f)
            if not np.any(worse):
                break
            lam = np.where(worse, 0.5 * lam, lam)
        x, f = x_new, f_new
    return x, omega_r, f, it

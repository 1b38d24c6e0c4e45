"""A first-order thruster lag ``F_dot = (F_cmd - F) / T`` with a momentum-theory power."""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from models.errors import InvalidRequestError
from models.thrusters.base import (
    ParamsLike,
    ThrusterModel,
    check_n,
    default_power_coefficient,
    param_list,
    rk4,
    smoothed_power,
)

__all__ = ["FirstOrderThruster"]


class FirstOrderThruster(ThrusterModel):
    """First-order thruster lag ``F_dot = (F_cmd - F) / T``.

    The state is the delivered thrust ``F`` [N]. The electrical power estimate is the
    momentum-theory scaling of an actuator disc, ``P_ideal = |F|^{3/2} / sqrt(2 rho A)``,
    divided by an overall efficiency, written ``P = k |F|^{3/2}`` with ``k`` [W/N^1.5];
    ``|F|^{3/2}`` is smoothed as ``(F^2 + eps^2)^{3/4} - eps^{3/2}`` (zero at ``F = 0``,
    C1). :meth:`from_params` calibrates ``k`` so that ``P(F_max)`` equals the Healey
    model's steady electrical power at ``F_max``.

    Parameters
    ----------
    time_constant
        ``T`` [s], scalar or ``(n,)``.
    n
        Number of thrusters.
    power_coefficient
        ``k`` [W/N^1.5], scalar or ``(n,)``; default: that of the ``tecnadyne-2010`` preset
        (0.171 W/N^1.5).
    smoothing_thrust
        ``eps`` [N] of the smoothed ``|F|^{3/2}``.

    Attributes
    ----------
    rhs
        ``casadi.Function("first_order_rhs", [F (n), F_cmd (n), u_a (n)], [F_dot (n)])``
        (``u_a`` is accepted for a uniform interface and ignored).
    step_function
        ``casadi.Function("first_order_step", [F, F_cmd, u_a, dt], [F_next])`` (RK4).
    functions
        The above, ``first_order_thrust_power`` and ``first_order_outputs`` (both
        ``[F, F_cmd, u_a] -> [F_act, P_elec]``).
    """

    kind = "first-order"

    def __init__(
        self,
        time_constant: Any,
        n: int = 1,
        *,
        power_coefficient: Any = None,
        smoothing_thrust: float = 1e-3,
    ) -> None:
        self.n = check_n(n)
        self.n_states = self.n
        T = self._per_thruster(time_constant, "time_constant")
        if power_coefficient is None:
            power_coefficient = default_power_coefficient()
        k = self._per_thruster(power_coefficient, "power_coefficient")
        eps = float(smoothing_thrust)
        if not math.isfinite(eps) or eps <= 0.0:
            raise InvalidRequestError(
                f"smoothing_thrust = {smoothing_thrust!r} N is invalid; allowed (0, inf) N",
                field="smoothing_thrust",
            )
        self.time_constant = T
        self.power_coefficient = k
        self.smoothing_thrust = eps
        self._build()

    @classmethod
    def from_params(cls, params: ParamsLike, n: int = 1) -> FirstOrderThruster:
        """Time constant and power coefficient from :class:`ThrusterParams` (or a preset)."""
        plist = param_list(params, n)
        return cls(
            np.array([p.time_constant for p in plist]),
            n,
            power_coefficient=np.array([p.power_coefficient() for p in plist]),
            smoothing_thrust=min(p.eps_F for p in plist),
        )

    def _build(self) -> None:
        n = self.n
        F = ca.SX.sym("F", n)
        F_cmd = ca.SX.sym("F_cmd", n)
        u = ca.SX.sym("u_a", n)
        dt = ca.SX.sym("dt")
        T = ca.DM(self.time_constant)
        F_dot = (F_cmd - F) / T
        P = smoothed_power(ca.DM(self.power_coefficient), F, self.smoothing_thrust)
        rhs = ca.Function(
            "first_order_rhs", [F, F_cmd, u], [F_dot], ["F", "F_cmd", "u_a"], ["F_dot"]
        )
        step = ca.Function(
            "first_order_step",
            [F, F_cmd, u, dt],
            [rk4(rhs, F, F_cmd, u, dt)],
            ["F", "F_cmd", "u_a", "dt"],
            ["F_next"],
        )
        tp = ca.Function(
            "first_order_thrust_power",
            [F, F_cmd, u],
            [F, P],
            ["x", "F_cmd", "u_a"],
            ["F_act", "P_elec"],
        )
        outputs = ca.Function(
            "first_order_outputs", [F, F_cmd, u], [F, P], ["F", "F_cmd", "u_a"], ["F_act", "P_elec"]
        )
        self.functions = MappingProxyType({f.name(): f for f in (rhs, step, tp, outputs)})

    @property
    def outputs(self) -> ca.Function:
        """``first_order_outputs``: ``(F, F_cmd, u_a) -> (F_act, P_elec)``."""
        return self.functions["first_order_outputs"]

    def initial_state(self, thrust: Any = 0.0) -> np.ndarray:
        """Delivered thrust [N] at the start: ``thrust`` (default 0)."""
        return self._vec(thrust, "thrust").copy()

    def power(self, F: Any) -> np.ndarray:
        """``P = k |F|^{3/2}`` (smoothed) [W] for thrusts of shape ``(..., n)``."""
        F = np.asarray(F, dtype=float)
        return smoothed_power(self.power_coefficient, F, self.smoothing_thrust)

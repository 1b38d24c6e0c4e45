"""An instantaneous thruster: delivered thrust = commanded thrust, no state."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import casadi as ca
import numpy as np

from models.thrusters.base import (
    ParamsLike,
    ThrusterModel,
    check_n,
    default_power_coefficient,
    param_list,
    smoothed_power,
)

__all__ = ["IdealThruster"]


class IdealThruster(ThrusterModel):
    """Instantaneous thruster: delivered thrust = commanded thrust; no state.

    Power: the same estimate as :class:`~models.thrusters.FirstOrderThruster`,
    ``P = k |F_cmd|^{3/2}``. Functions: ``ideal_rhs``/``ideal_step`` (0-sized state, for a
    uniform interface) and ``ideal_thrust_power``
    ``[x (0), F_cmd (n), u_a (n)] -> [F_act = F_cmd, P_elec]``.
    """

    kind = "ideal"

    def __init__(
        self, n: int = 1, *, power_coefficient: Any = None, smoothing_thrust: float = 1e-3
    ) -> None:
        self.n = check_n(n)
        self.n_states = 0
        if power_coefficient is None:
            power_coefficient = default_power_coefficient()
        k = self._per_thruster(power_coefficient, "power_coefficient", allow_zero=True)
        self.power_coefficient = k
        self.smoothing_thrust = float(smoothing_thrust)
        x = ca.SX.sym("x", 0)
        F_cmd = ca.SX.sym("F_cmd", self.n)
        u = ca.SX.sym("u_a", self.n)
        dt = ca.SX.sym("dt")
        P = smoothed_power(ca.DM(k), F_cmd, self.smoothing_thrust)
        rhs = ca.Function("ideal_rhs", [x, F_cmd, u], [x], ["x", "F_cmd", "u_a"], ["x_dot"])
        step = ca.Function(
            "ideal_step", [x, F_cmd, u, dt], [x], ["x", "F_cmd", "u_a", "dt"], ["x_next"]
        )
        tp = ca.Function(
            "ideal_thrust_power",
            [x, F_cmd, u],
            [F_cmd, P],
            ["x", "F_cmd", "u_a"],
            ["F_act", "P_elec"],
        )
        self.functions = MappingProxyType({f.name(): f for f in (rhs, step, tp)})

    @classmethod
    def from_params(cls, params: ParamsLike, n: int = 1) -> IdealThruster:
        """Power coefficient from :class:`ThrusterParams` (or a preset)."""
        plist = param_list(params, n)
        return cls(
            n,
            power_coefficient=np.array([p.power_coefficient() for p in plist]),
            smoothing_thrust=min(p.eps_F for p in plist),
        )

    def initial_state(self, thrust: Any = 0.0) -> np.ndarray:
        """The empty state ``(0,)``."""
        self._vec(thrust, "thrust")
        return np.zeros(0)

"""The common interface of the thruster models and the pieces they share.

Every model is vectorised over ``n`` thrusters, has a state ``x`` of ``n_states``
entries and exposes named CasADi Functions with inputs ``(x, F_cmd, u_a)`` [state, N,
m/s] (plus ``dt`` [s] for the step); :class:`ThrusterModel` holds the accessors and the
numpy wrappers written once for all kinds. Shared here too: one RK4 step, the smoothed
momentum-theory power estimate and the checks of ``n`` and of the parameter list.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from models.errors import InvalidRequestError
from models.thrusters.params import DEFAULT_PRESET, ThrusterParams

__all__ = ["ThrusterModel"]

#: What a model accepts as parameters: one set, one per thruster, or a preset name.
ParamsLike = ThrusterParams | Sequence[ThrusterParams] | str


class ThrusterModel(ABC):
    """Common interface of the thruster models (vectorised over ``n`` thrusters).

    Every model has a state ``x`` of ``n_states`` entries (``n`` for the Healey and
    first-order models, 0 for the ideal thruster) and exposes named CasADi Functions
    (``functions``), all with inputs ``(x, F_cmd, u_a)`` [state, N, m/s] plus ``dt`` [s]
    for the step:

    * ``<kind>_rhs``: ``x_dot``;
    * ``<kind>_step``: one RK4 step with ``F_cmd`` and ``u_a`` held over ``dt``;
    * ``<kind>_thrust_power``: ``(F_act [N], P_elec [W])`` -- the uniform output the
      simulator uses for every kind.
    """

    kind: str
    n: int
    n_states: int
    functions: Mapping[str, ca.Function]

    @classmethod
    @abstractmethod
    def from_params(cls, params: ParamsLike, n: int = 1) -> ThrusterModel:
        """The model of ``n`` thrusters with :class:`ThrusterParams` (or a preset name)."""

    @abstractmethod
    def initial_state(self, thrust: Any = 0.0) -> np.ndarray:
        """State ``(n_states,)`` of a thruster at rest (or in steady state at ``thrust``)."""

    # -- CasADi accessors -----------------------------------------------------------------
    @property
    def rhs(self) -> ca.Function:
        """``<kind>_rhs``: ``(x, F_cmd, u_a) -> x_dot``."""
        return self.functions[f"{self._prefix}_rhs"]

    @property
    def step_function(self) -> ca.Function:
        """``<kind>_step``: ``(x, F_cmd, u_a, dt) -> x_next`` (RK4)."""
        return self.functions[f"{self._prefix}_step"]

    @property
    def thrust_power(self) -> ca.Function:
        """``<kind>_thrust_power``: ``(x, F_cmd, u_a) -> (F_act, P_elec)``."""
        return self.functions[f"{self._prefix}_thrust_power"]

    @property
    def _prefix(self) -> str:
        return self.kind.replace("-", "_")

    # -- numpy helpers --------------------------------------------------------------------
    def _vec(self, value: Any, name: str, size: int | None = None) -> np.ndarray:
        size = self.n if size is None else size
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(size, float(arr))
        if arr.shape != (size,):
            raise InvalidRequestError(
                f"{name} has shape {arr.shape}; expected ({size},) or a scalar",
                field=name,
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidRequestError(f"{name} must be finite, got {arr}", field=name)
        return arr

    def _per_thruster(self, value: Any, name: str, *, allow_zero: bool = False) -> np.ndarray:
        """A read-only ``(n,)`` coefficient from a scalar or an ``(n,)`` array, ``> 0``
        (``>= 0`` with ``allow_zero``)."""
        arr = np.asarray(value, dtype=float)
        arr = np.full(self.n, float(arr)) if arr.ndim == 0 else arr
        low = np.any(arr < 0.0) if allow_zero else np.any(arr <= 0.0)
        if arr.shape != (self.n,) or not np.all(np.isfinite(arr)) or low:
            sign = "non-negative" if allow_zero else "positive"
            raise InvalidRequestError(
                f"{name} = {value!r} is invalid; allowed: {sign} scalar or ({self.n},) array",
                field=name,
            )
        arr.setflags(write=False)
        return arr

    @staticmethod
    def _dt(dt: Any) -> float:
        value = float(dt)
        if not math.isfinite(value) or value <= 0.0:
            raise InvalidRequestError(f"dt = {dt!r} s is invalid; allowed (0, inf) s", field="dt")
        return value

    # -- numpy API ------------------------------------------------------------------------
    def step(self, x: Any, F_cmd: Any, dt: float, u_a: Any = 0.0) -> np.ndarray:
        """One RK4 step [numpy]: state ``(n_states,)`` after ``dt`` [s]."""
        x = self._vec(x, "x", self.n_states)
        F_cmd = self._vec(F_cmd, "F_cmd")
        u_a = self._vec(u_a, "u_a")
        out = self.step_function(x, F_cmd, u_a, self._dt(dt))
        return np.asarray(out, dtype=float).reshape(self.n_states)

    def delivered(self, x: Any, F_cmd: Any, u_a: Any = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """``(F_act [N], P_elec [W])`` [numpy], each ``(n,)``."""
        x = self._vec(x, "x", self.n_states)
        F_cmd = self._vec(F_cmd, "F_cmd")
        u_a = self._vec(u_a, "u_a")
        thrust, power = self.thrust_power(x, F_cmd, u_a)
        return np.asarray(thrust, dtype=float).ravel(), np.asarray(power, dtype=float).ravel()

    def simulate(
        self, F_cmd: Any, dt: float, x0: Any = None, u_a: Any = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Integrate a command sequence with RK4 (zero-order hold) [numpy].

        Parameters
        ----------
        F_cmd
            ``(N, n)`` commands [N] on the intervals ``[k dt, (k+1) dt)``.
        dt
            Step [s].
        x0
            Initial state (default: at rest).
        u_a
            Inflow [m/s], scalar, ``(n,)`` or ``(N, n)``.

        Returns
        -------
        x, F_act, P_elec
            States ``(N+1, n_states)``; thrust [N] and power [W] at the interval starts,
            ``(N, n)`` each.
        """
        F = np.asarray(F_cmd, dtype=float)
        if F.ndim != 2 or F.shape[1] != self.n:
            raise InvalidRequestError(
                f"F_cmd has shape {F.shape}; expected (N, {self.n})", field="F_cmd"
            )
        N = F.shape[0]
        U = np.broadcast_to(np.asarray(u_a, dtype=float), (N, self.n))
        dt = self._dt(dt)
        x = np.empty((N + 1, self.n_states))
        x[0] = self.initial_state() if x0 is None else self._vec(x0, "x0", self.n_states)
        sim = self.step_function.mapaccum(N)
        xs = sim(x[0], F.T, U.T, dt)
        x[1:] = np.asarray(xs, dtype=float).T.reshape(N, self.n_states)
        thrust, power = self.thrust_power.map(N)(x[:-1].T, F.T, U.T)
        return x, np.asarray(thrust, dtype=float).T, np.asarray(power, dtype=float).T

    def energy(self, F_cmd: Any, dt: float, x0: Any = None, u_a: Any = 0.0) -> float:
        """Electrical energy ``sum_k dt sum_i P_i(t_k)`` [J] of a command sequence.

        Regenerative (negative) power while a propeller is braked counts as recovered
        energy; take ``simulate(...)[2].clip(min=0)`` if the drive cannot regenerate.
        """
        _, _, power = self.simulate(F_cmd, dt, x0=x0, u_a=u_a)
        return float(dt * power.sum())


def rk4(f: Callable[[Any, Any, Any], Any], x: Any, u: Any, w: Any, dt: Any) -> Any:
    """One classical Runge-Kutta step of ``x' = f(x, u, w)`` with ``u``, ``w`` held."""
    k1 = f(x, u, w)
    k2 = f(x + 0.5 * dt * k1, u, w)
    k3 = f(x + 0.5 * dt * k2, u, w)
    k4 = f(x + dt * k3, u, w)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def smoothed_power(k: Any, F: Any, eps: float) -> Any:
    """Momentum-theory power ``P = k |F|^{3/2}`` [W], ``|F|^{3/2}`` smoothed as
    ``(F^2 + eps^2)^{3/4} - eps^{3/2}`` (zero at ``F = 0``, C1); CasADi or numpy.

    ``k`` [W/N^1.5], ``F`` [N], ``eps`` [N].
    """
    return k * ((F**2 + eps**2) ** 0.75 - eps**1.5)


def default_power_coefficient() -> float:
    """``k`` [W/N^1.5] of the default preset (0.171 W/N^1.5 for ``tecnadyne-2010``)."""
    return ThrusterParams.preset(DEFAULT_PRESET).power_coefficient()


def check_n(n: Any) -> int:
    """The number of thrusters, an integer ``>= 1``."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidRequestError(
            f"number of thrusters n = {n!r} is invalid; allowed: integer >= 1", field="n"
        )
    return int(n)


def param_list(params: ParamsLike | None, n: int) -> list[ThrusterParams]:
    """``n`` parameter sets from one set, a sequence of ``n``, a preset name or ``None``
    (the default preset)."""
    n = check_n(n)
    if params is None:
        params = DEFAULT_PRESET
    if isinstance(params, str):
        params = ThrusterParams.preset(params)
    if isinstance(params, ThrusterParams):
        return [params] * n
    plist = list(params)
    if len(plist) != n or not all(isinstance(p, ThrusterParams) for p in plist):
        raise InvalidRequestError(
            f"params must be a ThrusterParams, a preset name or a sequence of n = {n} "
            f"ThrusterParams; got {len(plist)} items",
            field="params",
        )
    return plist

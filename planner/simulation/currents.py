"""The true ocean current of a closed-loop run: a mean, an error on it, a slow disturbance.

The plan was made for a current ``v_plan`` (its ``environment.current``, none for still
water); the controller knows that one (its nominal model). The water the plant flies in
moves with

.. math::
    v_{true}(t) = \\mathrm{rot}_z(\\delta\\psi)\\,\\frac{|v_0| + \\delta v}{|v_0|}\\,v_0(t)
                + b(t)

* ``v_0`` the run's mean current: ``current`` if given (a (3,) vector or a
  :class:`models.currents.CurrentProfile`, piecewise linear in time), else ``v_plan``;
* the **current error** (:class:`CurrentError`): its speed off by ``delta_v`` drawn
  uniformly in ``[-speed, speed]`` m/s (never below zero) and its direction turned about
  NED z by ``delta_psi`` drawn uniformly in ``[-direction_deg, direction_deg]``; on still
  water (``v_0 = 0``) a current of speed ``|delta_v|`` in a uniformly drawn horizontal
  direction;
* a slowly varying **disturbance** ``b`` (:class:`GaussMarkov`): on the north and east
  components (and down, with ``vertical``) an independent first-order Gauss-Markov
  process ``db = -b / T dt + sigma sqrt(2 / T) dW`` (stationary standard deviation
  ``sigma`` [m/s], correlation time ``T`` [s], default 0.05 m/s and 60 s: the current
  drifts over minutes, slower than the vehicle's ~6 s period), sampled exactly on the
  control grid, ``b_k+1 = e^(-dt/T) b_k + sigma sqrt(1 - e^(-2 dt/T)) n_k``, started
  from its stationary distribution.

Draws come from ``numpy.random.default_rng([seed, 15])``: the run's seed, in a stream of
its own (the sensor noise and the model error keep their draws). The current is held
over each control period. Without a current, an error or a disturbance, a run is the
still-water one, bit for bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.currents import CurrentProfile
from models.errors import InvalidRequestError
from planner.simulation.settings import (
    GAUSS_MARKOV_STD,
    GAUSS_MARKOV_TIME_CONSTANT,
    CurrentErrorSpec,
    DisturbanceSpec,
)

__all__ = ["CurrentError", "GaussMarkov", "TrueCurrent"]

#: The stream of the current's draws under a run's seed (the issue that added it).
_STREAM = 15


@dataclass(frozen=True)
class CurrentError:
    """Bounds of the error of the true mean current: ``speed`` [m/s] in ``[0, 5]`` and
    ``direction_deg`` [deg] in ``[0, 180]`` (module docstring)."""

    speed: float = 0.0
    direction_deg: float = 0.0

    @classmethod
    def parse(cls, value: Any) -> CurrentError | None:
        """From ``None``, a :class:`CurrentError` or ``{"speed", "direction_deg"}``."""
        if value is None or isinstance(value, CurrentError):
            return value
        spec = CurrentErrorSpec.parse(value)  # the declared settings (field paths, ranges)
        return cls(spec.speed, spec.direction_deg)


@dataclass(frozen=True)
class GaussMarkov:
    """The slow disturbance: stationary ``std`` [m/s] in ``[0, 2]``, correlation time
    ``time_constant`` [s] in ``[0.1, 1e5]``, ``vertical`` also on the down component."""

    std: float = GAUSS_MARKOV_STD
    time_constant: float = GAUSS_MARKOV_TIME_CONSTANT
    vertical: bool = False

    @classmethod
    def parse(cls, value: Any) -> GaussMarkov | None:
        """From ``None``, a :class:`GaussMarkov` or ``{"std", "time_constant", "vertical"}``."""
        if value is None or isinstance(value, GaussMarkov):
            return value
        spec = DisturbanceSpec.parse(value)  # the declared settings (field paths, ranges)
        return cls(spec.std, spec.time_constant, spec.vertical)

    def sample(self, rng: np.random.Generator, t: np.ndarray) -> np.ndarray:
        """(len(t), 3) one path on the uniform grid ``t`` [s], started stationary."""
        dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
        a = math.exp(-dt / self.time_constant)
        kick = self.std * math.sqrt(max(0.0, 1.0 - a * a))
        n = rng.standard_normal((len(t), 3))
        b = np.empty((len(t), 3))
        b[0] = self.std * n[0]
        for k in range(1, len(t)):
            b[k] = a * b[k - 1] + kick * n[k]
        if not self.vertical:
            b[:, 2] = 0.0
        return b


@dataclass(frozen=True)
class TrueCurrent:
    """The true current of one run (see the module docstring).

    Attributes
    ----------
    mean : CurrentProfile
        ``v_0`` after the error.
    planned : (3,) NED [m/s]
        What the plan (and so the controller) assumed.
    disturbance : GaussMarkov or None
    settings : dict
        JSON-able record of the run's current (for ``Rollout.settings["current"]``).
    """

    mean: CurrentProfile
    planned: np.ndarray
    disturbance: GaussMarkov | None
    seed: int
    settings: dict

    @classmethod
    def of_run(
        cls,
        planned: Any,
        current: Any = None,
        error: Any = None,
        disturbance: Any = None,
        seed: int = 0,
    ) -> TrueCurrent | None:
        """The true current of a run, or None when the water is still everywhere (the
        plan's current, the given one, the error and the disturbance all absent or zero).

        ``planned`` is the plan's current ((3,) or None), ``current`` the run's mean
        current ((3,), a :class:`CurrentProfile` or None for the plan's), ``error`` a
        :class:`CurrentError` or its dict, ``disturbance`` a :class:`GaussMarkov` or its
        dict.
        """
        v_plan = np.zeros(3) if planned is None else np.asarray(planned, dtype=float)
        if isinstance(current, CurrentProfile):
            base = current
        else:
            try:
                base = CurrentProfile.constant(v_plan if current is None else current)
            except (TypeError, ValueError) as exc:
                raise InvalidRequestError(
                    f"current: must be a (3,) NED vector [m/s], got {current!r}",
                    field="current",
                ) from exc
        err = CurrentError.parse(error)
        dist = GaussMarkov.parse(disturbance)
        if (
            base.is_still
            and not np.any(v_plan)
            and not (err and err.speed)
            and not (dist and dist.std)
        ):
            return None
        rng = np.random.default_rng([int(seed), _STREAM])
        mean, drawn = _with_error(base, err, rng)
        settings = {
            "planned": v_plan.tolist(),
            "mean_times": mean.times.tolist(),
            "mean_values": mean.values.tolist(),
            **drawn,
            "disturbance": None
            if dist is None
            else {"std": dist.std, "time_constant": dist.time_constant, "vertical": dist.vertical},
        }
        return cls(mean, v_plan, dist, int(seed), settings)

    def series(self, t: np.ndarray) -> np.ndarray:
        """(len(t), 3) the true current at the control instants ``t`` [s]."""
        v = self.mean.at(np.asarray(t, dtype=float))
        if self.disturbance is not None and self.disturbance.std > 0:
            rng = np.random.default_rng([self.seed, _STREAM, 1])
            v = v + self.disturbance.sample(rng, t)
        return v


def _with_error(
    base: CurrentProfile, err: CurrentError | None, rng: np.random.Generator
) -> tuple[CurrentProfile, dict]:
    """``base`` with its speed and direction errors drawn from ``rng``, and the draws."""
    if err is None or (err.speed == 0.0 and err.direction_deg == 0.0):
        return base, {}
    dv = float(rng.uniform(-err.speed, err.speed))
    dpsi = math.radians(float(rng.uniform(-err.direction_deg, err.direction_deg)))
    values = np.array(base.values)
    if base.is_still:
        heading = float(rng.uniform(0.0, 2.0 * math.pi))
        values[:] = abs(dv) * np.array([math.cos(heading), math.sin(heading), 0.0])
        drawn = {"speed_error": abs(dv), "heading_deg": math.degrees(heading)}
    else:
        c, s = math.cos(dpsi), math.sin(dpsi)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        speed = np.linalg.norm(values, axis=1)
        factor = np.where(speed > 0, np.maximum(speed + dv, 0.0) / np.where(speed > 0, speed, 1), 0)
        values = (values @ Rz.T) * factor[:, None]
        drawn = {"speed_error": dv, "direction_error_deg": math.degrees(dpsi)}
    return CurrentProfile.of(base.times, values), drawn

"""States and joint references in requests: :class:`StartState` and :class:`Reference`.

``q = [x, y, z, roll, pitch, yaw, q_1..q_n]`` [m, rad] (NED position, ZYX Euler angles,
joint angles), ``w = [u, v, w, p, q, r, qd_1..qd_n]`` [m/s, rad/s] (body-frame velocities,
joint rates), ``w_dot`` their derivatives. Decoding checks shapes, finiteness and the
physical ranges of :mod:`planner.requests.common`; the lengths against the robot
(``6 + n``) are checked when the request is prepared.
"""

from __future__ import annotations

import numpy as np
from pydantic import model_validator

from models.declared import HERE, Declared, custom_error, fmt

from .arrays import matrix, vector
from .common import (
    MAX_ACCELERATION,
    MAX_ANGLE,
    MAX_POSITION,
    MAX_RATE,
    MAX_SAMPLES,
    MAX_SPEED,
    MAX_TIME,
    MAX_VECTOR,
    MIN_STEP,
)

__all__ = ["A_BOUNDS", "Q_BOUNDS", "W_BOUNDS", "Reference", "StartState"]

#: Ranges of the entries of ``q``, ``w`` and ``w_dot`` (:data:`~.arrays.Bounds`).
Q_BOUNDS = ((MAX_POSITION, "m"),) * 3 + ((MAX_ANGLE, "rad"),)
W_BOUNDS = ((MAX_SPEED, "m/s"),) * 3 + ((MAX_RATE, "rad/s"),)
A_BOUNDS = ((MAX_ACCELERATION, "m/s^2"),) * 3 + ((MAX_ACCELERATION, "rad/s^2"),)
_Q_RANGE = f"|x|, |y|, |z| <= {MAX_POSITION:g} m, angles within +-{MAX_ANGLE:.4g} rad"
_W_RANGE = f"|u|, |v|, |w| <= {MAX_SPEED:g} m/s, rates within +-{MAX_RATE:g} rad/s"
_A_RANGE = f"each within +-{MAX_ACCELERATION:g} m/s^2 or rad/s^2"

Coordinates = vector(
    MAX_VECTOR,
    description=f"[x, y, z, roll, pitch, yaw, q_1..q_n] [m, rad]; {_Q_RANGE}.",
    bounds=Q_BOUNDS,
)
Velocities = vector(
    MAX_VECTOR,
    description=f"[u, v, w, p, q, r, qd_1..qd_n] [m/s, rad/s]; {_W_RANGE}.",
    bounds=W_BOUNDS,
)
Times = vector(
    MAX_SAMPLES,
    min_rows=2,
    description=f"Sample times [s], increasing by at least {MIN_STEP:g} s, within "
    f"+-{MAX_TIME:g} s.",
    bounds=((MAX_TIME, "s"),),
)
QRows = matrix(
    MAX_SAMPLES,
    max_cols=MAX_VECTOR,
    description=f"q, (K, 6+n) [m, rad]; {_Q_RANGE}.",
    bounds=Q_BOUNDS,
)
WRows = matrix(
    MAX_SAMPLES,
    max_cols=MAX_VECTOR,
    description=f"w, (K, 6+n) [m/s, rad/s]; {_W_RANGE}.",
    bounds=W_BOUNDS,
)
ARows = matrix(
    MAX_SAMPLES,
    max_cols=MAX_VECTOR,
    description=f"w_dot, (K, 6+n) [m/s^2, rad/s^2]; {_A_RANGE}.",
    bounds=A_BOUNDS,
)


class StartState(Declared):
    """Start state; the robot's ``home_q`` at rest by default."""

    q: Coordinates
    w: Velocities = None

    def as_dict(self) -> dict[str, np.ndarray]:
        """``{"q": ..., "w": ...}`` (``w`` only when given)."""
        return {k: getattr(self, k) for k in ("q", "w") if getattr(self, k) is not None}


class Reference(Declared):
    """A joint reference ``(t, q, w, w_dot)`` of K samples."""

    t: Times
    q: QRows
    w: WRows
    w_dot: ARows

    @model_validator(mode="after")
    def _shapes(self) -> Reference:
        steps = np.diff(self.t)
        if np.any(steps <= 0.0):
            k = int(np.nonzero(steps <= 0.0)[0][0])
            raise custom_error(f"{HERE}.t must be strictly increasing (t[{k + 1}] <= t[{k}])", ".t")
        if np.any(steps < MIN_STEP):
            k = int(np.nonzero(steps < MIN_STEP)[0][0])
            raise custom_error(
                f"{HERE}.t[{k + 1}] - t[{k}] = {fmt(float(steps[k]))} s; samples must be at "
                f"least {fmt(MIN_STEP)} s apart",
                f".t[{k + 1}]",
            )
        for key in ("q", "w", "w_dot"):
            rows = getattr(self, key).shape[0]
            if rows != self.t.size:
                raise custom_error(
                    f"{HERE}.{key} has {rows} rows but {HERE}.t has {self.t.size}", f".{key}"
                )
        if not self.q.shape == self.w.shape == self.w_dot.shape:
            raise custom_error(f"{HERE}.q, .w and .w_dot must have the same shape")
        return self

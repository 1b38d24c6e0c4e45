"""The allocation matrix and the fault schedule of a robot's actuators.

Actuators ``F`` (length ``p``) are the thrusters in robot-file order, then one motor per
joint, and ``tau = E F`` with ``E`` of shape ``(6 + n) x p``::

    E = [[T, 0],      T (6, p_t): body-frame force and moment about the body origin
         [0, I]]      of each thruster per newton: [d_i; r_i x d_i]

A fault schedule is a list of ``(actuator, time_s)`` (0-based index or name); from that
time on the actuator gives zero force. A mask is a 0/1 vector over actuators
(1 = healthy).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from models.errors import InvalidRequestError, UnknownNameError

__all__ = [
    "actuator_index",
    "allocation_matrix",
    "fault_mask",
    "normalize_faults",
    "thruster_matrix",
]


def thruster_matrix(
    positions: Iterable[np.ndarray], directions: Iterable[np.ndarray]
) -> np.ndarray:
    """``T`` (6, p_t): columns ``[d_i; r_i x d_i]`` for thruster positions ``r_i`` [m] and
    unit directions ``d_i`` in the body frame (force [N] and moment [N m] per newton)."""
    cols = [np.concatenate([d, np.cross(r, d)]) for r, d in zip(positions, directions)]
    return np.array(cols).T.reshape(6, -1)


def allocation_matrix(T: np.ndarray, n_joints: int) -> np.ndarray:
    """``E`` ((6+n) x (p_t+n)) from the thruster matrix ``T`` (6, p_t) and ``n`` joint motors."""
    pt = T.shape[1]
    E = np.zeros((6 + n_joints, pt + n_joints))
    E[:6, :pt] = T
    E[6:, pt:] = np.eye(n_joints)
    return E


def actuator_index(
    actuator: int | str, names: Sequence[str], *, robot: str, field: str = "actuator"
) -> int:
    """Index of an actuator given by 0-based index or by name (one of ``names``, the
    actuator names of robot ``robot``)."""
    if isinstance(actuator, bool):
        raise InvalidRequestError(f"{field}: must be an index or a name", field=field)
    if isinstance(actuator, int | np.integer):
        if not 0 <= int(actuator) < len(names):
            raise InvalidRequestError(
                f"{field}: actuator index {actuator} out of range [0, {len(names) - 1}] "
                f"for robot {robot!r}",
                field=field,
            )
        return int(actuator)
    if isinstance(actuator, str):
        if actuator not in names:
            raise UnknownNameError(
                f"{field}: unknown actuator {actuator!r}; robot {robot!r} has {list(names)}",
                field=field,
            )
        return list(names).index(actuator)
    raise InvalidRequestError(
        f"{field}: must be an actuator index or name, got {actuator!r}", field=field
    )


def normalize_faults(
    faults: Any, names: Sequence[str], *, robot: str
) -> tuple[tuple[int, float], ...]:
    """Validate a fault schedule into ``((index, time_s), ...)`` sorted by time.

    Accepts ``[(actuator, time), ...]`` or ``[{"actuator": ..., "time": ...}, ...]``;
    ``None`` is no fault. ``names`` are the actuator names of robot ``robot``.
    """
    if faults is None:
        return ()
    out = []
    for i, item in enumerate(faults):
        fld = f"faults[{i}]"
        if isinstance(item, Mapping):
            unknown = set(item) - {"actuator", "time"}
            if unknown:
                raise InvalidRequestError(
                    f"{fld}: unknown key {sorted(unknown)[0]!r}; allowed: actuator, time",
                    field=fld,
                )
            if "actuator" not in item:
                raise InvalidRequestError(f"{fld}.actuator: is required", field=f"{fld}.actuator")
            act, t = item["actuator"], item.get("time", 0.0)
        else:
            try:
                act, t = item
            except (TypeError, ValueError):
                raise InvalidRequestError(
                    f"{fld}: must be (actuator, time_s), got {item!r}", field=fld
                ) from None
        idx = actuator_index(act, names, robot=robot, field=f"{fld}.actuator")
        if (
            isinstance(t, bool)
            or not isinstance(t, int | float | np.floating)
            or not (math.isfinite(float(t)) and float(t) >= 0.0)
        ):
            raise InvalidRequestError(
                f"{fld}.time: must be a finite time >= 0 s, got {t!r}", field=f"{fld}.time"
            )
        out.append((idx, float(t)))
    return tuple(sorted(out, key=lambda f: (f[1], f[0])))


def fault_mask(
    faults: Sequence[tuple[int, float]], n_actuators: int, t: float | np.ndarray
) -> np.ndarray:
    """0/1 health mask over ``n_actuators`` at time(s) ``t`` [s]: (p,) or (len(t), p).

    ``faults`` is a normalised schedule (:func:`normalize_faults`); an actuator is failed
    (0) from its fault time on (``t >= time``).
    """
    tt = np.atleast_1d(np.asarray(t, dtype=float))
    mask = np.ones((tt.size, n_actuators))
    for idx, tf in faults:
        mask[tt >= tf, idx] = 0.0
    return mask[0] if np.ndim(t) == 0 else mask

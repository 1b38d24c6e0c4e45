"""Controller gains: defaults per generalised coordinate, validation of a request's gains,
and the saturation constants ``C_i`` of the paper's eq. (33)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from models.declared import unknown_key
from models.errors import InvalidRequestError
from models.robot import Robot

__all__ = ["default_gains", "resolve_gains", "saturation_constants"]


def default_gains(robot: Robot, controller: str = "computed-torque") -> dict[str, np.ndarray]:
    """Default gains per generalised coordinate.

    Natural frequency ``omega_n`` = 1.5 rad/s for the vehicle's translation, 3 rad/s for
    its rotation, 6 rad/s for the joints.

    ``"computed-torque"``: critically damped PD, ``k_p = omega_n^2`` [1/s^2],
    ``k_d = 2 omega_n`` [1/s], ``k_i = 0``.

    ``"saturation"``: the error dynamics ``e^(3) + K1 e'' + K2 e' + K3 e = 0`` (eq. 36,
    whose OCR drops the ``e^(3)`` term) get a triple real pole at ``-omega_n``,
    ``(s + omega_n)^3``: ``k_1 = 3 omega_n`` [1/s], ``k_2 = 3 omega_n^2`` [1/s^2],
    ``k_3 = omega_n^3`` [1/s^3] (Hurwitz: all > 0 and ``k_1 k_2 > k_3``, here
    ``9 omega_n^3 > omega_n^3``; "positive gains" alone, as the paper says, is not
    enough), and ``k_sat = 1`` (dimensionless scale of the saturation weights, see
    :func:`saturation_constants`).
    """
    wn = np.concatenate([np.full(3, 1.5), np.full(3, 3.0), np.full(robot.n_joints, 6.0)])
    if controller == "saturation":
        return {
            "k_1": 3.0 * wn,
            "k_2": 3.0 * wn**2,
            "k_3": wn**3,
            "k_sat": np.array(1.0),
        }
    return {"k_p": wn**2, "k_d": 2.0 * wn, "k_i": np.zeros(robot.n_dof)}


def saturation_constants(limits: np.ndarray, k_sat: float) -> np.ndarray:
    """The constants ``C_i`` of eq. (33) from a dimensionless scale ``k_sat > 0``.

    ``C_i = 1 / (k_sat r_i^2)`` with ``r_i = (F_max - F_min) / 2`` the half range
    [N or N m]. With ``x = (F - mid) / r`` in ``(-1, 1)`` the weight of eq. (35) becomes
    dimensionless and the same function for every actuator::

        hbar_i = 1 + |dH/dF_i| = 1 + 4 k_sat |x| / (1 - x^2)^2

    (``k_sat = 1``: 4.6 at half range, 26 at 80 %, 100 at 90 %). ``C_i = 1`` (no
    normalisation) would leave ``hbar ~ 1`` until within ~1 N of a 400 N limit.
    """
    lim = np.asarray(limits, dtype=np.float64)
    r = 0.5 * (lim[:, 1] - lim[:, 0])
    return 1.0 / (k_sat * r**2)


def resolve_gains(
    robot: Robot, gains: Mapping | None, controller: str = "computed-torque"
) -> dict[str, np.ndarray]:
    """:func:`default_gains` overridden by a request's ``gains`` (scalars or (6+n,) arrays).

    Raises
    ------
    InvalidRequestError
        Not a dict, a key the controller does not have, a negative or non-finite value, a
        wrong length, or (saturation law) gains whose ``s^3 + k_1 s^2 + k_2 s + k_3`` is
        not Hurwitz.
    """
    out = default_gains(robot, controller)
    if gains is None:
        return out
    allowed = ", ".join(out)
    if not isinstance(gains, Mapping):
        raise InvalidRequestError(f"gains: must be a dict with {allowed}", field="gains")
    for key, val in gains.items():
        if key not in out:
            raise InvalidRequestError(
                f"{unknown_key(f'gains.{key}', out)} (controller {controller!r})",
                field=f"gains.{key}",
            )
        shape = () if key == "k_sat" else (robot.n_dof,)
        try:
            arr = np.broadcast_to(np.asarray(val, dtype=float), shape).copy()
        except (TypeError, ValueError):
            raise InvalidRequestError(
                f"gains.{key}: must be a number or {robot.n_dof} numbers, got {val!r}",
                field=f"gains.{key}",
            ) from None
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            what = "a scalar" if key == "k_sat" else f"scalar or {robot.n_dof} values"
            raise InvalidRequestError(
                f"gains.{key}: must be >= 0 ({what}), got {val!r}",
                field=f"gains.{key}",
            )
        out[key] = arr
    if controller == "saturation":
        k1, k2, k3 = out["k_1"], out["k_2"], out["k_3"]
        bad = ~((k1 > 0) & (k2 > 0) & (k3 > 0) & (k1 * k2 > k3))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InvalidRequestError(
                f"gains: s^3 + k_1 s^2 + k_2 s + k_3 must be Hurwitz (all > 0 and "
                f"k_1 k_2 > k_3); coordinate {i} has k_1 = {k1[i]:g}, k_2 = {k2[i]:g}, "
                f"k_3 = {k3[i]:g}",
                field="gains",
            )
    return out

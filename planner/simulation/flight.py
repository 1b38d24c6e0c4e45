"""One flight of a closed loop: the control periods stepped one after another.

Per period ``k``: the measurement ``y_k = [q_k, w_k] + noise_k``, the re-planner's look
at it (unforeseen faults), the controller's command from it, and the plant's period
``x_k+1 = plant_period(x_k, F_cmd,k, masks_k[, v_c,k])`` (``n_sub`` RK4 steps). What
the loop records of it is :class:`Flight`; :class:`~planner.simulation.loop.ClosedLoop`
turns that into a :class:`~planner.simulation.rollout.Rollout`.
"""

from __future__ import annotations

from typing import NamedTuple

import casadi as ca
import numpy as np

from planner.simulation.control import Controller
from planner.simulation.replanning import Replanner

__all__ = ["Flight", "fly"]


class Flight(NamedTuple):
    """What the loop recorded: plant states (K+1, 2 (6+n) + n_s), commands (K, p),
    controller outputs (K, 6+n), unmet demand (K,) and the count of each step status."""

    X: np.ndarray
    F_cmd: np.ndarray
    tau: np.ndarray
    unmet: np.ndarray
    statuses: dict[str, int]


def fly(
    period: ca.Function,
    controller: Controller,
    x0: np.ndarray,
    meas_noise: np.ndarray,
    ctrl_masks: np.ndarray,
    plant_masks: np.ndarray,
    replanner: Replanner | None = None,
    currents: np.ndarray | None = None,
) -> Flight:
    """Run the loop from ``x0`` for ``K = len(meas_noise)`` control periods.

    ``period`` is the plant's ``plant_period`` Function (``plant_period_in_current`` with
    ``currents``); ``meas_noise`` (K, 2 (6+n)) is added to the true ``[q, w]``;
    ``ctrl_masks`` (K, p) is the health mask the controller knows, ``plant_masks``
    (K, n_sub, p) the one the plant enforces per RK4 step (``currents`` (K, 3): the true
    current per period). A non-finite plant state stops the loop: the rest of the record
    is NaN (``diverged`` in the metrics). ``replanner`` (unforeseen faults) sees every
    measurement before the command.
    """
    K, nd, p = meas_noise.shape[0], meas_noise.shape[1] // 2, ctrl_masks.shape[1]
    X = np.empty((K + 1, x0.size))
    X[0] = x0
    F_cmd = np.empty((K, p))
    tau = np.empty((K, nd))
    unmet = np.full(K, np.nan)
    statuses: dict[str, int] = {}
    x = x0
    for k in range(K):
        y = x[: 2 * nd] + meas_noise[k]
        if replanner is not None:
            replanner.step(k, y)
        cmd = controller.command(k, y, ctrl_masks[k])
        statuses[cmd.status] = statuses.get(cmd.status, 0) + 1
        unmet[k] = cmd.unmet
        extra = () if currents is None else (currents[k],)
        x = np.asarray(period(x, cmd.F, plant_masks[k].T, *extra)).ravel()
        F_cmd[k], tau[k] = cmd.F, cmd.tau
        if not np.all(np.isfinite(x)):
            X[k + 1 :] = np.nan
            F_cmd[k + 1 :] = np.nan
            tau[k + 1 :] = np.nan
            break
        X[k + 1] = x
    return Flight(X, F_cmd, tau, unmet, statuses)

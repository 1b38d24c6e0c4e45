"""Why a trajectory request cannot be met: authority pre-checks and violation reports.

Two tools, both turning numbers into a sentence that names a constraint, an actuator
or coordinate, and a time:

* :func:`check_authority` -- before solving: if the healthy actuators of some interval
  span fewer than ``6 + n`` generalised directions (``rank E[:, healthy] < 6 + n``), no
  trajectory can be controlled there; the unactuated direction is the left null vector
  of ``E[:, healthy]``.
* :func:`violations` -- after a failed solve: the constraint rows furthest outside their
  bounds at the returned point, converted back to physical units, with the actuators
  sitting at a bound at that time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.dynamics import Dynamics
from models.errors import InfeasibleProblemError
from models.robot import Robot
from problems.allocation.holding import HoldingLoad, check_current_authority
from problems.trajectory.bounds import heading_band as band_of
from problems.trajectory.layout import NLPLayout

__all__ = ["Violation", "check_authority", "check_request_authority", "describe", "violations"]

_GROUPS = {
    "id": ("dynamics residual (inverse dynamics - E F)", "N or N m"),
    "id_mid": ("dynamics residual at the interval midpoint", "N or N m"),
    "ee": ("end-effector distance to the reference", "m"),
    "clear": ("clearance", "m"),
    "defect_q": ("integration defect of q", "m or rad"),
    "defect_w": (
        "velocity defect (the accelerations this motion needs are out of reach)",
        "m/s or rad/s",
    ),
    "interp_q": ("midpoint interpolation of q", "m or rad"),
    "interp_w": ("midpoint interpolation of w", "m/s or rad/s"),
    "rate": ("thrust rate limit", "N/s or N m/s"),
}


def _direction(u: np.ndarray, names: list[str]) -> str:
    u = u / np.max(np.abs(u))
    parts = [f"{names[i]} {u[i]:+.2f}" for i in np.argsort(-np.abs(u)) if abs(u[i]) > 0.1]
    return "[" + ", ".join(parts) + "]"


def check_request_authority(
    dyn: Dynamics,
    q0: np.ndarray,
    masks: np.ndarray,
    t: np.ndarray,
    limits: np.ndarray | None = None,
    current: np.ndarray | None = None,
    reserve: float = 0.0,
    heading_band: float = math.pi,
    heading_center: float | None = None,
) -> HoldingLoad | None:
    """What every method checks before it plans: :func:`check_authority` for the fault
    sets of ``masks``, then, in a current (``current`` (3,) NED [m/s], not None and not
    zero), :func:`~problems.allocation.holding.check_current_authority` (station keeping
    within ``limits`` less ``reserve``, over the ``heading_band`` around the NLP's band
    centre: ``heading_center``'s equivalent nearest the start yaw, or the start yaw).

    Returns the station-keeping load (None in still water); raises
    :class:`~models.errors.InfeasibleProblemError` naming what is lost.
    """
    check_authority(dyn.robot, masks, t)
    if current is None or not np.any(current):
        return None
    q_band = np.array(q0, dtype=float)
    q_band[5] = band_of(float(q0[5]), heading_center, heading_band).center
    return check_current_authority(dyn, q_band, current, masks, t, limits, reserve, heading_band)


def check_authority(robot: Robot, masks: np.ndarray, t: np.ndarray) -> None:
    """Raise if the healthy actuators of some interval cannot span every direction.

    Parameters
    ----------
    masks
        (N, p) 0/1 health per interval.
    t
        (N+1,) node times [s].

    Raises
    ------
    InfeasibleProblemError
        Naming the unactuated generalised direction, the failed actuators and the first
        time it happens (``field="faults"``).
    """
    E = np.asarray(robot.allocation_matrix, dtype=float)
    n = E.shape[0]
    dof = ["surge", "sway", "heave", "roll", "pitch", "yaw", *robot.dof_names[6:]]
    seen: dict[bytes, bool] = {}
    for k in range(masks.shape[0]):
        key = (masks[k] > 0.5).tobytes()
        if key in seen:
            continue
        on = masks[k] > 0.5
        Eh = E[:, on]
        U, s, _ = np.linalg.svd(Eh, full_matrices=True)
        tol = max(E.shape) * np.finfo(float).eps * (s[0] if s.size else 1.0) * 1e3
        rank = int(np.sum(s > tol)) if s.size else 0
        seen[key] = rank == n
        if rank < n:
            failed = [robot.actuator_names[j] for j in np.flatnonzero(~on)]
            raise InfeasibleProblemError(
                f"faults leave no actuator authority in the direction "
                f"{_direction(U[:, rank], dof)} from t = {t[k]:.3f} s (the interval "
                f"[{t[k]:.3f}, {t[k + 1]:.3f}] s and on; failed: "
                f"{', '.join(failed)}): rank of the allocation matrix over the healthy "
                f"actuators is {rank} < {n}",
                field="faults",
            )


@dataclass(frozen=True)
class Violation:
    """One constraint row outside its bounds.

    ``amount`` is in physical units (``unit``), ``scaled`` is what the solver saw.
    """

    group: str
    index: int  # node or interval
    component: str  # coordinate, axis or actuator name
    time: float
    amount: float
    unit: str
    scaled: float
    saturated: tuple[str, ...] = ()

    def text(self) -> str:
        what = _GROUPS.get(self.group, (self.group, ""))[0]
        if self.group == "clear":
            s = f"collision {self.component}: {self.amount:.4g} m inside the clearance at "
            s += f"t = {self.time:.3f} s"
        else:
            s = f"{what} in {self.component} of {self.amount:.4g} {self.unit} at "
            s += f"t = {self.time:.3f} s"
        if self.saturated:
            s += f" (actuators at a bound then: {', '.join(self.saturated)})"
        return s


def _saturated(robot: Robot, F: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[str, ...]:
    out = []
    span = np.maximum(hi - lo, 1e-9)
    for j, name in enumerate(robot.actuator_names):
        if hi[j] - lo[j] <= 1e-12:
            continue  # failed (fixed at 0)
        if F[j] >= hi[j] - 1e-3 * span[j]:
            out.append(f"{name} at {hi[j]:+.0f}")
        elif F[j] <= lo[j] + 1e-3 * span[j]:
            out.append(f"{name} at {lo[j]:+.0f}")
    return tuple(out)


def violations(
    robot: Robot,
    layout: NLPLayout,
    t: np.ndarray,
    g: np.ndarray,
    lbg: np.ndarray,
    ubg: np.ndarray,
    F_nodes: np.ndarray,
    F_lo: np.ndarray,
    F_hi: np.ndarray,
    tau_scale: np.ndarray,
    F_scale: np.ndarray,
    clearance_names: tuple[str, ...] | list[str] = (),
    threshold: float = 1e-6,
    limit: int = 5,
) -> list[Violation]:
    """The ``limit`` rows of ``g`` furthest outside ``[lbg, ubg]`` (scaled), worst first.

    ``F_nodes, F_lo, F_hi`` are (N+1, p) node forces and bounds [N, N m] (to name the
    saturated actuators at the time of a dynamics violation).
    """
    over = np.maximum(g - ubg, 0.0) + np.maximum(lbg - g, 0.0)
    over[~np.isfinite(over)] = 0.0
    if not over.size or over.max() <= threshold:
        return []  # the common case: no labels needed (17 ms for 200 intervals)
    rows = np.argsort(-over)
    labels = layout.row_labels()
    h = float(t[1] - t[0])
    dof = list(robot.dof_names)
    out: list[Violation] = []
    used: set[tuple[str, int]] = set()
    for r in rows:
        if over[r] <= threshold or len(out) >= limit:
            break
        group, k, j = labels[int(r)]
        if (group, k) in used:
            continue
        used.add((group, k))
        unit = _GROUPS.get(group, ("", ""))[1]
        time = float(t[k])
        # actuators at a bound at that time (node k, or the interval's end node)
        kk = k if group in ("id", "ee", "clear") else min(k + 1, F_nodes.shape[0] - 1)
        sat = _saturated(robot, F_nodes[kk], F_lo[kk], F_hi[kk])
        if group in ("id", "id_mid"):
            amount = over[r] * tau_scale[j]
            comp = dof[j]
            if group == "id_mid":
                time += 0.5 * h
            unit = "N m" if j >= 3 else "N"
        elif group == "ee":
            amount, comp = over[r], "x, y, z"
        elif group == "clear":
            amount, comp = over[r], clearance_names[j] if clearance_names else str(j)
        elif group == "rate":
            amount, comp = over[r] * F_scale[j] / h, robot.actuator_names[j]
        else:
            amount, comp = over[r], dof[j]
        out.append(Violation(group, int(k), comp, time, float(amount), unit, float(over[r]), sat))
    return out


def describe(items: list[Violation], max_items: int = 3) -> str:
    """One sentence listing the worst violations."""
    if not items:
        return "no constraint is violated at the returned point"
    return "; ".join(v.text() for v in items[:max_items])

"""What the allocation QP returns: one step (:class:`AllocationResult`) or a whole
sequence (:class:`AllocationTrajectory`, with its timing and count summary)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["AllocationResult", "AllocationTrajectory", "Step", "trajectory_stats"]


@dataclass(frozen=True)
class AllocationResult:
    """One allocation step.

    Attributes
    ----------
    F
        (p,) actuator forces [N or N m], always inside the effective bounds (failed
        actuators exactly 0).
    tau_achieved
        (m,) ``E F``.
    unmet
        (m,) ``tau - E F``: the part of the demand not produced (the slack).
    status
        ``"optimal"``, ``"optimal_inaccurate"``, ``"max_iter"``, ``"clipped"``
        (closed form with clipping: equality possibly broken) or ``"failed"`` (the
        solver gave no usable point; ``F`` is the clipped closed form).
    iterations
        Solver iterations (0 for the closed form).
    solve_time
        Wall time of the whole ``solve`` call [s].
    active_bounds
        Indices of healthy actuators at a bound (limit or rate window).
    saturated
        True if a healthy actuator is at one of its actuator limits ``F_min``/``F_max``.
    clipped
        Largest correction [N or N m] applied to bring the solver's point inside the
        bounds (solver tolerance; 0 when none was needed).
    scale
        ``alpha``: the fraction of ``tau`` aimed at (1 in slack mode).
    backend
        Name of the backend that produced it.
    message
        The solver's own status text.
    """

    F: NDArray[np.float64]
    tau_achieved: NDArray[np.float64]
    unmet: NDArray[np.float64]
    status: str
    iterations: int
    solve_time: float
    active_bounds: NDArray[np.intp]
    saturated: bool
    clipped: float
    scale: float
    backend: str
    message: str = ""

    def is_optimal(self) -> bool:
        """True if the solver reported an optimal point (to its tolerance)."""
        return self.status == "optimal"

    @property
    def unmet_norm(self) -> float:
        """Euclidean norm of ``unmet`` [mixed N / N m]."""
        return float(np.linalg.norm(self.unmet))


@dataclass(frozen=True)
class AllocationTrajectory:
    """Allocation over a sequence of steps (:meth:`AllocationQP.solve_trajectory`).

    Attributes
    ----------
    F
        (N, p) actuator forces.
    unmet
        (N, m) ``tau - E F`` per step.
    tau_achieved
        (N, m) ``E F``.
    status
        (N,) status strings (see :class:`AllocationResult`).
    iterations
        (N,) solver iterations.
    solve_time
        (N,) wall time per step [s].
    scale
        (N,) ``alpha`` per step.
    clipped
        (N,) clipping magnitude per step.
    saturated
        (N,) whether a healthy actuator was at a limit.
    """

    F: NDArray[np.float64]
    unmet: NDArray[np.float64]
    tau_achieved: NDArray[np.float64]
    status: tuple[str, ...]
    iterations: NDArray[np.int64]
    solve_time: NDArray[np.float64]
    scale: NDArray[np.float64]
    clipped: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    backend: str = ""
    stats: dict[str, Any] = field(default_factory=dict)

    def all_optimal(self) -> bool:
        """True if every step was solved to optimality."""
        return all(s == "optimal" for s in self.status)


def trajectory_stats(
    times: NDArray[np.float64],
    status: Sequence[str],
    unmet: NDArray[np.float64],
    clipped: NDArray[np.float64],
    iterations: NDArray[np.int64],
) -> dict[str, Any]:
    """Summary of a sequence: step count, median/max time per step [us], total [s],
    optimal and failed steps, largest ``|unmet|`` and clipping, mean iterations."""
    N = len(status)
    return {
        "steps": N,
        "median_us": float(np.median(times) * 1e6) if N else 0.0,
        "max_us": float(np.max(times) * 1e6) if N else 0.0,
        "total_s": float(np.sum(times)),
        "optimal_steps": sum(s == "optimal" for s in status),
        "failed_steps": sum(s == "failed" for s in status),
        "max_unmet": float(np.max(np.abs(unmet))) if N else 0.0,
        "max_clip": float(np.max(clipped)) if N else 0.0,
        "mean_iterations": float(np.mean(iterations)) if N else 0.0,
    }


class Step(NamedTuple):
    """One allocated step, before it is frozen into an :class:`AllocationResult`."""

    F: NDArray[np.float64]
    tau_achieved: NDArray[np.float64]
    unmet: NDArray[np.float64]
    status: str
    iterations: int
    active: NDArray[np.bool_]
    saturated: bool
    clipped: float
    scale: float
    message: str

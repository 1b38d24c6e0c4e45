"""What ``udmp-nlp`` does differently when it re-plans (:func:`planner.replan`).

Horizon: length classes
-----------------------
A re-plan covers the rest of the task, ``t_now .. T``, a horizon that shrinks as the task
goes on. Every ``N`` is its own assembled NLP (the compiled stage functions are shared by
every ``N``, see :mod:`problems.trajectory.build`, but assembling a new ``N`` and making
its IPOPT instance costs 0.15-0.3 s and memory). A re-plan therefore picks ``N`` from a
few **length classes**, :data:`HORIZON_CLASSES` (8 to 200, about sqrt(2) apart): the
smallest whose step is **not coarser than the previous plan's** (5 % allowed), so the
re-plan resolves the task at least as finely as the plan it replaces. Each class is
assembled once per process and then re-used by every re-plan, whatever ``t_now``. The
paper's ramped square planned at ``N = 200`` and re-planned at 4, 6 or 8 s lands on
``N = 140``, ``100`` and ``70``. Fixing or padding the elapsed part of a full-length NLP
instead would keep one build but pay for the whole horizon at every iteration (IPOPT's
sparse factorisation, about 90 % of a solve, grows with ``N``): twice the work at
mid-task.

Why never coarser: the ramped square's reference (a Fourier series to 3 Hz) carries its
acceleration up to that frequency, and the trapezoidal rule needs about five nodes per
period of it; below that the plan's accelerations alternate from node to node and its
objective grows (full plans: 16.3 at ``N = 200``, 25.3 at 100, 72.8 at 50). The classes
used to be 8, 16, 25, 50, 100, 200, picked nearest in ratio (up to 1.4x coarser): a plan
made at ``N = 100`` and re-planned at 4.0 s with T1 + T5 failed got ``N = 50``, 299 IPOPT
iterations (5.6 s) and an objective of 112 (11 times that of the same re-plan of an
``N = 200`` plan); now ``N = 70``: see the measurements in the README.

Warm start: primal only, thrust re-allocated
--------------------------------------------
The previous plan's joint trajectory (in task time, so no shift is needed: the solver
resamples it onto the new grid; node 0 is the measured state, fixed by its bounds) with
its thrust **re-allocated** for the new faults: the generalised forces of the previous
trajectory (inverse dynamics at its nodes, in the request's current) allocated by the
allocation QP over the actuators healthy at each node, within ``1 - thrust_reserve`` of
their limits. Without the re-allocation the failed thrusters' share is simply missing
from the start point.

Measured on paper-uvms, ramped square planned at ``N = 200`` without faults, re-planned
at 4, 6 and 8 s with T1 + T5 failed and the state perturbed (2 cm, 5 cm/s, 1 deg),
``N = 100`` (IPOPT iterations; 2-core machine): cold start from the kinematic guess
31-35 (26-28 at ``tol = 1e-4``, up to 59 at 8 s); the previous plan as is 32-46; with
its thrust re-allocated 18-20 with the settings below, against 22-51 with IPOPT's
defaults. A **dual** warm start did not help: the previous solution's multipliers,
moved onto the new grid, gave 34-76 iterations, because the faults change the active
set (the failed thrusters' bounds, the others' reserve bounds, the ball rows). Even the
exact tail of the previous solution, unperturbed and without new faults, needs 7
iterations primal-dual, and more as soon as the catch-up band differs. Measured again at
issue 31 with the multipliers shifted in time onto the re-plan's grid
(:class:`problems.trajectory.ShiftedStart`: node quantities scaled by the step ratio,
defect rows at the interval midpoints), same states at 6 s: 21-35 iterations (warm
``mu_init`` 1e-3 to 1e-5, bound pushes 1e-6 to 1e-3) against 17-21 for the primal start,
at objectives within 0.1 %. Neither IPOPT's acceptable termination at a feasible point
(``acceptable_constr_viol_tol`` 1e-6, ``acceptable_tol`` 1e-3) nor a looser ``tol``
(1e-3), nor the thrust at the centre of its bounds (which helps cold plans) took fewer
iterations; a coarser length class (70 intervals at 6 s) took 16-27 at a 16 % higher
objective. So a re-plan warm-starts the primal only (``benchmarks/nlp.py --sections
replan`` measures every route).

Solver settings of a re-plan (where the request's options do not set them):
``tol = 1e-4`` (IPOPT's scaled optimality; the constraint tolerance stays 1e-6, so the
plan is as feasible as any other: the objective moved by < 0.05 %), and from a warm
start the ``"monotone"`` barrier update with ``mu_init = bound_push = 1e-3`` (the
adaptive update picks a barrier parameter near 1e-6 from the warm point's
complementarity and then crawls with step sizes of 1e-2). The heading band stays
centred where the first plan put it (``heading_center``): re-centred on the present
heading it would let the vehicle turn further than the mission allowed, and changes the
optimum (the ramped square's plan sits on the -45 deg edge at 8.8 s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from problems.allocation import AllocationQP, bounded_backend

__all__ = [
    "HORIZON_CLASSES",
    "REPLAN_SETTINGS",
    "WARM_REPLAN_SETTINGS",
    "horizon_intervals",
    "reallocated_start",
]

#: Re-plan horizons ``N`` (intervals), each assembled once per process.
HORIZON_CLASSES = (8, 12, 16, 25, 35, 50, 70, 100, 140, 200)
#: A re-plan's step may exceed the previous plan's by this share (so that 6.5 s left of
#: a 12.5 s plan at ``N = 200`` takes 100 intervals, not 200).
_COARSER = 0.05
#: Settings of every re-plan (unless the request sets them).
REPLAN_SETTINGS: dict[str, Any] = {"tol": 1e-4}
#: Settings of a re-plan from a primal warm start (unless the request sets them).
WARM_REPLAN_SETTINGS: dict[str, Any] = {
    "mu_strategy": "monotone",
    "mu_init": 1e-3,
    "bound_push": 1e-3,
}


def horizon_intervals(span: float, step: float) -> int:
    """The smallest length class (:data:`HORIZON_CLASSES`) whose step ``span / N`` is at
    most ``step`` (5 % allowed); the largest class when none is that fine.

    Parameters
    ----------
    span
        The re-plan's horizon [s], ``> 0``.
    step
        The previous plan's grid step [s], ``> 0``.

    Examples
    --------
    >>> horizon_intervals(6.5, 12.5 / 200)   # 104 steps of the previous plan's size
    100
    >>> horizon_intervals(8.5, 12.5 / 200)   # 136
    140
    >>> horizon_intervals(8.3, 12.5 / 100)   # 66.4
    70
    """
    wanted = span / (step * (1.0 + _COARSER))
    return next((n for n in HORIZON_CLASSES if n >= wanted), HORIZON_CLASSES[-1])


def reallocated_start(
    previous: Any,
    robot: Robot,
    dyn: Dynamics,
    faults: Any,
    t_from: float,
    reserve: float,
    current: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The previous plan from ``t_from`` [s] on as a primal start ``{t, q, w, w_dot, F}``
    with its thrust re-allocated for ``faults`` (see the module notes).

    Parameters
    ----------
    previous
        A :class:`~planner.Plan` (task time).
    faults
        ``((actuator index, time [s]), ...)`` of the re-plan.
    t_from
        The re-plan's start [s]; the node before it is kept so that interpolation covers
        it.
    reserve
        The thrust reserve (share of each limit left free), ``[0, 0.9]``.
    current
        (3,) water velocity, NED [m/s], or None (still water): the generalised forces are
        those of the previous trajectory in this current, as the NLP's rows have them.

    Returns
    -------
    dict
        Node arrays (``F`` at the nodes, ``(K, p)``) in task time.
    """
    t = np.asarray(previous.t, dtype=float)
    k0 = max(0, int(np.searchsorted(t, t_from, side="right")) - 1)
    t = t[k0:]
    q, w, w_dot = (np.asarray(getattr(previous, k), dtype=float)[k0:] for k in ("q", "w", "w_dot"))
    tau = np.atleast_2d(dyn.inverse_dynamics(q, w, w_dot, current=current))  # (K, 6+n)
    masks = np.atleast_2d(robot.fault_mask(faults, t))  # (K, p)
    backend = bounded_backend()
    limits = (1.0 - reserve) * np.asarray(robot.actuator_limits, dtype=float)
    qp = AllocationQP(robot.allocation_matrix, limits, backend=backend)
    F = np.asarray(qp.solve_trajectory(tau, masks).F)
    return {"t": t, "q": q, "w": w, "w_dot": w_dot, "F": F}

"""Dynamic feasibility of a given joint reference: required thrust against the limits.

For each sample ``k`` of a reference ``(t, q, w, w_dot)`` (e.g. from another planner):

1. generalised forces by inverse dynamics, ``tau_k = M(q_k) w_dot_k + C w_k + D w_k + G``
   [N, N m] (:meth:`models.Dynamics.inverse_dynamics`; in the environment's ocean current
   when it gives one: hydrodynamic terms at the velocity relative to the water);
2. actuator forces by the fault-tolerant weighted pseudoinverse (paper eq. 29),
   ``F_k = Psi E^T (E Psi E^T)^+ tau_k`` with ``Psi = diag(mask_k * r^2)``, ``r_i`` the
   larger magnitude of actuator ``i``'s limits. This minimises ``sum (F_i / r_i)^2``:
   the load is shared in proportion to each actuator's capacity, failed actuators
   (``mask_k,i = 0``) give nothing;
3. the part that cannot be produced at all, ``unmet_k = tau_k - E F_k`` (non-zero when
   faults leave a direction without authority);
4. per actuator the usage ratio ``F_i / max_i`` (``F_i / min_i`` for negative forces);
   a ratio above 1 is over the limit.

The reference is also checked against itself and the robot: its samples must belong
together (``q' = B(q) w`` and ``w' = w_dot`` within :data:`KINEMATIC_TOL` on every
interval, trapezoidally, the yaw's steps wrapped to ``(-pi, pi]``: a ``w`` in the wrong
frame or degrees for radians break it, and the thrust computed from ``w, w_dot``
would not move the robot along ``q``), its joints must stay inside their limits and its
bodies under the free surface; ``feasible`` needs all of them.

When the pseudoinverse solution exceeds a limit at some samples the check asks a bounded
allocation (:class:`problems.allocation.AllocationQP`, daqp or OSQP) whether another split of
``tau_k`` within the limits exists at those samples; ``feasible`` is the answer of the
bounded allocation then. Times over a limit add up the intervals ``[t_k, t_k+1)`` of the
samples over it (zero-order hold, as a plan's ``F``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from models.errors import InvalidRequestError
from models.spatial import wrap_angle
from planner.prepare import CheckContext
from planner.requests.environment import Environment
from planner.violations import (
    CLEARANCE_TOL,
    clearance_report,
    joint_violations,
    surface_violations,
    usage_ratio,
)
from problems.allocation.closed_form import allocate_closed_form

__all__ = ["KINEMATIC_TOL", "check_context", "check_reference", "kinematic_defects"]

#: Relative tolerance on the usage ratio (1 + this counts as at the limit) and on the
#: unmet generalised force (relative to ``1 + |tau|``).
RATIO_TOL = 1e-9
UNMET_TOL = 1e-6
#: Bounded allocation: a step counts as producible when ``max |tau - E F|`` is below
#: this times ``1 + max |tau|`` (the QP's slack is ~1e-8 relative when it is reachable;
#: solver tolerance and clipping leave ~1e-5).
BOUNDED_TOL = 1e-4
#: Kinematic consistency: on every interval ``h`` and coordinate ``i`` the trapezoidal
#: defects ``|(q_k+1 - q_k) / h - (q'_k + q'_k+1) / 2|`` (``q' = B(q) w``) and
#: ``|(w_k+1 - w_k) / h - (w_dot_k + w_dot_k+1) / 2|`` stay below this times ``1 +`` the
#: peak ``|q'_i|`` (``|w_dot_i|``) [m/s, rad/s; m/s^2, rad/s^2]. A gross check, for
#: samples that do not belong together: a sampled motion whose rates between samples do
#: not exceed the samples' peak has defects below twice its peak rate (mean value
#: theorem), and a piecewise-continuous ``w_dot`` (a corner of the task) leaves up to
#: half its jump, so plans' own references stay below 0.34 (the pseudoinverse on the
#: square's corners); ``q`` moving while ``w = 0`` gives ``|dq / h|`` (100 for 1000 m in
#: 10 s), degrees for radians ``56 |q'| / (1 + |q'|)``, caught above 0.018 rad/s.
KINEMATIC_TOL = 1.0


def kinematic_defects(
    dynamics: Any,
    t: NDArray[np.float64],
    q: NDArray[np.float64],
    w: NDArray[np.float64],
    w_dot: NDArray[np.float64],
) -> dict[str, Any]:
    """The relative trapezoidal defects of ``q' = B(q) w`` and ``w' = w_dot`` (see
    :data:`KINEMATIC_TOL`): ``{"q", "w"}`` their largest values, ``"worst"`` where
    (``{"of", "coordinate", "time"}``, the interval's start time [s]), ``"consistent"``."""
    K, m = q.shape
    h = np.diff(t)[:, None]
    qd = np.asarray(dynamics.qdot(q, w), dtype=np.float64).reshape(K, m)
    steps = np.diff(q, axis=0)
    steps[:, 5] = wrap_angle(steps[:, 5])  # yaw is an angle: a wrap is no step
    rel = {
        "q": np.abs(steps / h - 0.5 * (qd[:-1] + qd[1:])) / (1.0 + np.abs(qd).max(axis=0)),
        "w": np.abs(np.diff(w, axis=0) / h - 0.5 * (w_dot[:-1] + w_dot[1:]))
        / (1.0 + np.abs(w_dot).max(axis=0)),
    }
    of = max(rel, key=lambda name: float(rel[name].max()))
    k, i = np.unravel_index(int(np.argmax(rel[of])), rel[of].shape)
    names = list(dynamics.robot.dof_names)
    return {
        "q": float(rel["q"].max()),
        "w": float(rel["w"].max()),
        "worst": {"of": of, "coordinate": names[i], "time": float(t[k])},
        "consistent": float(rel[of][k, i]) <= KINEMATIC_TOL,
    }


def _sample_weights(t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Duration [s] each sample stands for, ``[t_k, t_k+1)`` (the last one: 0).

    They sum to ``t[-1] - t[0]``; the same zero-order hold as a plan's ``F``.
    """
    return np.append(np.diff(t), 0.0)


def _bounded_allocator(E: NDArray[np.float64], limits: NDArray[np.float64], weights: Any) -> Any:
    """An :class:`problems.allocation.AllocationQP` (daqp if installed, else OSQP), or None."""
    try:
        from problems.allocation import AllocationQP, bounded_backend
    except ImportError:  # the allocation QP is optional for the check
        return None
    backend = bounded_backend()
    return AllocationQP(E, limits, weights=weights, backend=backend)


def check_reference(
    robot: Any,
    t: ArrayLike,
    q: ArrayLike,
    w: ArrayLike,
    w_dot: ArrayLike,
    faults: Sequence[Any] = (),
    actuator_limits: Any = None,
    *,
    dynamics: Any = None,
    environment: Any = None,
) -> dict[str, Any]:
    """Required generalised forces and actuator thrust of a joint reference, and the
    collisions of its hull and links (with each other, the seabed, the obstacles).

    Parameters
    ----------
    robot
        ``models.Robot``.
    t
        Sample times [s], (K,), strictly increasing.
    q
        Generalised coordinates (K, 6+n) [m, rad].
    w
        Quasi-velocities (K, 6+n) [m/s, rad/s].
    w_dot
        Their time derivatives (K, 6+n) [m/s^2, rad/s^2].
    faults
        Fault schedule ``[(actuator index or name, time [s]), ...]``.
    actuator_limits
        Limit overrides: (p, 2) array or ``{name: [min, max]}`` [N or N m].
    dynamics
        A ``models.Dynamics(robot)`` to reuse (built here if None).
    environment
        Seabed, obstacles, clearance and current (:class:`planner.requests.Environment` or
        its dict); the self-collisions (links against the hull and each other) are always
        checked, and the inverse dynamics are those in the current.

    Returns
    -------
    dict
        ``feasible`` (bool): every sample can be produced within the limits;
        ``min_norm_within_limits`` (bool): the weighted-pseudoinverse split already is;
        ``bounded_check`` (``"qp"``, ``"none"`` or ``"not-needed"``);
        ``n_samples``, ``duration`` [s];
        ``actuators``: per actuator ``name``, ``index``, ``min``, ``max`` (limits at
        start), ``failed_at`` [s or None], ``peak`` (signed force of largest magnitude)
        [N or N m], ``peak_time`` [s], ``ratio`` (largest usage ratio, > 1 over the
        limit), ``time_over_limit`` [s];
        ``unmet_peak`` (largest ``|tau - E F|``) [N, N m], ``unmet_time`` [s];
        ``tau`` (K, 6+n), ``F`` (K, p), ``unmet`` (K, 6+n) arrays;
        ``collisions``: per checked pair ``pair``, ``min_clearance`` [m] (< 0: inside
        the clearance), ``time`` [s], worst first; ``collision_free`` (bool);
        ``joint_limits``: ``{"kind", "joint", "excess" [rad], "time" [s]}`` per joint
        outside its limits, ``within_joint_limits`` (bool); ``surface``: each body above
        the free surface (:func:`planner.violations.surface_violations`), ``under_water``
        (bool); ``kinematics``: the relative
        defects of ``q' = B(q) w`` and ``w' = w_dot`` (:func:`kinematic_defects`) and
        ``consistent`` (bool). ``feasible`` is False when a pair collides, a joint leaves
        its limits, a body leaves the water or the samples are not consistent.

    Raises
    ------
    InvalidRequestError
        Shapes, non-finite values, faults or limits do not fit the robot.
    """
    t = np.asarray(t, dtype=np.float64)
    arrays = {k: np.asarray(v, dtype=np.float64) for k, v in (("q", q), ("w", w), ("w_dot", w_dot))}
    K, m = t.size, robot.n_dof
    if t.ndim != 1 or K < 2 or np.any(np.diff(t) <= 0.0) or not np.all(np.isfinite(t)):
        raise InvalidRequestError(
            "t must be (K,) finite and strictly increasing, K >= 2", field="t"
        )
    for name, a in arrays.items():
        if a.shape != (K, m) or not np.all(np.isfinite(a)):
            raise InvalidRequestError(
                f"{name} must be finite with shape ({K}, {m}), got {list(a.shape)}", field=name
            )
    if actuator_limits is not None:
        robot = robot.with_actuator_limits(actuator_limits)
    if dynamics is None:
        import models

        dynamics = models.Dynamics(robot)
    ctx = CheckContext(
        robot,
        dynamics,
        t,
        arrays["q"],
        arrays["w"],
        arrays["w_dot"],
        robot.normalize_faults(list(faults)),
        Environment.parse(environment, "environment"),
    )
    return check_context(ctx)


def check_context(ctx: CheckContext) -> dict[str, Any]:
    """The check of a prepared reference (:func:`planner.prepare.prepare_check`, or
    :func:`check_reference`); returns what :func:`check_reference` documents."""
    robot, dynamics, env, t, fault_list = (
        ctx.robot,
        ctx.dynamics,
        ctx.environment,
        ctx.t,
        ctx.faults,
    )
    arrays = {"q": ctx.q, "w": ctx.w, "w_dot": ctx.w_dot}
    K, m = t.size, robot.n_dof
    limits = np.asarray(robot.actuator_limits, dtype=np.float64)  # (p, 2)
    E = np.asarray(robot.allocation_matrix, dtype=np.float64)  # (m, p)
    p = E.shape[1]
    tau = np.asarray(
        dynamics.inverse_dynamics(
            arrays["q"], arrays["w"], arrays["w_dot"], current=env.current_ned
        )
    )
    tau = tau.reshape(K, m)

    mask = robot.fault_mask(fault_list, t).reshape(K, p)  # (K, p), 1 = healthy
    r2 = np.max(np.abs(limits), axis=1) ** 2  # capacity^2 per actuator
    weights = 1.0 / np.where(r2 > 0.0, r2, 1.0)
    F = np.zeros((K, p))
    rows_by_mask: dict[bytes, list[int]] = {}
    for k in range(K):
        rows_by_mask.setdefault(mask[k].tobytes(), []).append(k)
    for rows in rows_by_mask.values():
        mk = mask[rows[0]] * (r2 > 0.0)  # a [0, 0] actuator cannot help either
        F[rows], _ = allocate_closed_form(E, tau[rows], mk, weights)
    unmet = tau - F @ E.T
    unmet_bad = np.any(np.abs(unmet) > UNMET_TOL * (1.0 + np.abs(tau)), axis=1)  # (K,)

    ratio = usage_ratio(F, limits)  # (K, p)
    over = ratio > 1.0 + RATIO_TOL  # (K, p)
    weights_t = _sample_weights(t)
    failed_at = {idx: tf for idx, tf in reversed(fault_list)}  # earliest time wins

    actuators = []
    for i, name in enumerate(robot.actuator_names):
        k_peak = int(np.argmax(np.abs(F[:, i])))
        actuators.append(
            {
                "name": name,
                "index": i,
                "min": float(limits[i, 0]),
                "max": float(limits[i, 1]),
                "failed_at": failed_at.get(i),
                "peak": float(F[k_peak, i]),
                "peak_time": float(t[k_peak]),
                "ratio": float(np.max(ratio[:, i])),
                "time_over_limit": float(np.sum(weights_t[over[:, i]])),
            }
        )

    steps_over = np.nonzero(np.any(over, axis=1) & ~unmet_bad)[0]
    min_norm_ok = not np.any(over) and not np.any(unmet_bad)
    bounded = "not-needed"
    feasible = min_norm_ok
    if not min_norm_ok and not np.any(unmet_bad):
        qp = _bounded_allocator(E, limits, weights)
        if qp is None:  # no bounded allocation available: the min-norm answer stands
            bounded = "none"
        else:
            bounded = "qp"
            feasible = True
            for k in steps_over:
                res = qp.solve(tau[k], mask=mask[k])
                scale = BOUNDED_TOL * (1.0 + np.max(np.abs(tau[k])))
                if np.max(np.abs(res.unmet)) > scale:
                    feasible = False
                    break

    clear = clearance_report(robot, t, arrays["q"], env)
    collision_free = all(r["min_clearance"] >= -CLEARANCE_TOL for r in clear)
    joints = joint_violations(robot, t, arrays["q"])
    surface = surface_violations(robot, t, arrays["q"])
    kinematics = kinematic_defects(dynamics, t, arrays["q"], arrays["w"], arrays["w_dot"])
    sound = collision_free and not joints and not surface and kinematics["consistent"]
    return {
        "feasible": bool(feasible) and sound,
        "collision_free": collision_free,
        "collisions": clear,
        "under_water": not surface,
        "surface": surface,
        "within_joint_limits": not joints,
        "joint_limits": joints,
        "kinematics": kinematics,
        "min_norm_within_limits": bool(min_norm_ok),
        "bounded_check": bounded,
        "allocation": "weighted-pseudoinverse (capacity-normalised)",
        "n_samples": int(K),
        "duration": float(t[-1] - t[0]),
        "actuators": actuators,
        "unmet_peak": float(np.max(np.abs(unmet))) if unmet.size else 0.0,
        "unmet_time": float(np.sum(weights_t[unmet_bad])),
        "steps_over_limit": int(np.count_nonzero(np.any(over, axis=1))),
        "tau": tau,
        "F": F,
        "unmet": unmet,
    }

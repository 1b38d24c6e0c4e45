"""What a plan violates: thrust beyond the limits, joints beyond theirs, bodies that collide.

Every method's plan is checked the same way (:func:`planner.finish.finish`): the NLP keeps
its plans inside by construction, the closed forms (the paper's methods, which do not clip)
often are not, and a plan that violates anything is returned with ``stats["status"] =
"violations"``, never as a bare ``"ok"``. Collisions are checked with the exact distances
of :class:`models.geometry.CollisionModel` at many points per link.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from models.build_cache import BuildCache
from models.environment import Environment, EnvironmentLayout
from models.errors import InfeasibleProblemError
from models.geometry import CollisionModel, is_environment_pair
from models.robot import Robot
from planner.between_nodes import between_samples, reaches

__all__ = [
    "BETWEEN_TOL",
    "RATIO_TOL",
    "TASK_TOL",
    "joint_violations",
    "plan_violations",
    "require_clear_start",
    "surface_violations",
    "task_violations",
    "usage_ratio",
]

#: A force counts as over its limit above ``(1 + RATIO_TOL)`` times it.
RATIO_TOL = 1e-6
#: A joint counts as over its limit beyond this [rad].
JOINT_TOL = 1e-9
#: A clearance counts as violated below ``-CLEARANCE_TOL`` [m] (the NLP's solution sits on
#: its constraint to IPOPT's tolerance).
CLEARANCE_TOL = 1e-4
#: An end-effector counts as off its task beyond its tolerance plus this [m] (the NLP's
#: solution sits on its band to IPOPT's tolerance).
TASK_TOL = 1e-5
#: A clearance between a plan's nodes counts as violated below ``-BETWEEN_TOL`` [m]: the
#: NLP holds its clearances at its nodes, and its Hermite path dips between them by a
#: fraction of a millimetre (sphere on the line: 0.09 mm at 100 intervals, 0.46 mm at 40).
BETWEEN_TOL = 1e-3
#: Points per link axis of the collision check.
CHECK_SAMPLES = 21
#: Checking models kept in memory (one per robot geometry and obstacle layout).
_MODEL_CACHE_SIZE = 32

_models: BuildCache[CollisionModel] = BuildCache(_MODEL_CACHE_SIZE)


def checking_model(robot: Robot, layout: EnvironmentLayout, seabed: bool) -> CollisionModel:
    """The :class:`CollisionModel` that checks plans of ``robot`` in ``layout`` (built once
    per robot geometry and layout: assembling its CasADi Functions takes ~50 ms, checking
    a plan ~10 ms)."""
    names = (robot.name, tuple(j.name for j in robot.joints))  # they label the pairs
    key = (robot.fingerprint(actuator_limits=False), names, layout, seabed)
    return _models.get(
        key,
        lambda: CollisionModel(
            robot, samples=2, layout=layout, fine_samples=CHECK_SAMPLES, seabed=seabed
        ),
    )


def usage_ratio(F: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Share of its limit that every force uses: ``F / max`` where ``F >= 0``, else
    ``F / min`` (``F`` (..., p) [N], ``limits`` (p, 2) [N]); ``inf`` where the limit on
    that side is 0 and ``F`` is not (a failed or one-sided actuator asked to push), and
    where ``F`` is not a number (never within a limit)."""
    lo, hi = limits[:, 0], limits[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        pos = np.where(hi > 0.0, F / hi, np.where(F > 0.0, np.inf, 0.0))
        neg = np.where(lo < 0.0, F / lo, np.where(F < 0.0, np.inf, 0.0))
    return np.nan_to_num(np.where(F >= 0.0, pos, neg), nan=np.inf, posinf=np.inf)


def _thrust(robot: Robot, t: np.ndarray, F: np.ndarray) -> list[dict[str, Any]]:
    ratio = usage_ratio(F, np.asarray(robot.actuator_limits, dtype=float))
    dt = np.diff(t)
    out = []
    for j, name in enumerate(robot.actuator_names):
        over = ratio[:, j] > 1 + RATIO_TOL
        if np.any(over):
            k = int(np.argmax(ratio[:, j]))
            out.append(
                {
                    "kind": "thrust",
                    "actuator": name,
                    "peak_ratio": float(ratio[k, j]),
                    "time": float(t[k]),
                    "time_over": float(np.sum(dt[over])),
                }
            )
    return out


def joint_violations(robot: Robot, t: np.ndarray, q: np.ndarray) -> list[dict[str, Any]]:
    """``{"kind": "joint_limit", "joint", "excess" [rad], "time" [s]}`` per joint that
    leaves its limits on the samples ``t`` (K,), ``q`` (K, 6+n), at its worst."""
    out = []
    if not robot.n_joints:
        return out
    jl = np.asarray(robot.joint_limits)
    qj = q[:, 6:]
    excess = np.maximum(qj - jl[:, 1], jl[:, 0] - qj)
    for i, joint in enumerate(robot.joints):
        k = int(np.argmax(excess[:, i]))
        if excess[k, i] > JOINT_TOL:
            out.append(
                {
                    "kind": "joint_limit",
                    "joint": joint.name,
                    "excess": float(excess[k, i]),
                    "time": float(t[k]),
                }
            )
    return out


def clearance_report(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    environment: Environment,
    between_blocks: Callable[[], None] | None = None,
    below: float | None = None,
) -> list[dict[str, Any]]:
    """Per checked pair, its smallest clearance [m] over the trajectory and when, worst
    first (:meth:`models.geometry.CollisionModel.report`; ``between_blocks`` is called
    between blocks of samples, e.g. a deadline check; ``below`` adds when a pair is
    below that clearance)."""
    model, env = _checking(robot, environment)
    return model.report(t, q, env, between_blocks, below)


def _checking(robot: Robot, environment: Environment) -> tuple[CollisionModel, np.ndarray]:
    """The checking model of ``environment``'s layout and its environment vector."""
    layout = EnvironmentLayout.fitting(environment)
    model = checking_model(robot, layout, environment.seabed is not None)
    return model, layout.encode(environment)


def require_clear_start(robot: Robot, t0: float, q0: np.ndarray, environment: Environment) -> None:
    """Refuse a start state at which two bodies already intersect (their distance, the
    clearance not subtracted, below ``-CLEARANCE_TOL``): no method's plan can start
    there. The field is ``start_state.q`` for the robot against itself (an arm through
    its hull) and ``environment`` for the seabed or an obstacle.

    Raises
    ------
    InfeasibleProblemError
        Naming every intersecting pair, how deep [m] and the start time [s].
    """
    q = np.asarray(q0, dtype=float).reshape(1, -1)
    report = clearance_report(robot, np.array([float(t0)]), q, environment)
    hits = [r for r in report if r["min_clearance"] + environment.clearance < -CLEARANCE_TOL]
    if not hits:
        return
    field = "environment" if any(is_environment_pair(r["pair"]) for r in hits) else "start_state.q"
    what = ", ".join(
        f"{r['pair']} by {-(r['min_clearance'] + environment.clearance):.3g} m" for r in hits[:4]
    )
    raise InfeasibleProblemError(
        f"{field}: bodies already overlap at the start state (t = {float(t0):.3g} s): {what}; "
        "no plan can start there (check the seabed and obstacles against the start pose)",
        field=field,
    )


def task_violations(
    t: np.ndarray, error: np.ndarray, tolerance: float | None, window: float = 0.0
) -> list[dict[str, Any]]:
    """The ``"task"`` violation of a plan whose end-effector is off its task.

    Parameters
    ----------
    t, error
        The plan's grid (N+1,) [s] and end-effector distance from the task there [m].
    tolerance
        How closely [m] the method claims to follow the task (None: no check).
    window
        Time [s] from ``t[0]`` before which the error is not judged (a start off the
        task); when it covers the whole plan, the last node is judged: a plan that ends
        off the task has not done it.

    Returns
    -------
    list
        ``[]`` or one ``{"kind": "task", "error" [m], "tolerance" [m], "time" [s],
        "time_over" [s], "checked_from" [s], "window" [s], "at_end"}``: the worst error on
        the judged nodes, its time, for how long the plan is off the task there, the
        first judged node's time, the window, and whether the window covers the plan
        (then only the last node is judged).
    """
    if tolerance is None or len(t) == 0:
        return []
    t0 = float(t[0])
    judged = t - t0 >= window - 1e-12
    at_end = not judged.any()
    if at_end:
        judged[-1] = True
    off = judged & (error > tolerance + TASK_TOL)
    if not off.any():
        return []
    k = int(np.argmax(np.where(judged, error, -np.inf)))
    dt = np.diff(t, append=t[-1])
    return [
        {
            "kind": "task",
            "error": float(error[k]),
            "tolerance": float(tolerance),
            "time": float(t[k]),
            "time_over": float(np.sum(dt[off])),
            "checked_from": float(t[np.argmax(judged)]),
            "window": float(window),
            "at_end": at_end,
        }
    ]


def plan_violations(
    robot: Robot,
    t: np.ndarray,
    q: np.ndarray,
    F: np.ndarray,
    environment: Environment,
    between_blocks: Callable[[], None] | None = None,
    q_dot: np.ndarray | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """``(violations, metrics)`` of a plan.

    Parameters
    ----------
    t, q, F
        The plan's grid (N+1,) [s], coordinates (N+1, 6+n), forces (N, p) on the intervals.
    environment
        What the hull and links must keep clear of (and their clearance).
    between_blocks
        Called between blocks of the collision check (a deadline check; it may raise).
    q_dot
        The coordinates' rates ``B(q) w`` (N+1, 6+n): then the plan's Hermite path between
        its nodes is checked too (:func:`planner.between_nodes.between_samples`, on the
        intervals whose nodes are close enough to a contact for the motion between them
        to reach it), and a pair counts as inside its clearance there below
        ``-BETWEEN_TOL``.

    Returns
    -------
    violations
        ``{"kind": "thrust", "actuator", "peak_ratio", "time", "time_over"}``,
        ``{"kind": "joint_limit", "joint", "excess" [rad], "time"}``,
        ``{"kind": "surface", "body", "height" [m], "time", "from", "until"}``
        (:func:`surface_violations`), ``{"kind": "collision", "pair", "clearance"
        [m, < 0], "required" [m], "time", "from", "until", "between_nodes"}`` (the worst
        instant, the first and last checked times inside the clearance [s], and whether
        it is between nodes only: the nodes of the pair are clear).
    metrics
        ``min_clearance`` [m] (over every pair at the nodes, with the clearance
        subtracted; ``None`` when nothing is checked), ``closest_pair``,
        ``min_clearance_between_nodes`` [m] (with ``q_dot``: over the nodes and the
        sampled intervals; an interval is sampled only where its motion could reach
        ``BETWEEN_TOL`` into a clearance), ``yaw_range`` [rad]
        (largest minus smallest yaw).
    """
    found = _thrust(robot, t, F) + joint_violations(robot, t, q)
    found += surface_violations(robot, t, q, between_blocks)
    model, env = _checking(robot, environment)
    lowest = model.pair_clearances(q, env, between_blocks)
    report = model.report(t, q, env, below=-CLEARANCE_TOL, lowest=lowest)
    at_nodes = {}
    for row in report:
        if row["min_clearance"] < -CLEARANCE_TOL:
            at_nodes[row["pair"]] = _collision(row, environment, between_nodes=False)
    metrics = {
        "min_clearance": report[0]["min_clearance"] if report else None,
        "closest_pair": report[0]["pair"] if report else None,
        "yaw_range": float(np.ptp(q[:, 5])),
    }
    if q_dot is not None and report:
        nearest = np.min(np.vstack(list(lowest.values())), axis=0)  # (N+1,) every pair
        t_b, q_b = between_samples(robot, t, q, q_dot, nearest, BETWEEN_TOL)
        rows = model.report(t_b, q_b, env, between_blocks, -BETWEEN_TOL) if len(t_b) else []
        metrics["min_clearance_between_nodes"] = min(
            [r["min_clearance"] for r in rows[:1]] + [report[0]["min_clearance"]]
        )
        for row in rows:
            if row["min_clearance"] < -BETWEEN_TOL and row["pair"] not in at_nodes:
                at_nodes[row["pair"]] = _collision(row, environment, between_nodes=True)
    return found + list(at_nodes.values()), metrics


#: The free surface as the checking model's plane: ``z = 0`` NED, water below it.
_SURFACE = {"seabed": {"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, -1.0]}, "clearance": 0.0}


@functools.cache
def _surface() -> Environment:
    """:data:`_SURFACE` as an :class:`Environment` (frozen: parsed once)."""
    return Environment.parse(_SURFACE, "environment")


def surface_violations(
    robot: Robot, t: np.ndarray, q: np.ndarray, between_blocks: Callable[[], None] | None = None
) -> list[dict[str, Any]]:
    """``{"kind": "surface", "body", "height" [m], "time" [s], "from", "until"}`` per body
    (the hull, each link) that rises above the free surface ``z = 0`` (NED) at the plans'
    nodes: ``height`` its largest height above the water, ``from``/``until`` the first
    and last node times it is out of it. Out of the water the model's buoyancy and
    added mass do not hold, and the thrusters suck air. Nodes deeper than any body
    reaches above the vehicle's origin are not evaluated; ``between_blocks`` is called
    between blocks of the others (a deadline check)."""
    near = q[:, 2] < reaches(robot)[0]
    if not near.any():
        return []
    env = _surface()
    out = []
    for row in clearance_report(robot, t[near], q[near], env, between_blocks, -CLEARANCE_TOL):
        if row["min_clearance"] < -CLEARANCE_TOL:
            out.append(
                {
                    "kind": "surface",
                    "body": row["pair"].split(" / ")[0],
                    "height": -row["min_clearance"],
                    "time": row["time"],
                    "from": row["below_from"],
                    "until": row["below_until"],
                }
            )
    return out


def _collision(row: dict[str, Any], environment: Environment, between_nodes: bool) -> dict:
    return {
        "kind": "collision",
        "pair": row["pair"],
        "clearance": row["min_clearance"],
        "required": environment.clearance,
        "time": row["time"],
        "from": row["below_from"],
        "until": row["below_until"],
        "between_nodes": between_nodes,
    }

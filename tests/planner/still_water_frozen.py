"""The numbers a zero current must reproduce bit for bit (the oracle of
``test_currents_still_water.py``): the dynamics' numpy methods at seeded random states
(paper-uvms and ODIN), the three methods' plans of the ramped square with T1 + T5 failing
at 6 s, and two closed-loop rollouts (computed torque with the paper's noise and 10 % model
error; the saturation law, 3 s). ``benchmarks/still_water.py --freeze PATH`` writes them
with the code on the path (``tests/data/still_water_reference.npz`` was written by the code
before currents existed).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import models
import planner

#: Node rows kept of plans and rollouts (every STRIDE-th and the last).
STRIDE = 5
FAULTS = [("T1", 6.0), ("T5", 6.0)]
TASK = {"name": "square", "params": {"ramp": True}}
#: The NLP plan's intervals (its default when the file was frozen; now it follows the task).
NLP_INTERVALS = 100
METHODS = ("pseudoinverse", "udmp-closed-form", "udmp-nlp")


def _rows(n: int) -> np.ndarray:
    return np.unique(np.r_[np.arange(0, n, STRIDE), n - 1])


def _states(robot: models.Robot, seed: int, n: int = 4) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    nj = robot.n_joints
    q = np.hstack(
        [rng.normal(size=(n, 3)), rng.uniform(-0.6, 0.6, (n, 3)), rng.uniform(-1.5, 1.5, (n, nj))]
    )
    w = 0.5 * rng.normal(size=(n, 6 + nj))
    a = rng.normal(size=(n, 6 + nj))
    return q, w, a


def compute(
    current: Any = None, methods: tuple[str, ...] = METHODS, rollouts: bool = True
) -> dict[str, np.ndarray]:
    """The reference numbers with the code on the path. ``current`` (None or a NED vector)
    is passed to every call that takes one (None: the call as the old code made it);
    ``methods`` and ``rollouts`` choose the plans and whether to fly the closed-form one."""
    out: dict[str, np.ndarray] = {}
    env = None if current is None else {"current": list(current)}
    kw = {} if current is None else {"current": np.asarray(current, dtype=float)}
    for name, seed in (("paper-uvms", 0), ("odin", 1)):
        robot = models.load_robot(name)
        dyn = models.Dynamics(robot)
        q, w, a = _states(robot, seed)
        out[f"{name}/mass_matrix"] = dyn.mass_matrix(q)
        out[f"{name}/inverse_dynamics"] = dyn.inverse_dynamics(q, w, a, **kw)
        out[f"{name}/bias"] = dyn.bias(q, w, **kw)
        out[f"{name}/coriolis"] = dyn.coriolis(q, w, **kw)
        out[f"{name}/drag_vector"] = dyn.drag_vector(q, w, **kw)
        tau = dyn.inverse_dynamics(q, w, a, **kw)
        out[f"{name}/forward_dynamics"] = dyn.forward_dynamics(q, w, tau, **kw)
    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    plans = {}
    for method in methods:
        kwargs = {} if env is None else {"environment": env}
        if method == "udmp-nlp":  # the grid and start the file was frozen with (former defaults)
            kwargs["options"] = {"intervals": NLP_INTERVALS, "initial_guess": "ik"}
        p = planner.plan(robot, TASK, method=method, faults=FAULTS, dynamics=dyn, **kwargs)
        plans[method] = p
        idx = _rows(len(p.t))
        for key in ("q", "w", "w_dot"):
            out[f"{method}/{key}"] = getattr(p, key)[idx]
        out[f"{method}/F"] = p.F[idx[idx < len(p.F)]]
        out[f"{method}/drag_norm_integral"] = np.array(p.metrics["drag_norm_integral"])
    if not rollouts:
        return out
    sim_kw = {} if current is None else {"current": np.asarray(current, dtype=float)}
    runs = {
        "rollout-ct": dict(noise="paper", model_error=0.1, seed=0),
        "rollout-sat": dict(controller="saturation", duration=3.0, seed=0),
    }
    for key, opts in runs.items():
        ro = planner.simulate(robot, plans["udmp-closed-form"], **opts, **sim_kw)
        idx = _rows(len(ro.t) - 1)
        out[f"{key}/q"] = ro.q[idx]
        out[f"{key}/F_cmd"] = ro.F_cmd[idx]
        out[f"{key}/F_delivered"] = ro.F_delivered[idx]
        out[f"{key}/power"] = ro.power[idx]
        out[f"{key}/drag"] = ro.drag[idx]
        out[f"{key}/energy"] = np.array(ro.metrics["energy"])
    return out

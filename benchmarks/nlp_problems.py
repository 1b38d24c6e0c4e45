"""The problems of the NLP benchmark (``benchmarks/nlp.py``): the solver-level requests
of the reference comparison, the planner-level cold problems of the start table, and the
off-plan states of the re-plans.

The cold problems (:func:`cold_problems`): the named tasks (the ramped square at 100 and
200 intervals and its default 185, the unramped square with its catch-up, the circle,
the line, ODIN's task), with the faults of their scenarios, and the ramped square from
random start postures (``numpy.random.default_rng(seed)``: position +-0.3 m, roll and
pitch +-3 deg, yaw +-20 deg, joints +-0.3 rad, at rest), all on paper-uvms.
"""

from __future__ import annotations

import math
import resource
import time

import numpy as np

RAMP = {"name": "square", "params": {"ramp": True}}
T15 = [("T1", 6.0), ("T5", 6.0)]

FAULTS = {"none": [], "T1+T5@6s": [(0, 6.0), (4, 6.0)]}
SMALL = {"dq": [0.006, 0.003, 0, 0, 0, 0, 0.003, 0, 0], "w0_surge": 0.015}
LARGE = {"dq": [0.02, 0.01, 0, 0, 0, 0, 0.01, 0, 0], "w0_surge": 0.05}


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def solver_problem(N: int, faults: str):
    import models
    from planner.tasks import load_task
    from problems.trajectory import interval_masks

    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    task = load_task("square", ramp=True)
    t = np.linspace(0.0, task.duration, N + 1)
    q0 = np.array(robot.home_q)
    ee_ref = dyn.ee_position(q0) + task.position(t)
    masks = interval_masks(robot, FAULTS[faults], t)
    return robot, dyn, t, q0, ee_ref, masks


def perturbed(dyn, q0, ee_ref, change):
    q1 = q0 + np.asarray(change["dq"])
    w1 = np.zeros_like(q0)
    w1[0] = change["w0_surge"]
    return q1, w1, ee_ref + (dyn.ee_position(q1) - ee_ref[0])


def clock() -> tuple[float, float, float, int]:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return time.perf_counter(), time.process_time(), usage.ru_stime, usage.ru_minflt


def summary(res, t0: tuple[float, float, float, int]) -> dict:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "time_s": time.perf_counter() - t0[0],
        "cpu_s": time.process_time() - t0[1],
        "system_s": usage.ru_stime - t0[2],  # kernel time (page faults, mostly)
        "minor_faults": usage.ru_minflt - t0[3],
        "ipopt_s": res.ipopt_time,
        "eval_s": res.eval_time,
        "ipopt_internal_s": res.ipopt_time - res.eval_time,
        "iterations": res.iterations,
        "status": res.status,
        "objective": res.objective,
    }


def random_starts(n: int, seed: int = 0) -> list[dict]:
    """``n`` start states of paper-uvms about its home pose, at rest (module docstring)."""
    import models

    robot = models.load_robot("paper-uvms")
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = np.array(robot.home_q, dtype=float)
        q[:3] += rng.uniform(-0.3, 0.3, 3)
        q[3:5] += np.radians(rng.uniform(-3.0, 3.0, 2))
        q[5] += np.radians(rng.uniform(-20.0, 20.0))
        q[6:] += rng.uniform(-0.3, 0.3, q.size - 6)
        out.append({"q": q.tolist(), "w": [0.0] * q.size})
    return out


def cold_problems(n_random: int = 3, seed: int = 0) -> dict[str, dict]:
    """``{name: keyword arguments of planner.plan}`` (module docstring)."""
    nlp = {"method": "udmp-nlp", "robot": "paper-uvms"}
    out = {
        "ramped square N=200": {"task": RAMP, "options": {"intervals": 200}},
        "ramped square N=200, T1+T5": {"task": RAMP, "faults": T15, "options": {"intervals": 200}},
        "main job (N=185, T1+T5)": {"task": RAMP, "faults": T15},
        "ramped square N=100": {"task": RAMP, "options": {"intervals": 100}},
        "ramped square N=100, T1+T5": {"task": RAMP, "faults": T15, "options": {"intervals": 100}},
        "square (catch-up), T1+T5": {"task": "square", "faults": T15},
        "circle, T5 @7 s, T1 @12 s": {"task": "circle", "faults": [("T5", 7.0), ("T1", 12.0)]},
        "line": {"task": "line"},
        "ODIN task, T6 @260 s, T2 @300 s": {
            "task": "odin-depth-sway-surge",
            "faults": [("T6", 260.0), ("T2", 300.0)],
        },
    }
    for i, state in enumerate(random_starts(n_random, seed)):
        out[f"random start {i}, N=200, T1+T5"] = {
            "task": RAMP,
            "faults": T15,
            "options": {"intervals": 200},
            "start_state": state,
        }
    return {name: {**nlp, **kw} for name, kw in out.items()}


def off_plan_states(plan, times, repeats: int, seed: int = 0) -> list[tuple[float, dict]]:
    """``(t, {"q", "w"})``: ``plan``'s state at each time perturbed by 2 cm (position),
    5 cm/s (body-frame velocity) and 1 deg (attitude) in seeded random directions."""
    rng = np.random.default_rng(seed)
    out = []
    for t in times:
        for _ in range(repeats):
            q = np.array([np.interp(t, plan.t, plan.q[:, j]) for j in range(plan.q.shape[1])])
            w = np.array([np.interp(t, plan.t, plan.w[:, j]) for j in range(plan.w.shape[1])])
            units = rng.normal(size=(3, 3))
            units /= np.linalg.norm(units, axis=1, keepdims=True)
            q[:3] += 0.02 * units[0]
            w[:3] += 0.05 * units[1]
            q[3:6] += math.radians(1.0) * units[2]
            out.append((float(t), {"q": q, "w": w}))
    return out

"""``planner.replan`` (issue 14 item 1): the rest of a task from a measured state, with
faults the first plan was not told of.

The first plan is a ``udmp-nlp`` plan of the ramped square without faults at
``N = 50`` (0.25 s steps, a few seconds); the re-plans start at 6.2 s from its state
perturbed by 2 cm, 5 cm/s and 1 deg (the benchmark's perturbation), with T1 and T5
failed at 6 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError, PlanFileError, SolverError
from planner.methods._nlp_replan import HORIZON_CLASSES, horizon_intervals
from planner.simulation.references import interp_columns

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

TASK = {"name": "square", "params": {"ramp": True}}
FAULTS = [("T1", 6.0), ("T5", 6.0)]
T_NOW = 6.2


def _state_at(plan: planner.Plan, t: float, seed: int = 0) -> dict[str, np.ndarray]:
    """The plan's state at ``t`` perturbed by 2 cm, 5 cm/s and 1 deg (seeded directions)."""
    rng = np.random.default_rng(seed)
    q = interp_columns(plan.t, plan.q, np.array([t]))[0]
    w = interp_columns(plan.t, plan.w, np.array([t]))[0]
    units = rng.normal(size=(3, 3))
    units /= np.linalg.norm(units, axis=1, keepdims=True)
    q[:3] += 0.02 * units[0]
    w[:3] += 0.05 * units[1]
    q[3:6] += math.radians(1.0) * units[2]
    return {"q": q, "w": w}


@pytest.fixture(scope="module")
def first(paper_robot, paper_dyn):
    """The plan made without the faults."""
    return planner.plan(
        paper_robot, TASK, method="udmp-nlp", options={"intervals": 50}, dynamics=paper_dyn
    )


@pytest.fixture(scope="module")
def state(first):
    return _state_at(first, T_NOW)


@pytest.fixture(scope="module")
def replanned(first, state, paper_dyn):
    return planner.replan(first, T_NOW, state, faults=FAULTS, dynamics=paper_dyn)


def test_the_first_plan_records_its_task(first):
    assert first.task_spec["name"] == "square" and first.task_spec["params"]["ramp"] is True
    # a plan from the task's start: its task is placed at the end-effector's start
    np.testing.assert_allclose(first.task_origin, first.ee_ref[0], atol=1e-12)


def test_the_replan_starts_at_t_now_from_the_given_state(replanned, state, first):
    assert replanned.t[0] == T_NOW and replanned.t[-1] == pytest.approx(first.t[-1])
    np.testing.assert_allclose(replanned.q[0], state["q"], atol=1e-9)
    np.testing.assert_allclose(replanned.w[0], state["w"], atol=1e-9)
    info = replanned.stats["replan"]
    assert info["previous"] == "plan" and info["warm_start"] == "primal"
    assert info["t"] == T_NOW and info["start_error"] > 0.01  # 2 cm and 1 deg off
    # 6.3 s left at the first plan's 0.25 s: the length class of 25 intervals
    assert info["intervals"] == 25 == len(replanned.t) - 1


def test_the_replan_keeps_the_task_where_the_first_plan_put_it(replanned, first):
    np.testing.assert_allclose(replanned.task_origin, first.task_origin)
    # same task, same place: the references agree wherever both are defined
    ref = interp_columns(first.t, first.ee_ref, replanned.t)
    assert np.abs(replanned.ee_ref - ref).max() < 0.02  # linear interpolation on 0.25 s
    np.testing.assert_allclose(replanned.ee_ref[-1], first.ee_ref[-1], atol=1e-12)


def test_failed_thrusters_are_zero_and_the_others_keep_their_reserve(replanned, paper_robot):
    F = replanned.F
    assert np.abs(F[:, [0, 4]]).max() <= 1e-6  # failed before t_now: zero throughout
    lim = np.abs(np.asarray(paper_robot.actuator_limits)).max(axis=1)
    assert np.all(np.abs(F) <= 0.9 * lim + 1e-6)  # 10 % reserve
    assert replanned.stats["status"] == "ok" and replanned.stats["feasible"]
    assert replanned.stats["violations"] == []
    assert replanned.metrics["min_clearance"] >= -1e-6  # the arm clear of the hull


def test_the_replan_rejoins_the_task_within_the_catch_up_window(replanned):
    cu = replanned.stats["catch_up"]
    assert cu["start_error"] > 0.01 and cu["window"] >= 1.0
    err = np.linalg.norm(replanned.ee - replanned.ee_ref, axis=1)
    s = np.clip(1.0 - (replanned.t - T_NOW) / cu["window"], 0.0, None)
    band = 1e-3 + (cu["start_error"] + cu["velocity_mismatch"] * cu["window"]) * s**2
    assert np.all(err <= band + 1e-6)
    after = replanned.t - T_NOW >= cu["window"]
    assert after.any() and err[after].max() <= 1e-3 + 1e-6  # well inside the 5 mm goal


def test_the_heading_band_stays_where_the_first_plan_put_it(replanned, first):
    yaw0 = first.q[0, 5]
    assert replanned.stats["replan"]["heading"] == yaw0
    assert replanned.options["heading_center"] == yaw0
    assert np.all(np.abs(replanned.q[:, 5] - yaw0) <= math.radians(45.0) + 1e-6)


def test_a_later_replan_reuses_the_same_build(first, paper_dyn):
    """At 7 s, 5.5 s are left: 22 steps of 0.25 s, the class of 25 again (no rebuild)."""
    again = planner.replan(first, 7.0, _state_at(first, 7.0, 1), faults=FAULTS, dynamics=paper_dyn)
    assert again.stats["replan"]["intervals"] == 25 and again.stats["cache"] == "memory"
    assert again.stats["status"] == "ok"


def test_the_default_grid_resolves_the_task():
    """``default_intervals``: 5 nodes per period of the task's acceleration bandwidth,
    within [100, 200] and the task's own grid: the ramped square (2.96 Hz over 12.5 s)
    185, the paper's square (3 Hz, 10 s) 150, the circle and the line 100; a 3 s line's
    grid (dt 0.05 s: 60 intervals) caps it."""
    from planner.methods.udmp_nlp import default_intervals
    from planner.tasks import load_task
    from planner.tasks.spectrum import grid_resolution

    cases = [({"ramp": True}, "square", 185), ({}, "square", 150), ({}, "circle", 100)]
    cases += [({}, "line", 100), ({"duration": 3.0, "length": 1.0}, "line", 60)]
    for params, name, expected in cases:
        task = load_task(name, **params)
        t = task.time_grid()
        assert default_intervals(task, t) == expected, (name, params)
    square = load_task("square", ramp=True)
    assert grid_resolution(square, np.linspace(0.0, 12.5, 186)).resolved


def test_horizon_classes_are_never_coarser_than_the_previous_plan():
    """The smallest class whose step is within 5 % of the previous plan's, or finer."""
    step = 12.5 / 200
    # wanted steps 104 (100 is 4 % coarser: taken), 136, 72, 32, 8, and 400 (beyond the
    # largest class: 200, the only case coarser than the previous plan)
    spans = (6.5, 8.5, 4.5, 2.0, 0.5, 25.0)
    assert [horizon_intervals(s, step) for s in spans] == [100, 140, 70, 35, 8, 200]
    assert set(HORIZON_CLASSES) >= {8, 25, 100, 200}
    for span in np.linspace(0.3, 12.4, 60):  # every horizon of a 12.5 s task
        n = horizon_intervals(span, step)
        assert span / n <= 1.05 * step or n == max(HORIZON_CLASSES)
        finer = [c for c in HORIZON_CLASSES if c < n]
        assert not finer or span / max(finer) > 1.05 * step  # the smallest such class
    assert [horizon_intervals(12.5 - t, step) for t in (4.0, 6.0, 8.0)] == [140, 100, 70]


def test_a_replan_keeps_the_plan_it_replaces_resolved(paper_robot, paper_dyn):
    """A plan on 100 intervals (0.125 s; the default before it followed the task)
    re-planned at 4 s with T1 + T5 failed: the horizon (8.5 s) gets 70 intervals
    (0.121 s), where the old nearest-in-ratio class of
    50 (0.17 s, under two nodes per period of the square's 3 Hz content) made an
    objective of 112 in 299 iterations with node-to-node alternating joint accelerations.
    Measured now: 15.5 in 29 iterations (the same re-plan of an ``N = 200`` plan at 140
    intervals: 8.8)."""
    first = planner.plan(
        paper_robot, TASK, method="udmp-nlp", options={"intervals": 100}, dynamics=paper_dyn
    )
    assert first.stats["grid"]["resolved"] is False  # 2.7 nodes per period of 2.96 Hz
    assert any(k == "grid" and "UNDER-RESOLVED" in v for k, v in first.summary_rows())
    again = planner.replan(
        first, 4.0, _state_at(first, 4.0, 1), faults=[("T1", 4.0), ("T5", 4.0)], dynamics=paper_dyn
    )
    assert again.stats["replan"]["intervals"] == 70 and again.stats["status"] == "ok"
    assert again.stats["grid"]["step"] == pytest.approx(8.5 / 70)
    # at most 1.5x the first plan's cost per second over the 8.5 s (measured: 0.9x)
    assert again.stats["objective"] < 1.5 * first.stats["objective"] * 8.5 / 12.5
    a = again.w_dot[:, 6:]  # joint accelerations: not alternating (measured 0.8; was 2.1)
    assert np.mean(np.abs(np.diff(a, axis=0))) < np.mean(np.abs(a[1:] + a[:-1]))


def test_a_replan_of_the_replan_keeps_the_origin_and_heading(replanned, paper_dyn, first):
    later = _state_at(replanned, 9.0, 2)
    third = planner.replan(replanned, 9.0, later, faults=FAULTS, dynamics=paper_dyn)
    np.testing.assert_allclose(third.task_origin, first.task_origin)
    assert third.stats["replan"]["heading"] == first.q[0, 5]
    assert third.stats["status"] == "ok"
    np.testing.assert_allclose(third.q[0], later["q"], atol=1e-9)


def test_without_a_plan_a_task_anchor_replans_cold(first, state, paper_dyn, paper_robot):
    anchor = planner.TaskAnchor(
        paper_robot, first.task_spec, first.task_origin, method="udmp-nlp", heading=0.0
    )
    cold = planner.replan(anchor, T_NOW, state, faults=FAULTS, dynamics=paper_dyn)
    info = cold.stats["replan"]
    assert info["previous"] == "anchor"  # no plan: the cold start of udmp-nlp
    assert info["warm_start"] == {"ik": "none"}.get(cold.stats["start"]["guess"], "primal")
    np.testing.assert_allclose(cold.q[0], state["q"], atol=1e-9)
    assert np.abs(cold.F[:, [0, 4]]).max() <= 1e-6 and cold.stats["status"] == "ok"


@pytest.mark.parametrize("method", ["udmp-closed-form", "pseudoinverse"])
def test_the_closed_forms_replan_from_any_state(method, paper_robot, paper_dyn):
    base = planner.plan(paper_robot, TASK, method=method, dynamics=paper_dyn)
    state = _state_at(base, T_NOW)
    new = planner.replan(base, T_NOW, state, faults=FAULTS, dynamics=paper_dyn)
    assert new.method == method and new.t[0] == T_NOW
    np.testing.assert_allclose(new.q[0], state["q"], atol=1e-9)
    assert np.abs(new.F[:, [0, 4]]).max() == 0.0  # the fault-aware allocation
    if method == "udmp-closed-form":
        # its closed-loop IK (e'' + 10 e' + 25 e = 0: e^-5t) takes the start error out:
        # 2 s later only the method's own residual of a few mm is left
        err = np.linalg.norm(new.ee - new.ee_ref, axis=1)
        assert err[0] > 0.03 and err[new.t > T_NOW + 2.0].max() < 0.25 * err[0]


def test_plan_files_keep_the_task(first, tmp_path):
    path = tmp_path / "p.npz"
    first.save(path)
    back = planner.Plan.load(path)
    assert back.task_spec == first.task_spec
    np.testing.assert_allclose(back.task_origin, first.task_origin)


def test_a_bad_task_origin_in_a_plan_file_is_refused(first, tmp_path):
    import json

    path = tmp_path / "bad.npz"
    arrays = {k: getattr(first, k) for k in ("t", "q", "w", "w_dot", "F", "ee", "ee_ref")}
    meta = {**first.meta(), "task_origin": [1.0, "x", 2.0]}
    np.savez(path, meta=np.array(json.dumps(meta, default=float)), **arrays)
    with pytest.raises(PlanFileError) as err:
        planner.Plan.load(path)
    assert err.value.field == "meta.task_origin"


@pytest.mark.parametrize(
    ("t_now", "field"),
    [(12.45, "t_now"), (-1.0, "t_now"), (float("nan"), "t_now"), (6.2, "state")],
)
def test_bad_replans_name_their_argument(first, state, t_now, field, paper_dyn):
    given = None if field == "state" else state
    with pytest.raises(InvalidRequestError) as err:
        planner.replan(first, t_now, given, dynamics=paper_dyn)
    assert err.value.field == field


def test_a_plan_that_does_not_record_its_task_is_refused(first, state):
    from dataclasses import replace

    old = replace(first, task_spec={}, task_origin=None)
    with pytest.raises(InvalidRequestError) as err:
        planner.replan(old, T_NOW, state)
    assert err.value.field == "previous" and "TaskAnchor" in err.value.message


def test_the_replan_start_allocates_the_forces_of_the_current(paper_robot, paper_dyn):
    """``reallocated_start`` in a current: the start thrust supplies the generalised forces
    of the previous trajectory in that water (as the NLP's rows have them), not those of
    still water. A vehicle holding the home pose in 0.2 m/s across: ``E F`` equals the
    inverse dynamics in the current to the QP's accuracy and is tens of newtons away from
    still water's (the drag of the water on the hull)."""
    from types import SimpleNamespace

    from planner.methods._nlp_replan import reallocated_start

    t = np.linspace(0.0, 2.0, 5)
    home = np.tile(np.asarray(paper_robot.home_q, dtype=float), (t.size, 1))
    still = SimpleNamespace(t=t, q=home, w=np.zeros_like(home), w_dot=np.zeros_like(home))
    current = np.array([0.0, 0.2, 0.0])
    start = reallocated_start(still, paper_robot, paper_dyn, (), 0.0, 0.1, current)
    E = np.asarray(paper_robot.allocation_matrix)
    supplied = start["F"] @ E.T
    in_current = paper_dyn.inverse_dynamics(home, still.w, still.w_dot, current=current)
    in_still = paper_dyn.inverse_dynamics(home, still.w, still.w_dot)
    assert np.abs(supplied - in_current).max() < 1e-3 * np.abs(in_current).max()
    assert np.abs(supplied - in_still)[:, :3].max() > 10.0
    default = reallocated_start(still, paper_robot, paper_dyn, (), 0.0, 0.1)
    assert np.abs(default["F"] @ E.T - in_still).max() < 1e-3 * np.abs(in_still).max()


def test_a_replan_that_fails_far_from_its_task_names_the_start_error_and_the_origin(
    paper_robot, paper_dyn
):
    """An anchor placed 10 km off (a wrong origin): the closed form diverges, and the
    error says how far the measured end-effector is from the task (it named neither)."""
    q = np.array(paper_robot.home_q)
    ee0 = np.asarray(paper_dyn.ee_position(q)).ravel()
    task = {"name": "line", "params": {"length": 1.0, "duration": 5.0}}
    anchor = planner.TaskAnchor(paper_robot, task, (ee0 + np.array([1e4, 0.0, 0.0])).tolist())
    with pytest.raises(SolverError) as err:
        planner.replan(anchor, 1.0, {"q": q.tolist()})
    assert "1e+04 m from the task at t = 1 s" in str(err.value)
    assert "is the origin right?" in str(err.value)

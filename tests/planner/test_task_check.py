"""A plan that does not follow its task is never "ok": the task check of every method."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError
from planner.plan_result import describe_violation
from planner.violations import TASK_TOL, task_violations

LINE = {"name": "line", "params": {"length": 1.0, "duration": 10.0}}


def _task(plan):
    return [v for v in plan.stats["violations"] if v["kind"] == "task"]


def test_the_task_check_judges_after_the_window_and_the_end_when_the_window_covers_all():
    t = np.linspace(0.0, 4.0, 5)
    error = np.array([0.5, 0.2, 0.01, 0.002, 0.001])
    assert task_violations(t, error, 0.01, window=2.0) == []  # 0.01 at t = 2 is within
    assert task_violations(t, error, None) == []  # no claim, no check
    assert task_violations(t, error, 0.01 - 2 * TASK_TOL, window=2.0)[0]["time"] == 2.0
    (v,) = task_violations(t, error, 0.01, window=1.0)
    assert (v["error"], v["time"], v["time_over"], v["checked_from"]) == (0.2, 1.0, 1.0, 1.0)
    assert not v["at_end"]
    (v,) = task_violations(t, np.array([0.5, 0.4, 0.3, 0.2, 0.1]), 0.01, window=9.0)
    assert v["at_end"] and (v["error"], v["time"], v["checked_from"]) == (0.1, 4.0, 4.0)
    assert "ends 0.1 m from the task" in describe_violation(v)
    assert task_violations(t, np.full(5, 0.5), 0.01, window=9.0)[0]["window"] == 9.0
    assert task_violations(t, np.array([0.5, 0.4, 0.3, 0.2, 0.005]), 0.01, window=9.0) == []


def test_a_closed_form_that_leaves_the_arm_behind_is_not_ok():
    """``damping`` 9999 m/rad: the pseudoinverse moves nothing, the end-effector stays
    where the 1 m line starts (it used to be "ok" and feasible)."""
    plan = planner.plan("paper-uvms", LINE, method="udmp-closed-form", options={"damping": 9999.0})
    assert plan.stats["status"] == "violations" and not plan.stats["feasible"]
    (v,) = _task(plan)
    assert v["error"] == pytest.approx(1.0, abs=0.01) and v["tolerance"] == 0.05
    assert v["time_over"] > 8.0 and v["window"] == 0.0
    assert "task: the end-effector is 1 m from the task" in describe_violation(v)


def test_closed_forms_that_follow_the_task_have_no_task_entry():
    for method in ("pseudoinverse", "udmp-closed-form"):
        plan = planner.plan("paper-uvms", LINE, method=method)
        assert _task(plan) == [] and plan.metrics["ee_error_max"] < 0.05
    # the option sets the claim: 0.5 mm is less than the UDMP closed form's 0.94 mm
    options = {"task_tolerance": 5e-4}
    plan = planner.plan("paper-uvms", LINE, method="udmp-closed-form", options=options)
    (v,) = _task(plan)
    assert v["tolerance"] == 5e-4 and v["error"] == pytest.approx(plan.metrics["ee_error_max"])


def test_the_closed_forms_judge_a_start_off_the_task_after_its_catch_up_time():
    """The unramped square starts moving at 0.58 m/s with the robot at rest: the error is
    judged from the vehicle's catch-up time on (2.9 s), not from t = 0."""
    options = {"task_tolerance": 0.02}  # more than after the window, less than before
    plan = planner.plan(
        "paper-uvms", {"name": "square"}, method="udmp-closed-form", options=options
    )
    err = np.linalg.norm(plan.ee - plan.ee_ref, axis=1)
    assert err.max() > 0.03 and err[plan.t >= 2.9].max() < 0.02
    assert _task(plan) == []  # judged from the window on: within 2 cm
    assert task_violations(plan.t, err, 0.02)[0]["time"] < 2.9  # from t = 0 it would not be


@pytest.mark.parametrize("value", [0.0, -1.0, 11.0, float("nan")])
def test_task_tolerance_has_a_range(value):
    with pytest.raises(InvalidRequestError) as err:
        planner.plan("paper-uvms", LINE, method="pseudoinverse", options={"task_tolerance": value})
    assert err.value.field == "options.task_tolerance"
    assert "out of range" in str(err.value) or "finite" in str(err.value)


@pytest.mark.slow
def test_an_nlp_plan_that_cannot_catch_up_within_its_horizon_is_not_ok():
    """A 2 s square at 3 m/s from rest: catching up takes the vehicle 8.1 s, so the band
    is relaxed over the whole plan and it ends 9 cm off the task (it used to be "ok")."""
    task = {"name": "square", "params": {"period": 2.0, "k": 0.5}}
    plan = planner.plan("paper-uvms", task, method="udmp-nlp", options={"intervals": 60})
    assert plan.stats["status"] == "violations"
    (v,) = _task(plan)
    assert v["at_end"] and v["window"] == pytest.approx(plan.stats["catch_up"]["window"])
    assert v["window"] > 2.0 and v["error"] > 0.05 and v["tolerance"] == 1e-3
    assert "longer than the plan" in describe_violation(v)

"""Closed loop with faults the plan was not told of (``simulate(..., replanning=...)``).

The plan is ``udmp-closed-form`` on a 1 m line in 6 s, made without faults; T1 and T5
fail at 2 s in the plant. The controller learns of them after the detection delay,
re-plans (the closed form, deterministic) from its measurement and switches when the
answer arrives. The expectations are the policy's timing rules, checked against the
control grid (100 Hz), and the references the controller flies, checked against an
independent ``planner.replan`` from the same measured state.
"""

from __future__ import annotations

import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError
from planner.simulation import ReplanPolicy, simulate
from planner.simulation.references import interp_columns

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

TASK = {"name": "line", "params": {"length": 1.0, "duration": 6.0}}
FAULTS = [("T1", 2.0), ("T5", 2.0)]
CONTROL_DT = 0.01


@pytest.fixture(scope="module")
def blind_plan(paper_robot):
    """The plan made without fault knowledge."""
    return planner.plan(paper_robot, TASK, method="udmp-closed-form")


def _run(robot, plan, policy):
    return simulate(
        robot, plan, faults=FAULTS, replanning=policy, thrusters="ideal", control_dt=CONTROL_DT
    )


@pytest.fixture(scope="module")
def fixed(paper_robot, blind_plan):
    """Detection after 0.2 s, a fixed latency of 0.3 s."""
    return _run(paper_robot, blind_plan, ReplanPolicy(detection_delay=0.2, latency=0.3))


def test_the_switch_happens_after_the_detection_delay_plus_the_latency(fixed):
    (event,) = fixed.metrics["replans"]
    assert fixed.metrics["replan_count"] == 1
    assert event["faults"] == ["T1", "T5"] and event["fault_time"] == 2.0
    assert event["detected"] == pytest.approx(2.2, abs=1e-9)
    assert event["requested"] == event["detected"]
    assert event["latency"] == 0.3 and event["status"] == "switched"
    assert event["switched"] == pytest.approx(2.5, abs=1e-9)


def test_a_zero_latency_switches_at_the_detection_step(paper_robot, blind_plan):
    """``latency = 0``: the answer is flown from the step that asked for it (the branch of
    :meth:`~planner.simulation.replanning.Replanner._detected` that switches at once),
    so the references change at 2.2 s, not one control step later."""
    run = _run(paper_robot, blind_plan, ReplanPolicy(detection_delay=0.2, latency=0.0))
    (event,) = run.metrics["replans"]
    assert event["status"] == "switched" and event["latency"] == 0.0
    assert event["switched"] == pytest.approx(2.2, abs=1e-9) == event["requested"]
    k = int(np.argmin(np.abs(run.t - 2.2)))
    old = interp_columns(blind_plan.t, blind_plan.q, run.t[k : k + 1])
    assert np.abs(run.q_ref[k] - old[0]).max() > 1e-6  # the new plan from step k on
    np.testing.assert_allclose(
        run.q_ref[k - 1], interp_columns(blind_plan.t, blind_plan.q, run.t[k - 1 : k])[0], atol=1e-9
    )


def test_the_controller_allocates_around_the_fault_from_its_detection(fixed, paper_robot):
    t = fixed.t[: len(fixed.mask)]
    i = [paper_robot.actuator_names.index(n) for n in ("T1", "T5")]
    known = fixed.mask[:, i]
    assert np.all(known[t < 2.2 - 1e-9] == 1.0) and np.all(known[t >= 2.2 - 1e-9] == 0.0)
    # between the fault and its detection the controller still commands the dead thrusters
    blind = (t >= 2.0) & (t < 2.2 - 1e-9)
    assert np.abs(fixed.F_cmd[blind][:, i]).max() > 0.0
    assert np.abs(fixed.F_cmd[t >= 2.2 - 1e-9][:, i]).max() <= 1e-6


def test_the_references_switch_to_the_replan_from_the_measured_state(
    fixed, blind_plan, paper_robot, paper_dyn
):
    t = fixed.t
    k = int(np.argmin(np.abs(t - 2.2)))  # the detection step: the measurement then
    state = {"q": fixed.q[k], "w": fixed.w[k]}
    new = planner.replan(blind_plan, 2.2, state, faults=FAULTS, dynamics=paper_dyn)
    before, after = t < 2.5 - 1e-9, (t >= 2.5 - 1e-9) & (t <= new.t[-1])
    old_ref = interp_columns(blind_plan.t, blind_plan.q, t[before])
    np.testing.assert_allclose(fixed.q_ref[before], old_ref, atol=1e-9)
    new_ref = interp_columns(new.t, new.q, t[after])
    np.testing.assert_allclose(fixed.q_ref[after], new_ref, atol=1e-9)
    # the re-plan differs from the old plan there (it is a real switch)
    assert np.abs(new_ref - interp_columns(blind_plan.t, blind_plan.q, t[after])).max() > 1e-4


def test_the_measured_latency_is_the_replans_wall_time(paper_robot, blind_plan):
    ro = _run(paper_robot, blind_plan, ReplanPolicy(detection_delay=0.1))
    (event,) = ro.metrics["replans"]
    assert event["detected"] == pytest.approx(2.1, abs=1e-9)
    assert event["latency"] == event["wall_time"] > 0.0
    lag = event["switched"] - event["requested"]
    assert event["latency"] - 1e-9 <= lag <= event["latency"] + CONTROL_DT + 1e-9


def test_without_replanning_only_the_allocation_adapts(paper_robot, blind_plan):
    ro = _run(paper_robot, blind_plan, ReplanPolicy(replan=False))
    (event,) = ro.metrics["replans"]
    assert event["requested"] is None and event["switched"] is None
    assert event["status"] == "not re-planned" and ro.metrics["replan_count"] == 0
    t = ro.t[: len(ro.q_ref)]
    np.testing.assert_allclose(ro.q_ref, interp_columns(blind_plan.t, blind_plan.q, t), atol=1e-9)


def test_a_foreseen_fault_is_not_replanned(paper_robot):
    plan = planner.plan(paper_robot, TASK, method="udmp-closed-form", faults=FAULTS)
    ro = simulate(paper_robot, plan, replanning=ReplanPolicy(), thrusters="ideal")
    assert ro.metrics["replans"] == [] and ro.metrics["replan_count"] == 0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"detection_delay": -0.1}, "replanning.detection_delay"),
        ({"latency": float("nan")}, "replanning.latency"),
        ({"start": "guess"}, "replanning.start"),
    ],
)
def test_bad_policies_name_their_field(kwargs, field):
    with pytest.raises(InvalidRequestError) as err:
        ReplanPolicy(**kwargs)
    assert err.value.field == field


def test_replanning_needs_the_computed_torque_controller(paper_robot, blind_plan):
    with pytest.raises(InvalidRequestError) as err:
        simulate(paper_robot, blind_plan, replanning=ReplanPolicy(), controller="saturation")
    assert err.value.field == "replanning"

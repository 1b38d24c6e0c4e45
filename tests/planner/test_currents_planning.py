"""Planning in a known current: every method, the refusal of a current beyond the
thrusters, the NLP with the current as a parameter, the wire, the check query, batches."""

from __future__ import annotations

import json

import numpy as np
import pytest

import models
import planner
from models.errors import InfeasibleProblemError, InvalidRequestError
from planner.batch.manifest import expand_sweep
from planner.requests import Environment
from service.check import check_reference
from service.processor import RequestProcessor

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

FAULTS = [("T1", 6.0), ("T5", 6.0)]
RAMPED = {"name": "square", "params": {"ramp": True}}
#: The NLP grid of tests whose subject is not the grid (the default follows the task).
N100 = {"intervals": 100}
LINE = {"name": "line", "params": {"length": 1.0, "duration": 6.0}}  # 1 m north in 6 s
CROSS = [0.0, 0.3, 0.0]  # 0.3 m/s towards east: across the vehicle (heading north)


def test_environment_current_is_declared_with_its_range():
    env = Environment.parse({"current": CROSS}, "environment")
    np.testing.assert_array_equal(env.current_ned, CROSS)
    assert Environment.parse({"current": [0, 0, 0]}, "environment").current_ned is None
    assert Environment.parse(None, "environment").current_ned is None
    for bad, field in (
        ({"current": [0.0, 6.0, 0.0]}, "environment.current[1]"),
        ({"current": [4.0, 4.0, 0.0]}, "environment.current"),
        ({"current": [0.0, 0.3]}, "environment.current"),
    ):
        with pytest.raises(InvalidRequestError) as info:
            Environment.parse(bad, "environment")
        assert info.value.field == field


@pytest.mark.parametrize("method", ["pseudoinverse", "udmp-closed-form"])
def test_closed_forms_pay_for_the_current_where_the_physics_says(paper_robot, paper_dyn, method):
    """The same 1 m line: against the current or across it costs more thrust than in still
    water; the plan's drag is the drag relative to the water (largest across it)."""

    def plan(current):
        env = None if current is None else {"current": current}
        return planner.plan(paper_robot, LINE, method=method, dynamics=paper_dyn, environment=env)

    still, against, across = plan(None), plan([-0.3, 0.0, 0.0]), plan(CROSS)
    assert against.metrics["effort_integral"] > 1.05 * still.metrics["effort_integral"]
    assert across.metrics["effort_integral"] > 1.1 * still.metrics["effort_integral"]
    assert across.metrics["drag_norm_integral"] > 5 * still.metrics["drag_norm_integral"]
    assert across.stats["current"]["towards_deg"] == pytest.approx(90.0)
    assert 0.0 < across.stats["current"]["hold_share"] < 1.0
    assert across.environment["current"] == CROSS
    np.testing.assert_array_equal(against.q[0], still.q[0])


def test_closed_form_feedforward_holds_station_against_the_current(paper_robot, paper_dyn):
    """A task that does not move: the feedforward is the station-keeping load of the
    dynamics in the current, interval by interval (it reaches the compiled scan)."""
    hold = {"waypoints": {"t": [0.0, 4.0], "p": [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], "dt": 0.1}}
    p = planner.plan(
        paper_robot,
        hold,
        method="pseudoinverse",
        dynamics=paper_dyn,
        environment={"current": CROSS},
    )
    E = np.asarray(paper_robot.allocation_matrix)
    load = paper_dyn.bias(p.q[:-1], p.w[:-1], current=np.array(CROSS))
    np.testing.assert_allclose(p.F @ E.T, load, atol=1e-6)
    assert load[:, 1].mean() < -70.0  # about 74 N of sway against 0.3 m/s, and the arm's
    still = planner.plan(paper_robot, hold, method="pseudoinverse", dynamics=paper_dyn)
    assert np.abs(still.F @ E.T - paper_dyn.bias(still.q[:-1], still.w[:-1])).max() < 1e-6
    assert np.abs((still.F @ E.T)[:, 1]).max() < 1.0


@pytest.mark.parametrize("method", ["udmp-closed-form", "udmp-nlp"])
def test_a_current_beyond_the_thrusters_is_refused_with_direction_and_numbers(paper_robot, method):
    with pytest.raises(InfeasibleProblemError) as info:
        planner.plan(
            paper_robot, RAMPED, method=method, faults=FAULTS, environment={"current": [2.0, 0, 0]}
        )
    msg = info.value.message
    assert info.value.field == "environment.current"
    assert "2 m/s towards 000 deg" in msg and "cannot be held" in msg
    assert "T1, T5 failed" in msg  # holds until the faults, from the grid interval of 6 s
    failed_from = float(msg.split("failed from t = ")[1].split(" s")[0])
    assert 6.0 - 0.13 < failed_from <= 6.0
    assert "surge" in msg and "hold at most" in msg
    held = float(msg.split("hold at most ")[1].split(" m/s")[0])
    assert 0.5 < held < 2.0


def test_nlp_in_a_cross_current_keeps_the_reserve_and_never_rebuilds(paper_robot):
    """The ramped square with T1 + T5 failing at 6 s in 0.3 m/s across: within 90 % of
    every limit, failed thrusters exactly zero, dynamics in the current satisfied; a second
    current is solved by the same build (the current is a parameter). On 100 intervals
    (the subject is the current, not the grid: the default 185 takes twice as long)."""
    p = planner.plan(
        paper_robot,
        RAMPED,
        method="udmp-nlp",
        faults=FAULTS,
        environment={"current": CROSS},
        options=N100,
    )
    assert p.stats["status"] == "ok" and p.stats["feasible"]
    limits = np.asarray(paper_robot.actuator_limits)
    assert np.all(p.F <= 0.9 * limits[:, 1] + 1e-6) and np.all(p.F >= 0.9 * limits[:, 0] - 1e-6)
    after = p.t[1:] > 6.0
    assert np.all(p.F[after][:, [0, 4]] == 0.0)
    # the plan holds in the current, not in still water: the sway it spends on the water
    dyn = models.Dynamics(paper_robot)
    E = np.asarray(paper_robot.allocation_matrix)
    mid = lambda x: 0.5 * (x[1:] + x[:-1])  # noqa: E731 (interval means, as p.F)
    tau = mid(dyn.inverse_dynamics(p.q, p.w, p.w_dot, current=np.array(CROSS)))
    tau_still = mid(dyn.inverse_dynamics(p.q, p.w, p.w_dot))
    supplied = p.F @ E.T
    err_current = np.abs(supplied - tau)[:, :3].mean()
    err_still = np.abs(supplied - tau_still)[:, :3].mean()
    assert err_current < 0.2 * err_still and err_still > 30.0
    assert p.stats["current"]["hold_share"] > 0.05
    other = planner.plan(
        paper_robot,
        RAMPED,
        method="udmp-nlp",
        faults=FAULTS,
        environment={"current": [0.2, -0.2, 0.0]},
        options=N100,
    )
    assert other.stats["cache"] == "memory" and other.stats["status"] == "ok"
    assert np.all(other.F <= 0.9 * limits[:, 1] + 1e-6)
    assert np.all(other.F >= 0.9 * limits[:, 0] - 1e-6)
    assert np.all(other.F[after][:, [0, 4]] == 0.0)
    print(
        f"NLP solve in 0.3 m/s: {p.stats['ipopt_time']:.2f} s ({p.stats['iterations']} it); "
        f"in [0.2, -0.2, 0]: {other.stats['ipopt_time']:.2f} s ({other.stats['iterations']} it)"
    )


def test_the_wire_plans_in_the_current_and_the_check_query_uses_it(paper_robot, paper_dyn):
    proc = RequestProcessor(default_planning_time=20.0)
    body = {
        "schema": "uvms-planner/plan-request/1",
        "robot": "paper-uvms",
        "task": LINE,
        "method": "pseudoinverse",
        "environment": {"current": CROSS},
    }
    reply = json.loads(proc.process("plan", json.dumps(body).encode()).body)
    assert reply["stats"]["status"] == "ok", reply
    assert reply["stats"]["current"]["current"] == CROSS
    bad = {**body, "environment": {"current": [0.0, 9.0, 0.0]}}
    err = json.loads(proc.process("plan", json.dumps(bad).encode()).body)
    assert (err["code"], err["field"]) == ("invalid_request", "environment.current[1]")
    p = planner.plan(paper_robot, LINE, method="pseudoinverse", dynamics=paper_dyn)
    args = (paper_robot, p.t, p.q, p.w, p.w_dot)
    still = check_reference(*args, dynamics=paper_dyn)
    across = check_reference(*args, dynamics=paper_dyn, environment={"current": CROSS})
    sway = {a["name"]: abs(a["peak"]) for a in across["actuators"]}
    sway_still = {a["name"]: abs(a["peak"]) for a in still["actuators"]}
    assert sway["T3"] > sway_still["T3"] + 20.0  # the sway thrusters hold it


def test_a_batch_sweep_carries_the_environment_to_every_job():
    jobs = expand_sweep(
        {
            "robots": ["paper-uvms"],
            "tasks": ["square"],
            "methods": ["pseudoinverse", "udmp-closed-form"],
            "environment": {"current": CROSS},
        }
    )
    assert len(jobs) == 2 and all(j["environment"] == {"current": CROSS} for j in jobs)


@pytest.mark.parametrize(
    "faults, environment, field",
    [
        (FAULTS, {"current": [2.0, 0, 0]}, "environment.current"),
        ([("T2", 0.0), ("T4", 0.0)], None, "faults"),
    ],
)
def test_the_nlp_refuses_before_it_builds(paper_robot, monkeypatch, faults, environment, field):
    """A current the healthy thrusters cannot hold, or faults that leave a direction
    without authority, are refused before any NLP build (a cache miss compiles for
    seconds: a request that cannot be planned must not pay for one) and before the
    closed-form initial guess (the refusal is the NLP's own, with its reserve)."""
    from planner.methods.pseudoinverse import Pseudoinverse
    from planner.methods.udmp_closed_form import UDMPClosedForm
    from problems.trajectory import TrajectoryNLP

    def no_build(*args, **kwargs):
        raise AssertionError("the NLP was built for a request it refuses")

    def no_guess(*args, **kwargs):
        raise AssertionError("an initial guess was planned for a request the NLP refuses")

    monkeypatch.setattr(TrajectoryNLP, "build", no_build)
    monkeypatch.setattr(UDMPClosedForm, "plan", no_guess)
    monkeypatch.setattr(Pseudoinverse, "plan", no_guess)
    with pytest.raises(InfeasibleProblemError) as info:
        planner.plan(
            paper_robot,
            RAMPED,
            method="udmp-nlp",
            faults=faults,
            environment=environment,
            options={"initial_guess": "udmp-closed-form"},
        )
    assert info.value.field.startswith(field)

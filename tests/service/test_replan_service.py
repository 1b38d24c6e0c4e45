"""Re-plans over the wire (``replan: {"from", "t", "origin"}``) and the service's plan store.

Real servers on loopback (see tests/test_service.py). The closed form is deterministic,
so a re-plan over the wire must equal :func:`planner.replan` run here: from the plan
when the service holds it, from a :class:`planner.TaskAnchor` at the plan's task origin
when it does not (a store of size 0; the client sends the origin of the plan it got).
"""

from __future__ import annotations

import json
from argparse import ArgumentParser

import numpy as np
import pytest
from test_replan import _state_at  # tests/ is on sys.path under pytest
from test_service import LIGHT, running_server

import planner
from models.errors import InvalidRequestError
from service import PlannerClient
from service.cli import add_request_arguments, run_request
from service.plan_store import PlanStore, StoredPlan, replan_source

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

ROBOT = "paper-uvms"
TASK = {"name": "square", "params": {"ramp": True}}
FAULTS = [("T1", 6.0), ("T5", 6.0)]
T_NOW = 6.2
ARRAYS = ("t", "q", "w", "w_dot", "F", "ee", "ee_ref")


@pytest.fixture(scope="module")
def pooled():
    """A process pool of two workers: the plan is held by the server, not the worker."""
    with running_server(workers=2, warm=False) as (server, endpoint):
        with PlannerClient(endpoint, timeout=30.0) as client:
            yield server, client, endpoint


@pytest.fixture(scope="module")
def forgetful():
    """A service that keeps no plans."""
    with running_server(plan_store_size=0, **LIGHT) as (server, endpoint):
        with PlannerClient(endpoint, timeout=60.0) as client:
            yield server, client


@pytest.fixture(scope="module")
def local(paper_robot, paper_dyn):
    return planner.plan(paper_robot, TASK, method="udmp-closed-form", dynamics=paper_dyn)


def _same(got: planner.Plan, want: planner.Plan) -> None:
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)


def test_a_held_plan_is_replanned_from_as_here(pooled, local, paper_dyn):
    server, client, _ = pooled
    first = client.plan_reply(
        planner.requests.PlanRequest(robot=ROBOT, task=TASK, method="udmp-closed-form", id="p1")
    )
    _same(first.plan, local)
    assert len(server.store) >= 1
    state = _state_at(local, T_NOW)
    reply = client.replan("p1", T_NOW, state, FAULTS, id="p1-re")
    info = reply.plan.stats["replan"]
    assert info["held"] is True and info["from"] == "p1" and info["previous"] == "plan"
    _same(reply.plan, planner.replan(local, T_NOW, state, faults=FAULTS, dynamics=paper_dyn))
    assert reply.plan.t[0] == T_NOW and np.abs(reply.plan.F[:, [0, 4]]).max() == 0.0
    # the re-plan is kept in turn: a re-plan of the re-plan is warm too
    later = _state_at(reply.plan, 9.0, 3)
    again = client.replan("p1-re", 9.0, later, FAULTS)
    assert again.plan.stats["replan"]["held"] is True
    np.testing.assert_allclose(again.plan.stats["replan"]["origin"], local.task_origin)


def test_without_the_plan_the_service_replans_cold_from_the_origin(forgetful, local, paper_robot):
    server, client = forgetful
    client.plan(ROBOT, TASK, "udmp-closed-form", id="f1")
    assert len(server.store) == 0  # keeps none
    state = _state_at(local, T_NOW)
    reply = client.replan("f1", T_NOW, state, FAULTS)
    info = reply.plan.stats["replan"]
    assert info["held"] is False and info["previous"] == "anchor"
    np.testing.assert_allclose(info["origin"], local.task_origin)
    anchor = planner.TaskAnchor(paper_robot, TASK, local.task_origin, heading=local.q[0, 5])
    _same(reply.plan, planner.replan(anchor, T_NOW, state, faults=FAULTS))


def test_uvms_plan_request_replans_from_an_id(pooled, local, paper_dyn, tmp_path):
    _, client, endpoint = pooled
    client.plan(ROBOT, TASK, "udmp-closed-form", id="c1")
    state = _state_at(local, T_NOW)
    out = tmp_path / "re.npz"
    argv = ["--connect", endpoint, "--task", "square", "--task-params", '{"ramp": true}']
    argv += ["--replan-from", "c1", "--t", str(T_NOW), "--fault", "T1@6", "--fault", "T5@6"]
    argv += ["--start-state", json.dumps({k: v.tolist() for k, v in state.items()})]
    argv += ["--out", str(out), "--timeout", "20"]
    assert run_request(add_request_arguments(ArgumentParser()).parse_args(argv)) == 0
    want = planner.replan(local, T_NOW, state, faults=FAULTS, dynamics=paper_dyn)
    _same(planner.Plan.load(out), want)


def test_an_unknown_id_without_origin_places_the_task_through_the_measured_end_effector(
    forgetful, local, paper_dyn
):
    _, client = forgetful
    state = _state_at(local, T_NOW)
    reply = client.replan("never-sent", T_NOW, state, FAULTS, robot=ROBOT, task=TASK)
    assert reply.plan.stats["replan"]["held"] is False
    ee0 = np.asarray(paper_dyn.ee_position(state["q"])).ravel()
    np.testing.assert_allclose(reply.plan.ee_ref[0], ee0, atol=1e-9)  # start error 0 there


def test_a_client_that_did_not_send_the_plan_gives_its_origin(forgetful, local, paper_robot):
    """Another process's plan (the mission software restarted): the origin is an argument."""
    _, client = forgetful
    state = _state_at(local, T_NOW)
    reply = client.replan(
        "sent-elsewhere", T_NOW, state, FAULTS, robot=ROBOT, task=TASK, origin=local.task_origin
    )
    info = reply.plan.stats["replan"]
    assert info["held"] is False and info["previous"] == "anchor"
    np.testing.assert_allclose(info["origin"], local.task_origin)
    anchor = planner.TaskAnchor(paper_robot, TASK, local.task_origin, heading=local.q[0, 5])
    _same(reply.plan, planner.replan(anchor, T_NOW, state, faults=FAULTS))


def test_a_replan_naming_a_plan_of_another_task_is_refused(pooled, local):
    _, client, _ = pooled
    client.plan(ROBOT, TASK, "udmp-closed-form", id="p2")
    other = {"name": "square", "params": {"ramp": True, "harmonics": 5}}
    with pytest.raises(InvalidRequestError) as err:
        client.replan("p2", T_NOW, _state_at(local, T_NOW), FAULTS, task=other)
    assert err.value.field == "replan.from"


@pytest.mark.parametrize("t", [12.5, -1.0])
def test_a_replan_time_outside_the_task_names_replan_t(pooled, local, t):
    _, client, _ = pooled
    client.plan(ROBOT, TASK, "udmp-closed-form", id="p3")
    with pytest.raises(InvalidRequestError) as err:
        client.replan("p3", t, _state_at(local, T_NOW), FAULTS)
    assert err.value.field == "replan.t"


def test_the_nlp_warm_starts_from_a_held_plan_and_solves_cold_without(forgetful):
    with running_server(**LIGHT) as (_, endpoint), PlannerClient(endpoint, timeout=120.0) as client:
        opts = {"intervals": 50}
        plan = client.plan(ROBOT, TASK, "udmp-nlp", options=opts, id="n1", allowed_planning_time=90)
        state = _state_at(plan, T_NOW)
        warm = client.replan("n1", T_NOW, state, FAULTS, allowed_planning_time=90).plan
    fields = {"robot": ROBOT, "task": TASK, "method": "udmp-nlp", "options": opts}
    cold = forgetful[1].replan("n1", T_NOW, state, FAULTS, **fields).plan
    assert warm.stats["replan"]["held"] is True and warm.stats["replan"]["warm_start"] == "primal"
    assert cold.stats["replan"]["held"] is False  # cold: udmp-nlp's own start
    assert cold.stats["replan"]["warm_start"] == {"ik": "none"}.get(
        cold.stats["start"]["guess"], "primal"
    )
    for p in (warm, cold):
        np.testing.assert_allclose(p.q[0], state["q"], atol=1e-9)
        assert p.stats["status"] == "ok" and np.abs(p.F[:, [0, 4]]).max() <= 1e-6


# ----------------------------------------------------------------------- the store


def _entry(local: planner.Plan) -> StoredPlan:
    return StoredPlan.of(local, "key")


def test_the_store_keeps_the_most_recently_used_within_its_count(local):
    store = PlanStore(max_plans=2)
    for key in ("a", "b"):
        store.put(key, _entry(local))
    assert store.get("a") is not None  # now b is the least recently used
    store.put("c", _entry(local))
    assert store.get("b") is None and store.get("a") is not None and len(store) == 2
    store.put("a", _entry(local))  # a newer plan under the same id replaces the older
    assert len(store) == 2 and store.nbytes == 2 * _entry(local).nbytes


def test_the_store_keeps_within_its_bytes_and_drops_a_plan_larger_than_them(local):
    one = _entry(local).nbytes
    store = PlanStore(max_plans=10, max_bytes=int(2.5 * one))
    for key in "abc":
        store.put(key, _entry(local))
    assert len(store) == 2 and store.get("a") is None and store.nbytes <= 2.5 * one
    small = PlanStore(max_bytes=one - 1)
    small.put("a", _entry(local))
    assert len(small) == 0 and small.nbytes == 0


def test_a_stored_plan_is_its_arrays_plus_a_fixed_overhead(local):
    e = _entry(local)
    arrays = sum(getattr(local, k).nbytes for k in ARRAYS)
    assert e.nbytes == arrays + 4096 and e.plan.metrics == {}


@pytest.mark.parametrize(
    ("kind", "body", "key"),
    [
        ("plan", {"replan": {"from": "x", "t": 1.0}}, "x"),
        ("plan", {"replan": {"from": 3}}, None),
        ("check", {"replan": {"from": "x"}}, None),
        ("plan", {"robot": "paper-uvms"}, None),
    ],
)
def test_the_store_finds_the_plan_a_body_names(kind, body, key):
    assert replan_source(kind, json.dumps(body).encode()) == key
    assert replan_source("plan", b'{"replan": ') is None


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"max_plans": -1}, "plan_store_size"), ({"max_bytes": float("nan")}, "plan_store_mb")],
)
def test_bad_store_bounds_name_their_option(kwargs, field):
    with pytest.raises(InvalidRequestError) as err:
        PlanStore(**kwargs)
    assert err.value.field == field

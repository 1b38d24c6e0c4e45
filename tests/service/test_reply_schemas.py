"""Every shipped schema file validates the real replies of its kind, and every reply decodes.

The replies are made by the service's own code (:class:`service.processor.RequestProcessor`,
:meth:`service.server.PlannerServer.status_reply`), not written by hand, and checked
against ``service/schemas/<kind>.json`` as a client in another language would. (Before
replies were encoded from their models, ``check-reply.json`` rejected every check reply:
it lacked ``joint_limits``, ``kinematics``, ``surface``, ``under_water`` and
``within_joint_limits``.)
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from planner.requests.schema_ids import kind_of
from service import wire
from service.processor import RequestProcessor
from service.replies import REPLIES
from service.server import PlannerServer

#: Plans and checks closed-form references through the processor: ~4 s with its fixture.
pytestmark = pytest.mark.slow

SCHEMAS = Path(wire.__file__).parent / "schemas"
ROBOT = "paper-uvms"


def schema_errors(kind: str, body: Any) -> list[str]:
    schema = json.loads((SCHEMAS / f"{kind}.json").read_text(encoding="utf-8"))
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(body)]


@pytest.fixture(scope="module")
def processor() -> RequestProcessor:
    return RequestProcessor(robots=[ROBOT])


def _plan_body(**fields: Any) -> bytes:
    body = {"schema": wire.PLAN_REQUEST, "robot": ROBOT, "task": "square", **fields}
    return json.dumps(body).encode()


@pytest.fixture(scope="module")
def replies(processor: RequestProcessor) -> list[tuple[str, str, dict]]:
    """``(what, schema kind, body)`` of real replies of every kind."""
    out = []

    def answer(what: str, kind: str, payload: bytes | None = None, previous: Any = None) -> dict:
        outcome = processor.process(kind, payload or b"", previous=previous)
        body = json.loads(outcome.body)
        out.append((what, kind_of(body["schema"]), body))
        return body

    kept = processor.process("plan", _plan_body(id="p1", method="pseudoinverse"))
    out.append(("plan", "plan-reply", json.loads(kept.body)))
    held, k = kept.keep.plan, 100  # what the service keeps for re-plans
    replan = _plan_body(
        method="pseudoinverse",
        start_state={"q": held.q[k].tolist(), "w": held.w[k].tolist()},
        faults=[{"actuator": "T1", "time": 4.0}],
        replan={"from": "p1", "t": float(held.t[k])},
    )
    body = answer("re-plan from a held plan", "plan", replan, previous=kept.keep)
    assert body["stats"]["replan"]["held"] is True
    q = held.q.copy()
    q[40:60, 6] += 4.0  # a joint past its limits
    q[80:90, 2] = -2.0  # the hull out of the water
    check = {
        "schema": wire.CHECK_REQUEST,
        "robot": ROBOT,
        "reference": {
            "t": wire.encode_array(held.t),
            "q": wire.encode_array(q),
            "w": wire.encode_array(held.w),
            "w_dot": wire.encode_array(held.w_dot),
        },
        "faults": [{"actuator": 0, "time": 5.0}],
        "environment": {"seabed": {"depth": 7.0}},
    }
    body = answer("check", "check", json.dumps(check).encode())
    assert body["joint_limits"] and body["surface"] and body["collisions"]  # lists filled
    for what, payload in (
        ("error: malformed", b"{"),
        ("error: unknown key", _plan_body(colour="red")),
        ("error: unknown robot", _plan_body(robot="nope")),
        (
            "error: refused",
            _plan_body(task={"name": "square", "params": {"dt": 1e-4}}, allowed_planning_time=0.01),
        ),
    ):
        answer(what, "plan", payload)
    answer("robots", "robots")
    answer("tasks", "tasks")
    server = PlannerServer(robots=[ROBOT], workers=1, warm=False)
    out.append(("status", "status-reply", server.status()))
    return out


def test_every_shipped_schema_has_real_replies_here(replies):
    kinds = {kind for _, kind, _ in replies}
    assert kinds == set(REPLIES), f"no real reply checked for {set(REPLIES) - kinds}"


def test_every_real_reply_validates_against_its_shipped_schema(replies):
    bad = {what: schema_errors(kind, body)[:3] for what, kind, body in replies}
    assert {k: v for k, v in bad.items() if v} == {}


def test_every_real_reply_decodes_into_its_model(replies):
    for what, kind, body in replies:
        model = REPLIES[kind].decode(body)
        assert model.as_json() == json.loads(json.dumps(body)), what  # and encodes back


def test_a_schema_rejects_a_reply_that_lost_a_field(replies):
    _, kind, body = next(r for r in replies if r[1] == "check-reply")
    assert schema_errors(kind, {k: v for k, v in body.items() if k != "kinematics"})
    with pytest.raises(Exception, match="malformed check reply"):
        REPLIES[kind].decode({k: v for k, v in body.items() if k != "kinematics"})

"""Physical ranges of request numbers, full-match patterns, and no "ok" reply with garbage.

Regression tests of issue 16, items 3, 4 and 6: each request below was answered
``internal`` or ``ok`` with a wrong or non-finite plan before the ranges were declared.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError, SolverError
from planner.methods.registry import get_method, method_names
from planner.requests import PlanRequest
from planner.requests.named_tasks import NAMED_TASKS
from planner.tasks.blends import parabolic_blend_path
from service import schema_files
from service.processor import RequestProcessor

SCHEMAS = Path(__file__).resolve().parents[2] / "service" / "schemas"
PROCESSOR = RequestProcessor(default_planning_time=20.0)


def _reply(robot: str, task: Any, method: str = "pseudoinverse", **extra: Any) -> dict:
    body = {"schema": "uvms-planner/plan-request/1", "robot": robot, "task": task}
    outcome = PROCESSOR.process("plan", json.dumps({**body, "method": method, **extra}).encode())
    return json.loads(outcome.body)


def _waypoints(t: list[float], p: list[list[float]]) -> dict:
    return {"waypoints": {"t": t, "p": p}}


# ------------------------------------------------------------ item 3: no internal errors


@pytest.mark.parametrize("t", [[0.0, 1e-300], [5e-324, 1e-300]])
def test_waypoint_times_closer_than_a_millisecond_are_refused(t):
    task = _waypoints(t, [[0, 0, 0], [1, 0, 0]])
    reply = _reply("paper-uvms", task)
    assert (reply["code"], reply["field"]) == ("invalid_request", "task.waypoints.t[1]")
    assert "0.001 s apart" in reply["message"]
    with pytest.raises(InvalidRequestError, match=r"apart") as info:
        planner.plan("paper-uvms", task, method="pseudoinverse")
    assert info.value.field == "task.waypoints.t[1]"
    with pytest.raises(InvalidRequestError, match=r"apart"):  # the direct API too
        parabolic_blend_path(t, [[0, 0, 0], [1, 0, 0]])


# ---------------------------------------------------------- item 4: no "ok" with garbage

GARBAGE = {
    "odin samples at 1e300": (
        "odin",
        {"samples": {"t": [0.0, 1.0, 2.0], "p": [[0, 0, 0], [1e300, 0, 0], [0, 0, 1]]}},
        {},
        "task.samples.p[1][0]",
    ),
    "line direction overflowing its norm": (
        "paper-uvms",
        {"name": "line", "params": {"direction": [1e308, 1e308, 0.0]}},
        {},
        "task.params.direction[0]",
    ),
    "start q[0] = 1e308": (
        "paper-uvms",
        "square",
        {"start_state": {"q": [1e308, 0, 0, 0, 0, 0, 0, 0, 0]}},
        "start_state.q[0]",
    ),
    "waypoint times [0, 1e-300, 5]": (
        "paper-uvms",
        _waypoints([0.0, 1e-300, 5.0], [[0, 0, 0], [1, 0, 0], [2, 0, 0]]),
        {},
        "task.waypoints.t[1]",
    ),
    "drag scale 1e300": (
        "paper-uvms",
        "square",
        {"options": {"drag_scale": 1e300}},
        "options.drag_scale",
    ),
    "subnormal hover time": (
        "odin",
        {"name": "odin-depth-sway-surge", "params": {"hover_time": 5e-324}},
        {},
        "task.params.hover_time",
    ),
    "actuator limits 1e300": (
        "odin",
        "odin-depth-sway-surge",
        {"actuator_limits": {"T1": [-1e300, 1e300]}},
        "actuator_limits.T1",
    ),
}  # fmt: skip


@pytest.mark.parametrize("label", list(GARBAGE))
def test_values_outside_their_physical_range_are_refused(label):
    robot, task, extra, field = GARBAGE[label]
    reply = _reply(robot, task, **extra)
    assert (reply["code"], reply["field"]) == ("invalid_request", field), reply
    assert "range" in reply["message"] or "apart" in reply["message"]


def test_a_short_first_segment_keeps_the_whole_path():
    """[0, 1e-300, 5] gave a path of 1 m instead of 2 m (its first segment was dropped);
    1 ms is the shortest segment allowed, and it is kept."""
    task = planner.load_task(_waypoints([0.0, 1e-3, 5.0], [[0, 0, 0], [1, 0, 0], [2, 0, 0]]))
    ends = task.position(np.array([0.0, 5.0]))
    np.testing.assert_allclose(ends[1] - ends[0], [2.0, 0.0, 0.0], atol=1e-9)
    assert task.position(np.array([0.5]))[0, 0] > 1.0  # past the first waypoint early on


@pytest.mark.slow
def test_a_diverging_plan_is_a_solver_error_not_an_ok_reply():
    """The closed-form IK with a 1 s step on a 2 s circle diverges (it was "ok" with NaN).

    The closed forms watch their own end-effector error and stop at the first step where it
    exceeds the task's size (issue 12); a trajectory that still reaches ``finish`` with a
    non-finite array is refused there (``non-finite``, naming the array).
    """
    task = {"name": "circle", "params": {"diameter": 2.0, "period": 2.0, "dt": 1.0}}
    reply = _reply("odin", task, method="udmp-closed-form")
    assert reply["code"] == "solver_failed" and "diverged at t = " in reply["message"], reply
    assert reply["field"] == "task"
    with pytest.raises(SolverError, match=r"diverged at t = 1\.000 s") as info:
        planner.plan("odin", task, method="udmp-closed-form")
    assert info.value.field == "task"


# -------------------------------------------------- every number has a documented range


def _numbers_without_range(node: Any, path: str, out: list[str]) -> None:
    if isinstance(node, dict):
        if node.get("type") in ("number", "integer") and "enum" not in node:
            low = "minimum" in node or "exclusiveMinimum" in node
            high = "maximum" in node or "exclusiveMaximum" in node
            if not (low and high):
                out.append(path)
        for key, value in node.items():
            _numbers_without_range(value, f"{path}/{key}", out)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            _numbers_without_range(value, f"{path}/{i}", out)


# shape entries of the compact array form are checked against each field's own limit;
# max_wall_time may be infinite (no limit: the request's budget bounds every solve), and
# so may heading_band (no band: yaw is free);
# option and task-parameter values (patternProperties) are checked by the method's and the
# task's own models, which are walked here too
_EXEMPT = (
    "/compact_array/properties/shape/items",
    "/max_wall_time/",
    "/heading_band/",
    "/patternProperties/",
)


def test_every_request_number_has_a_declared_range():
    schemas = {"plan-request": schema_files.generate()["plan-request"]}
    schemas["check-request"] = schema_files.generate()["check-request"]
    for name in method_names():
        schemas[f"options of {name}"] = get_method(name).options_type.model_json_schema()
    for name, model in NAMED_TASKS.items():
        schemas[f"params of {name}"] = model.model_json_schema()
    missing: list[str] = []
    for label, schema in schemas.items():
        _numbers_without_range(schema, label, missing)
    missing = [m for m in missing if not any(e in m + "/" for e in _EXEMPT)]
    assert missing == [], missing


def test_range_errors_name_the_field_and_the_range():
    with pytest.raises(InvalidRequestError) as info:
        PlanRequest.parse(
            {"robot": "odin", "task": "square", "faults": [{"actuator": 0, "time": 1e9}]}
        )
    assert info.value.field == "faults[0].time"
    assert info.value.message == "faults[0].time = 1e+09 is out of range; must be <= 8.64e+04"


# ---------------------------------------------------------- item 6: full-match patterns

_VALIDATOR = jsonschema.Draft202012Validator(
    json.loads((SCHEMAS / "plan-request.json").read_text())
)


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("id", "leg-1\n"),
        ("robot", "paper-uvms\n"),
        ("task", "square\n"),
        ("method", "pseudoinverse\n"),
    ],
)
def test_trailing_newlines_are_refused_by_schema_and_decoder(key, value):
    request = {"schema": "uvms-planner/plan-request/1", "robot": "paper-uvms", "task": "square"}
    request[key] = value
    assert list(_VALIDATOR.iter_errors(request)) != [], key
    with pytest.raises(InvalidRequestError) as info:
        PlanRequest.parse(request)
    assert info.value.field.startswith(key)
    request[key] = value.rstrip("\n")
    assert list(_VALIDATOR.iter_errors(request)) == []
    PlanRequest.parse(request)


def test_option_keys_and_actuator_names_are_full_matches():
    request = {"schema": "uvms-planner/plan-request/1", "robot": "paper-uvms", "task": "square"}
    for extra in ({"options": {"kp\n": 1.0}}, {"actuator_limits": {"T1\n": [-1.0, 1.0]}}):
        assert list(_VALIDATOR.iter_errors({**request, **extra})) != [], extra
        with pytest.raises(InvalidRequestError):
            PlanRequest.parse({**request, **extra})

"""The wire layer: strict decoding, compact arrays, error bodies, JSON Schemas, fuzzing.

No Zenoh here: these tests run the decoder and encoders on bytes.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from models.errors import (
    InfeasibleProblemError,
    InvalidRequestError,
    PlanningTimeout,
    SolverError,
    UnknownNameError,
    UVMSPlannerError,
)
from planner import Plan
from service import schema_files, wire
from service.errors import ServiceBusyError, ServiceError

SCHEMAS = Path(wire.__file__).parent / "schemas"

MINIMAL = {
    "schema": "uvms-planner/plan-request/1",
    "robot": "paper-uvms",
    "task": {"name": "square"},
    "method": "udmp-closed-form",
}


def b(obj: Any) -> bytes:
    return json.dumps(obj).encode()


def full_request() -> dict[str, Any]:
    """A request using every optional field (waypoints task, compact arrays)."""
    t = np.array([0.0, 5.0, 10.0])
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.5]])
    return {
        "schema": "uvms-planner/plan-request/1",
        "id": "mission-42/leg:3",
        "robot": "paper-uvms",
        "task": {"waypoints": {"t": wire.encode_array(t), "p": p.tolist(), "blend_time": 1.0}},
        "method": "udmp-nlp",
        "start_state": {"q": [0.0] * 9, "w": [0.0] * 9},
        "faults": [{"actuator": 0, "time": 6.0}, {"actuator": "T5", "time": 6.0}],
        "actuator_limits": {"T1": [-300.0, 300.0]},
        "options": {"max_iter": 200, "terminal_rest": True, "rate_limits": [50.0, 60.0]},
        "allowed_planning_time": 10.0,
    }


# --------------------------------------------------------------------------- arrays


@pytest.mark.parametrize(
    "a",
    [
        np.arange(12.0).reshape(4, 3),
        np.array([1.5, -2.25, 1e-300, 1.7976931348623157e308]),
        np.zeros((0, 9)),
        np.asfortranarray(np.arange(6.0).reshape(2, 3)),
    ],
)
def test_compact_array_round_trip_is_bit_exact(a):
    enc = wire.encode_array(a)
    assert enc["dtype"] == "float64" and enc["shape"] == list(a.shape)
    out = wire.decode_array(enc, "x", ndim=a.ndim, max_rows=10)
    assert out.dtype == np.float64 and out.shape == a.shape
    np.testing.assert_array_equal(out, a)
    assert out.flags.writeable


def test_compact_array_is_little_endian_row_major():
    # 1.0 is 0x3FF0000000000000: little-endian bytes end with f0 3f.
    enc = wire.encode_array(np.array([[1.0, 2.0]]))
    raw = base64.b64decode(enc["data"])
    assert raw[:8] == bytes([0, 0, 0, 0, 0, 0, 0xF0, 0x3F])
    assert raw[8:] == np.array([2.0], dtype="<f8").tobytes()


@pytest.mark.parametrize(
    ("obj", "field"),
    [
        ({"dtype": "float32", "shape": [1], "data": "AAAAAA=="}, "x"),
        ({"dtype": "float64", "shape": [2], "data": "AAAAAAAA8D8="}, "x.data"),  # 1 of 2
        ({"dtype": "float64", "shape": [1], "data": "!!!!!!!!!!!="}, "x.data"),
        ({"dtype": "float64", "shape": [-1], "data": ""}, "x.shape"),
        ({"dtype": "float64", "shape": [1, 1], "data": "AAAAAAAA8D8="}, "x.shape"),  # ndim
        ({"dtype": "float64", "shape": [1], "data": "AAAAAAAA+H8="}, "x[0]"),  # NaN
        ({"dtype": "float64", "shape": [1], "data": "AAAAAAAA8D8=", "x": 1}, "x.x"),
        ([1.0, True], "x"),
        ([1.0, "2"], "x"),
        ("1,2", "x"),
    ],
)
def test_bad_arrays_are_refused_with_their_field(obj, field):
    with pytest.raises(InvalidRequestError) as info:
        wire.decode_array(obj, "x", ndim=1, max_rows=10)
    assert info.value.field == field


def test_array_row_limit_is_checked_before_decoding():
    huge = {"dtype": "float64", "shape": [10**12], "data": ""}
    with pytest.raises(InvalidRequestError, match="at most 100 allowed"):
        wire.decode_array(huge, "t", ndim=1, max_rows=100)


# --------------------------------------------------------------------------- requests


def test_minimal_request_decodes_with_defaults():
    req = wire.decode_plan_request(b(MINIMAL))
    assert req == wire.PlanRequest(robot="paper-uvms", task={"name": "square"})
    assert req.method == "udmp-closed-form" and req.faults == () and req.task_label == "square"


def test_full_request_decodes_every_field():
    req = wire.decode_plan_request(b(full_request()))
    assert req.id == "mission-42/leg:3" and req.method == "udmp-nlp"
    np.testing.assert_array_equal(req.task.waypoints.t, [0.0, 5.0, 10.0])
    assert req.task.waypoints.p.shape == (3, 3)
    assert req.task.waypoints.blend_time == 1.0
    assert req.start_state.q.shape == (9,)
    assert req.fault_pairs() == [(0, 6.0), ("T5", 6.0)]
    assert req.actuator_limits == {"T1": (-300.0, 300.0)}
    assert type(req.options).__name__ == "NLPMethodOptions"  # typed at decode time, once
    assert req.options.model_dump(exclude_unset=True) == {
        "max_iter": 200,
        "terminal_rest": True,
        "rate_limits": [50.0, 60.0],
    }
    assert req.allowed_planning_time == 10.0
    assert req.task_label == "waypoints[3]"


def test_request_survives_encode_decode():
    req = wire.decode_plan_request(b(full_request()))
    again = wire.decode_plan_request(wire.encode_plan_request(req))
    assert again.faults == req.faults and again.options == req.options
    np.testing.assert_array_equal(again.task.waypoints.p, req.task.waypoints.p)
    np.testing.assert_array_equal(again.start_state.w, req.start_state.w)


def _with(**changes: Any) -> bytes:
    obj = dict(MINIMAL)
    for k, v in changes.items():
        if v is _DROP:
            obj.pop(k)
        else:
            obj[k] = v
    return b(obj)


_DROP = object()

BAD_REQUESTS = {
    "not json": (b"{robot: paper-uvms}", None),
    "not utf8": (b'{"a": "\xff"}', None),
    "not an object": (b"[1, 2]", None),
    "nan literal": (
        b'{"schema": "uvms-planner/plan-request/1", "robot": "paper-uvms", '
        b'"task": "square", "allowed_planning_time": NaN}',
        None,
    ),
    "infinity literal": (b'{"x": -Infinity}', None),
    "overflowing float": (b'{"x": 1e999}', None),
    "giant integer": (b'{"x": ' + b"9" * 5000 + b"}", None),
    "duplicate key": (b'{"robot": "a", "robot": "b"}', "robot"),
    "deep nesting": (b"[" * 100_000 + b"]" * 100_000, None),
    "missing schema": (_with(schema=_DROP), "schema"),
    "wrong schema": (_with(schema="uvms-planner/plan-request/2"), "schema"),
    "schema not a string": (_with(schema=1), "schema"),
    "unknown key": (_with(priority=3), "priority"),
    "missing robot": (_with(robot=_DROP), "robot"),
    "robot as path": (_with(robot="../etc/passwd"), "robot"),
    "robot not a string": (_with(robot=["paper-uvms"]), "robot"),
    "task two kinds": (_with(task={"name": "square", "samples": {}}), "task"),
    "task unknown key": (_with(task={"name": "square", "speed": 2}), "task.speed"),
    "task params bad key": (
        _with(task={"name": "square", "params": {"a b": 1}}),
        "task.params.a b",
    ),
    "task params nested": (
        _with(task={"name": "square", "params": {"a": {"b": 1}}}),
        "task.params.a",
    ),
    "samples decreasing": (
        _with(task={"samples": {"t": [0.0, 1.0, 1.0], "p": [[0, 0, 0]] * 3}}),
        "task.samples.t[2]",
    ),
    "samples wrong width": (
        _with(task={"samples": {"t": [0.0, 1.0], "p": [[0, 0], [0, 0]]}}),
        "task.samples.p",
    ),
    "samples rows mismatch": (
        _with(task={"samples": {"t": [0.0, 1.0, 2.0], "p": [[0, 0, 0]] * 2}}),
        "task.samples.p",
    ),
    "million samples": (
        _with(
            task={
                "samples": {
                    "t": {"dtype": "float64", "shape": [1_000_000], "data": ""},
                    "p": {"dtype": "float64", "shape": [1_000_000, 3], "data": ""},
                }
            }
        ),
        "task.samples.t.shape",
    ),
    "unknown method": (_with(method="rrt-star"), "method"),
    "method not string": (_with(method=3), "method"),
    "fault time negative": (_with(faults=[{"actuator": 0, "time": -1.0}]), "faults[0].time"),
    "fault time bool": (_with(faults=[{"actuator": 0, "time": True}]), "faults[0].time"),
    "fault actuator float": (_with(faults=[{"actuator": 1.5, "time": 0.0}]), "faults[0].actuator"),
    "fault as pair": (_with(faults=[[0, 6.0]]), "faults[0]"),
    "faults not list": (_with(faults={"actuator": 0, "time": 1.0}), "faults"),
    "limits min > max": (_with(actuator_limits={"T1": [10.0, -10.0]}), "actuator_limits.T1"),
    "limits wrong length": (_with(actuator_limits={"T1": [1.0]}), "actuator_limits.T1"),
    "start_state unknown": (_with(start_state={"q": [0.0], "v": [0.0]}), "start_state.v"),
    "start_state strings": (_with(start_state={"q": ["0"]}), "start_state.q"),
    "budget zero": (_with(allowed_planning_time=0.0), "allowed_planning_time"),
    "budget huge": (_with(allowed_planning_time=1e9), "allowed_planning_time"),
    "budget string": (_with(allowed_planning_time="10"), "allowed_planning_time"),
    "id with newline": (_with(id="a\nb"), "id"),
    "id too long": (_with(id="x" * 129), "id"),
    "options not object": (_with(options=[1, 2]), "options"),
    "option long list": (_with(options={"w": [0.0] * 1001}), "options.w"),
}


@pytest.mark.parametrize("case", sorted(BAD_REQUESTS))
def test_bad_requests_raise_invalid_request_naming_the_field(case):
    payload, field = BAD_REQUESTS[case]
    with pytest.raises(InvalidRequestError) as info:
        wire.decode_plan_request(payload)
    assert info.value.field == field
    assert info.value.message  # a message for the user
    expected = "unknown_name" if case.startswith(("unknown method", "method not")) else None
    assert wire.wire_code(info.value) == (expected or "invalid_request")


def test_oversized_payload_is_refused_before_parsing():
    limits = wire.WireLimits(max_payload_bytes=1000)
    payload = b'{"robot": "' + b"a" * 2000 + b'"}'
    with pytest.raises(InvalidRequestError, match=r"2\d{3} bytes exceeds the limit of 1000"):
        wire.decode_plan_request(payload, limits=limits)


def test_default_payload_cap_is_4_mib():
    assert wire.DEFAULT_LIMITS.max_payload_bytes == 4 * 1024 * 1024
    with pytest.raises(InvalidRequestError, match="exceeds the limit"):
        wire.decode_plan_request(b" " * (4 * 1024 * 1024 + 1))


def test_check_request_decodes_and_checks_shapes():
    K, m = 5, 9
    ref = {
        "t": np.linspace(0.0, 1.0, K).tolist(),
        "q": wire.encode_array(np.zeros((K, m))),
        "w": np.zeros((K, m)).tolist(),
        "w_dot": wire.encode_array(np.ones((K, m))),
    }
    body = {"schema": wire.CHECK_REQUEST, "robot": "paper-uvms", "reference": ref}
    req = wire.decode_check_request(b(body)).reference
    assert req.q.shape == (K, m) and req.w_dot[0, 0] == 1.0 and req.t[-1] == 1.0
    again = wire.decode_check_request(wire.encode_check_request(wire.decode_check_request(b(body))))
    np.testing.assert_array_equal(again.reference.w_dot, req.w_dot)
    ref["w"] = np.zeros((K, m - 1)).tolist()
    with pytest.raises(InvalidRequestError) as info:
        wire.decode_check_request(b(body))
    assert info.value.field == "reference"
    ref["w"] = np.zeros((K + 1, m)).tolist()
    with pytest.raises(InvalidRequestError) as info:
        wire.decode_check_request(b(body))
    assert info.value.field == "reference.w"


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("exc", "code", "cls"),
    [
        (InvalidRequestError("bad", field="faults[0]"), "invalid_request", InvalidRequestError),
        (UnknownNameError("no robot", field="robot"), "unknown_name", UnknownNameError),
        (InfeasibleProblemError("no authority"), "infeasible", InfeasibleProblemError),
        (PlanningTimeout("late"), "timed_out", PlanningTimeout),
        (SolverError("ipopt failed"), "solver_failed", SolverError),
        (ServiceBusyError("busy"), "busy", ServiceBusyError),
        (ServiceError("oops"), "internal", ServiceError),
        (KeyError("/secret/path"), "internal", ServiceError),
    ],
)
def test_error_bodies_map_codes_both_ways(exc, code, cls):
    body = wire.error_body(exc, request_id="r1")
    assert body["code"] == code and body["id"] == "r1"
    assert set(body) == {"schema", "code", "message", "field", "id"}
    if not isinstance(exc, UVMSPlannerError):
        assert "/secret/path" not in body["message"]  # no internals leak
    back = wire.exception_from_error(wire.encode_error(exc, "r1"))
    assert type(back) is cls and back.field == getattr(exc, "field", None)
    assert back.message == body["message"]


def test_malformed_error_body_gives_service_error():
    assert type(wire.exception_from_error(b"not json")) is ServiceError
    assert type(wire.exception_from_error(b'{"code": "weird"}')) is ServiceError


# --------------------------------------------------------------------------- replies


def _plan_data(N: int = 4, m: int = 9, p: int = 11) -> Plan:
    rng = np.random.default_rng(0)
    return Plan(
        t=np.linspace(0.0, 2.0, N + 1),
        q=rng.normal(size=(N + 1, m)),
        w=rng.normal(size=(N + 1, m)),
        w_dot=rng.normal(size=(N + 1, m)),
        F=rng.normal(size=(N, p)),
        ee=rng.normal(size=(N + 1, 3)),
        ee_ref=rng.normal(size=(N + 1, 3)),
        method="pseudoinverse",
        robot_name="paper-uvms",
        options={"dt": 0.5},
        stats={"solve_time": np.float64(0.1), "iterations": np.int64(3), "ok": np.bool_(True)},
        metrics={"rms": 0.25, "bad": math.inf},
        faults=[(0, 6.0)],
    )


def test_plan_reply_round_trip_is_exact_and_json_clean():
    plan = _plan_data()
    body = wire.encode_plan_reply(plan, request_id="x", timing={"plan": 0.5})
    assert b":NaN" not in body and b":Infinity" not in body  # no bare literals
    assert b'"bad":"Infinity"' in body
    reply = wire.decode_plan_reply(body)
    back = reply.plan
    for name in wire.PLAN_ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(plan, name))
    assert back.stats == {"solve_time": 0.1, "iterations": 3, "ok": True}
    assert back.metrics == {"rms": 0.25, "bad": math.inf}  # inf travels as "Infinity"
    assert back.faults == ((0, 6.0),) and reply.id == "x" and reply.timing == {"plan": 0.5}


def test_malformed_plan_reply_is_a_service_error():
    with pytest.raises(ServiceError):
        wire.decode_plan_reply(b'{"schema": "uvms-planner/plan-reply/1", "t": 1}')
    with pytest.raises(ServiceError):
        wire.decode_plan_reply(b'{"schema": "uvms-planner/error/1"}')


# --------------------------------------------------------------------------- JSON Schema


def schema_errors(kind: str, instance: Any) -> list[str]:
    """Errors of ``instance`` against ``service/schemas/<kind>.json`` (jsonschema)."""
    schema = json.loads((SCHEMAS / f"{kind}.json").read_text())
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(instance)]


def test_shipped_schema_files_are_the_generated_ones():
    """service/schemas/*.json are generated from the declared models: regenerate them with
    ``python -m service.schema_files`` after changing a model."""
    generated = schema_files.generate()
    assert {p.stem for p in SCHEMAS.glob("*.json")} == set(generated)
    for stem, schema in generated.items():
        shipped = (SCHEMAS / f"{stem}.json").read_text(encoding="utf-8")
        assert shipped == schema_files.render(schema), f"{stem}.json is stale"


def test_schema_files_exist_and_declare_draft_2020_12():
    names = {p.stem for p in SCHEMAS.glob("*.json")}
    assert {"plan-request", "plan-reply", "check-request", "check-reply", "error"} <= names
    for path in SCHEMAS.glob("*.json"):
        schema = json.loads(path.read_text())
        assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
        const = schema["properties"]["schema"]["const"]
        assert const == f"uvms-planner/{path.stem}/1"
    for path in SCHEMAS.glob("*.json"):
        jsonschema.Draft202012Validator.check_schema(json.loads(path.read_text()))


def test_example_payloads_match_their_schemas():
    samples = {"samples": {"t": [0.0, 1.0], "p": [[0, 0, 0], [0, 0, 1]]}}
    for request in (
        MINIMAL,
        full_request(),
        {**MINIMAL, "task": samples},
        {**MINIMAL, "task": "circle"},
    ):
        assert schema_errors("plan-request", request) == []
        wire.decode_plan_request(b(request))  # and the decoder agrees
    reply = json.loads(wire.encode_plan_reply(_plan_data(), request_id=None, timing={"plan": 1.0}))
    assert schema_errors("plan-reply", reply) == []
    for exc in (InvalidRequestError("x", field="a"), ServiceBusyError("b"), KeyError("c")):
        assert schema_errors("error", wire.error_body(exc)) == []
    K = 3
    check = {
        "schema": wire.CHECK_REQUEST,
        "robot": "paper-uvms",
        "reference": {
            "t": [0.0, 0.1, 0.2],
            "q": wire.encode_array(np.zeros((K, 9))),
            "w": np.zeros((K, 9)).tolist(),
            "w_dot": wire.encode_array(np.zeros((K, 9))),
        },
        "faults": [{"actuator": 1, "time": 0.0}],
    }
    assert schema_errors("check-request", check) == []


SCHEMA_EXPRESSIBLE_BAD = [
    "missing schema",
    "wrong schema",
    "unknown key",
    "missing robot",
    "robot as path",
    "task two kinds",
    "task unknown key",
    "unknown method",
    "fault time negative",
    "fault actuator float",
    "fault as pair",
    "limits wrong length",
    "start_state unknown",
    "budget zero",
    "budget huge",
    "id with newline",
    "option long list",
]


@pytest.mark.parametrize("case", SCHEMA_EXPRESSIBLE_BAD)
def test_schema_rejects_what_the_decoder_rejects(case):
    instance = json.loads(BAD_REQUESTS[case][0])
    assert schema_errors("plan-request", instance) != []


# --------------------------------------------------------------------------- fuzzing

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**40), 10**40)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20),
    lambda children: (
        st.lists(children, max_size=5) | st.dictionaries(st.text(max_size=10), children, max_size=5)
    ),
    max_leaves=12,
)
keys = st.sampled_from(
    [
        "schema",
        "robot",
        "task",
        "method",
        "id",
        "faults",
        "start_state",
        "options",
        "actuator_limits",
        "allowed_planning_time",
        "name",
        "params",
        "samples",
        "waypoints",
        "t",
        "p",
        "dtype",
        "shape",
        "data",
        "actuator",
        "time",
        "q",
        "w",
        "reference",
        "w_dot",
    ]
)
structured = st.recursive(
    json_values,
    lambda children: st.dictionaries(keys, children, max_size=6) | st.lists(children, max_size=4),
    max_leaves=12,
)
FIELD_PATHS = [
    ("schema",),
    ("robot",),
    ("method",),
    ("id",),
    ("faults",),
    ("faults", 0),
    ("faults", 1, "actuator"),
    ("start_state",),
    ("start_state", "q"),
    ("options",),
    ("options", "dt"),
    ("actuator_limits",),
    ("actuator_limits", "T1"),
    ("allowed_planning_time",),
    ("task",),
    ("task", "waypoints"),
    ("task", "waypoints", "t"),
    ("task", "waypoints", "t", "shape"),
    ("task", "waypoints", "t", "data"),
    ("task", "waypoints", "p"),
    ("task", "waypoints", "blend_time"),
]


@st.composite
def mutated_request(draw: Any) -> dict[str, Any]:
    """The full valid request with one field (at any depth) replaced by junk."""
    obj = json.loads(json.dumps(full_request()))
    path = draw(st.sampled_from(FIELD_PATHS))
    node = obj
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = draw(structured)
    return obj


def _decode_everything(payload: bytes) -> None:
    for decode in (wire.decode_plan_request, wire.decode_check_request):
        try:
            decode(payload)
        except InvalidRequestError as exc:
            assert isinstance(exc.message, str) and exc.message
            assert exc.field is None or isinstance(exc.field, str)
            json.dumps(exc.to_dict())


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=300))
@pytest.mark.slow
def test_fuzz_decoder_on_random_bytes(payload):
    _decode_everything(payload)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated_request())
@pytest.mark.slow
def test_fuzz_decoder_on_mutated_requests(obj):
    payload = json.dumps(obj, allow_nan=True).encode()
    _decode_everything(payload)
    try:
        wire.decode_plan_request(payload)
    except InvalidRequestError:
        return
    assert schema_errors("plan-request", obj) == []  # what the decoder takes, the schema takes


@settings(max_examples=150, deadline=None)
@given(
    n=st.integers(0, 8),
    cols=st.integers(1, 4),
    junk=st.binary(max_size=40),
    dtype=st.sampled_from(["float64", "<f8", "float32", "int64"]),
)
def test_fuzz_compact_arrays(n, cols, junk, dtype):
    obj = {"dtype": dtype, "shape": [n, cols], "data": base64.b64encode(junk).decode()}
    try:
        a = wire.decode_array(obj, "a", ndim=2, max_rows=8)
    except InvalidRequestError:
        return
    assert a.shape == (n, cols) and len(junk) == 8 * n * cols and np.all(np.isfinite(a))


def _check_request() -> dict[str, Any]:
    K = 4
    return {
        "schema": wire.CHECK_REQUEST,
        "id": "chk",
        "robot": "paper-uvms",
        "reference": {
            "t": [0.0, 0.1, 0.2, 0.3],
            "q": wire.encode_array(np.zeros((K, 9))),
            "w": np.zeros((K, 9)).tolist(),
            "w_dot": wire.encode_array(np.zeros((K, 9))),
        },
        "faults": [{"actuator": 1, "time": 0.0}],
        "actuator_limits": [[-1.0, 1.0]] * 11,
    }


CHECK_PATHS = [
    ("robot",),
    ("reference",),
    ("reference", "t"),
    ("reference", "q"),
    ("reference", "w"),
    ("reference", "w", 0),
    ("reference", "w_dot", "shape"),
    ("reference", "q", "data"),
    ("faults",),
    ("actuator_limits",),
    ("actuator_limits", 3),
    ("id",),
    ("schema",),
]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
@pytest.mark.slow
def test_fuzz_check_decoder_on_mutated_requests(data):
    obj = _check_request()
    assert schema_errors("check-request", obj) == []
    path = data.draw(st.sampled_from(CHECK_PATHS))
    node = obj
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = data.draw(structured)
    try:
        req = wire.decode_check_request(json.dumps(obj, allow_nan=True).encode()).reference
    except InvalidRequestError:
        return
    assert req.q.shape == req.w.shape == req.w_dot.shape == (req.t.size, req.q.shape[1])
    assert schema_errors("check-request", obj) == []


def test_every_public_name_exists():
    import service

    for module in (service, wire):
        for name in module.__all__:
            assert hasattr(module, name), f"{module.__name__}.{name}"

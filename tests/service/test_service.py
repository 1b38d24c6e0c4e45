"""The planning service over real Zenoh sessions on loopback (no mocks).

Each server is an embedded router on a random free high port of 127.0.0.1 (Zenoh cannot
bind port 0 and report it); a taken port is retried. Plans use the real planner:
``pseudoinverse`` / ``udmp-closed-form`` on ``paper-uvms``, task ``square`` (~0.3 s).
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from argparse import ArgumentParser
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_wire import schema_errors  # tests/ is on sys.path under pytest

import planner
from models.errors import (
    InvalidRequestError,
    PlanningTimeout,
    UnknownNameError,
)
from service import PlannerClient, PlannerServer, RequestProcessor, wire
from service.cli import add_request_arguments, run_request
from service.errors import NoReplyError, ServiceBusyError, ServiceError, ServiceUnreachableError

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

ROBOT, TASK = "paper-uvms", "square"
#: A pool that starts in milliseconds, for tests of the transport (auth, ACL, TLS).
LIGHT = {"executor": "thread", "warm": False}
ARRAYS = ("t", "q", "w", "w_dot", "F", "ee", "ee_ref", "ee_raw")


def free_port() -> int:
    """A random high TCP port that nothing listens on at the moment of the call."""
    rng = random.Random()
    for _ in range(100):
        port = rng.randint(20000, 60000)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        return port
    raise RuntimeError("no free port found")


@contextlib.contextmanager
def running_server(**kwargs) -> Iterator[tuple[PlannerServer, str]]:
    """A started server on a fresh loopback port; yields (server, endpoint)."""
    for _ in range(5):
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        server = PlannerServer(listen=endpoint, **kwargs)
        try:
            server.start()
        except ServiceError:  # port taken between the probe and the bind: retry
            continue
        try:
            yield server, endpoint
        finally:
            server.close()
        return
    raise RuntimeError("could not start a server")


@pytest.fixture(scope="module")
def service():
    with running_server(workers=2, queue_size=8) as (server, endpoint):
        yield server, endpoint


@pytest.fixture(scope="module")
def client(service):
    with PlannerClient(service[1], timeout=20.0) as c:
        yield c


@pytest.fixture(scope="module")
def local_plan(paper_robot):
    return planner.plan(paper_robot, TASK, method="pseudoinverse")


def plain_session(endpoint: str) -> zenoh.Session:
    """A plain Zenoh client session to ``endpoint`` (as any other process would open)."""
    cfg = {
        "mode": "client",
        "connect": {"endpoints": [endpoint]},
        "scouting": {"multicast": {"enabled": False}},
    }
    return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))


def raw_query(session: zenoh.Session, key: str, payload: bytes | None, timeout: float = 10.0):
    """(ok, body) of the single reply, via a plain Zenoh get (as a non-Python client would)."""
    replies = list(
        session.get(
            key, payload=payload, timeout=timeout, congestion_control=zenoh.CongestionControl.BLOCK
        )
    )
    assert len(replies) == 1, f"expected one reply on {key}, got {len(replies)}"
    r = replies[0]
    if r.ok is not None:
        return True, r.ok.payload.to_bytes()
    return False, r.err.payload.to_bytes()


def assert_same_plan(got, want) -> None:
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    assert got.method == want.method and got.robot_name == want.robot_name
    assert tuple(map(tuple, got.faults)) == tuple(map(tuple, want.faults))
    assert got.options == want.options and got.task_name == want.task_name
    assert got.metrics == want.metrics  # deterministic figures of merit
    assert set(got.stats) == set(want.stats) and got.stats["status"] == want.stats["status"]


# --------------------------------------------------------------------------- round trip


def test_round_trip_equals_local_plan(client, local_plan):
    got = client.plan(ROBOT, TASK, method="pseudoinverse", id="rt-1")
    assert isinstance(got, planner.Plan)
    assert_same_plan(got, local_plan)


def test_round_trip_with_faults_and_options_equals_local(client, paper_robot):
    kwargs = {"faults": [(0, 6.0), ("T5", 6.0)], "options": {"kp": 16.0, "substeps": 2}}
    want = planner.plan(paper_robot, TASK, method="udmp-closed-form", **kwargs)
    got = client.plan(ROBOT, TASK, "udmp-closed-form", allowed_planning_time=20.0, **kwargs)
    assert_same_plan(got, want)
    assert got.faults == ((0, 6.0), (4, 6.0))


def test_round_trip_of_a_waypoint_task_given_as_arrays(client, paper_robot):
    task = {
        "waypoints": {
            "t": np.array([0.0, 2.0, 4.0]),
            "blend_time": 0.5,
            "p": np.array([[0.0, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0.2]]),
        }
    }
    want = planner.plan(paper_robot, task, method="pseudoinverse")
    got = client.plan(ROBOT, task, "pseudoinverse", start_state={"q": paper_robot.home_q})
    assert_same_plan(got, want)
    assert got.task_name == "waypoints" and got.t[-1] == 4.0


def test_raw_json_request_matches_the_schemas(service, client, local_plan):
    """What another Zenoh client sees: the documented JSON body in, schema-valid JSON out."""
    body = {
        "schema": "uvms-planner/plan-request/1",
        "id": "raw-1",
        "robot": ROBOT,
        "task": {"name": TASK},
        "method": "pseudoinverse",
    }
    assert schema_errors("plan-request", body) == []
    ok, reply = raw_query(client._session, "uvms/planner/plan", json.dumps(body).encode())
    assert ok
    obj = json.loads(reply)
    assert schema_errors("plan-reply", obj) == [] and obj["id"] == "raw-1"
    assert obj["timing"]["total"] >= obj["timing"]["plan"] > 0.0
    q = np.frombuffer(__import__("base64").b64decode(obj["q"]["data"]), dtype="<f8").reshape(
        obj["q"]["shape"]
    )
    np.testing.assert_array_equal(q, local_plan.q)


def test_info_queries_and_liveliness(service, client):
    server, _ = service
    robots = {r["name"]: r for r in client.robots()}
    assert ROBOT in robots and robots[ROBOT]["n_dof"] == 9 and robots[ROBOT]["n_actuators"] == 11
    assert robots[ROBOT]["actuator_names"][:2] == ["T1", "T2"]
    assert TASK in client.tasks()
    status = client.status()
    assert schema_errors("status-reply", status) == []
    assert status["workers"] == 2 and status["queue_size"] == 8 and status["uptime"] > 0.0
    for kind in ("robots", "tasks"):
        ok, body = raw_query(client._session, f"uvms/planner/{kind}", None)
        assert ok and schema_errors(f"{kind}-reply", json.loads(body)) == []
    alive = list(client._session.liveliness().get("uvms/planner/alive/**", timeout=2.0))
    assert [str(r.ok.key_expr) for r in alive] == [f"uvms/planner/alive/{server.session.zid()}"]


def test_check_over_zenoh_matches_the_plan_feedforward(client, local_plan, paper_robot):
    res = client.check(
        ROBOT,
        local_plan.t,
        local_plan.q,
        local_plan.w,
        local_plan.w_dot,
        faults=[(2, 5.0)],
        id="chk",
    )
    assert res["id"] == "chk" and res["n_samples"] == local_plan.t.size
    E = paper_robot.allocation_matrix
    scale = np.abs(res["tau"]).max()
    np.testing.assert_allclose(local_plan.F @ E.T, res["tau"][:-1], atol=1e-9 * scale)
    t3 = res["actuators"][2]
    assert t3["name"] == "T3" and t3["failed_at"] == 5.0
    np.testing.assert_array_equal(res["F"][local_plan.t >= 5.0, 2], 0.0)
    # the conventional plan of the square overloads the surge thrusters (paper's point)
    assert res["actuators"][0]["ratio"] > 1.0 and not res["feasible"]


# --------------------------------------------------------------------------- bad inputs


def _req(**changes) -> bytes:
    body = {
        "schema": wire.PLAN_REQUEST,
        "robot": ROBOT,
        "task": {"name": TASK},
        "method": "pseudoinverse",
    }
    body.update(changes)
    return json.dumps(body).encode()


BAD = {
    "malformed json": (b'{"schema": ', "invalid_request", None),
    "empty payload": (None, "invalid_request", None),
    "wrong schema": (_req(schema="uvms-planner/plan-request/9"), "invalid_request", "schema"),
    "unknown key": (_req(colour="red"), "invalid_request", "colour"),
    "unknown robot": (_req(robot="nautilus"), "unknown_name", "robot"),
    "robot file path": (_req(robot="/etc/passwd"), "invalid_request", "robot"),
    "unknown task": (_req(task={"name": "zigzag"}), "unknown_name", "task.name"),
    "unknown method": (_req(method="rrt"), "unknown_name", "method"),
    "nan": (
        _req().replace(b'"pseudoinverse"', b'"pseudoinverse", "allowed_planning_time": NaN'),
        "invalid_request",
        None,
    ),
    "oversized": (b'{"x": "' + b"a" * (4 * 1024 * 1024 + 10) + b'"}', "invalid_request", None),
    "million samples": (
        _req(
            task={
                "samples": {
                    "t": {"dtype": "float64", "shape": [1_000_000], "data": ""},
                    "p": [[0, 0, 0]],
                }
            }
        ),
        "invalid_request",
        "task.samples.t.shape",
    ),
    "tiny dt grid": (
        _req(task={"name": TASK, "params": {"dt": 1e-4, "cycles": 2}}),  # 2e5 intervals
        "invalid_request",
        "task",
    ),
    "dt below range": (
        _req(task={"name": TASK, "params": {"dt": 1e-6}}),
        "invalid_request",
        "task.params.dt",
    ),
    "start_state length": (_req(start_state={"q": [0.0] * 3}), "invalid_request", "start_state.q"),
    "bad fault actuator": (
        _req(faults=[{"actuator": "T99", "time": 1.0}]),
        "unknown_name",
        "faults[0].actuator",
    ),
    "unknown option": (_req(options={"colour": 1}), "invalid_request", "options.colour"),
}


@pytest.mark.timing
def test_bad_inputs_get_their_code_and_the_service_keeps_answering(service, client):
    session = client._session
    for case, (payload, code, field) in BAD.items():
        t0 = time.monotonic()
        ok, body = raw_query(session, "uvms/planner/plan", payload)
        err = json.loads(body)
        assert not ok, case
        assert (err["code"], err["field"]) == (code, field), (case, err)
        assert schema_errors("error", err) == [], case
        assert time.monotonic() - t0 < 2.0, case  # refused before any solver is built
        assert client.status()["schema"] == wire.STATUS_REPLY  # still answering
    # ... and still plans
    assert client.plan(ROBOT, TASK, "pseudoinverse").t.size == 201


def test_client_raises_the_models_error_of_each_code(client):
    with pytest.raises(UnknownNameError) as info:
        client.plan("nautilus", TASK)
    assert info.value.field == "robot" and "paper-uvms" in info.value.message
    with pytest.raises(InvalidRequestError) as info:
        client.plan(ROBOT, TASK, faults=[(0, -1.0)])
    assert info.value.field == "faults[0].time"


def _cheap_request(robot) -> dict:
    """A valid request using every field that plans in ~0.05 s (3 waypoints, dt 0.2 s)."""
    return {
        "schema": wire.PLAN_REQUEST,
        "id": "fuzz",
        "robot": ROBOT,
        "task": {
            "waypoints": {
                "t": [0.0, 2.0, 4.0],
                "p": [[0, 0, 0], [0.5, 0, 0], [0.5, 0.5, 0.2]],
                "dt": 0.2,
            }
        },
        "method": "pseudoinverse",
        "start_state": {"q": robot.home_q.tolist(), "w": [0.0] * robot.n_dof},
        "faults": [{"actuator": 0, "time": 1.0}, {"actuator": "T5", "time": 2.0}],
        "actuator_limits": {"T2": [-300.0, 300.0]},
        "options": {"kp": 16.0},
        "allowed_planning_time": 10.0,
    }


CHEAP_PATHS = [
    ("robot",),
    ("method",),
    ("id",),
    ("faults",),
    ("faults", 0),
    ("faults", 1, "actuator"),
    ("faults", 0, "time"),
    ("start_state",),
    ("start_state", "q"),
    ("start_state", "w"),
    ("options",),
    ("options", "kp"),
    ("actuator_limits",),
    ("actuator_limits", "T2"),
    ("allowed_planning_time",),
    ("task",),
    ("task", "waypoints", "t"),
    ("task", "waypoints", "p"),
    ("task", "waypoints", "dt"),
    ("task", "waypoints", "p", 1),
]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_fuzz_processor_never_fails_internally(paper_robot, data):
    """One field of a valid request replaced by junk: an error code, never "internal"."""
    from test_wire import structured

    obj = _cheap_request(paper_robot)
    path = data.draw(st.sampled_from(CHEAP_PATHS))
    node = obj
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = data.draw(structured | st.floats(-10, 10) | st.integers(-3, 20))
    outcome = _PROCESSOR.process("plan", json.dumps(obj, allow_nan=True).encode())
    assert outcome.code != "internal", (path, obj, outcome.body[:300])
    body = json.loads(outcome.body)
    kind = "plan-reply" if outcome.ok else "error"
    assert schema_errors(kind, body) == [], (path, body if not outcome.ok else "")


_PROCESSOR = RequestProcessor()


# --------------------------------------------------------------------------- concurrency


@pytest.mark.timing
def test_four_clients_at_once_all_get_their_own_correct_plan(service, paper_robot):
    _, endpoint = service
    faults = [[], [(0, 3.0)], [(1, 4.0)], [(4, 5.0)]]
    want = [planner.plan(paper_robot, TASK, method="pseudoinverse", faults=f) for f in faults]
    got: dict[int, object] = {}
    errors: list[BaseException] = []
    barrier = threading.Barrier(len(faults))

    def one(i: int) -> None:
        try:
            with PlannerClient(endpoint, timeout=30.0) as c:
                barrier.wait()
                got[i] = c.plan(ROBOT, TASK, "pseudoinverse", faults=faults[i], id=f"c{i}")
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(len(faults))]
    t0 = time.monotonic()
    for th in threads:
        th.start()
    for th in threads:
        th.join(60.0)
    elapsed = time.monotonic() - t0
    assert not errors, errors
    for i in range(len(faults)):
        assert_same_plan(got[i], want[i])
    assert elapsed < 30.0


def test_process_pool_plans_match_local_and_run_concurrently(paper_robot):
    """executor="process": spawned workers with their own caches give the same plans."""
    faults = [[], [(0, 3.0)], [(1, 4.0)]]
    want = [planner.plan(paper_robot, TASK, method="pseudoinverse", faults=f) for f in faults]
    with running_server(workers=2, executor="process", prefix="proc/planner") as (srv, ep):
        with PlannerClient(ep, prefix="proc/planner", timeout=30.0) as c:
            handlers = [
                c._session.get(
                    "proc/planner/plan",
                    timeout=30.0,
                    payload=_req(faults=[{"actuator": a, "time": t} for a, t in f]),
                )
                for f in faults
            ]
            for h, w in zip(handlers, want):
                (reply,) = list(h)
                assert reply.ok is not None
                assert_same_plan(client_plan(reply.ok.payload.to_bytes()), w)
            with pytest.raises(UnknownNameError):  # errors cross the process boundary too
                c.plan("nautilus", TASK)
            status = c.status()
            assert status["executor"] == "process" and status["counts"]["ok"] >= 3
            assert srv.executor == "process"


def client_plan(body: bytes):
    return wire.decode_plan_reply(body).plan


@pytest.mark.timing
def test_past_the_queue_bound_replies_busy_never_hangs(paper_robot):
    # 1 worker + 1 waiting slot: of 6 simultaneous requests 2 are planned, 4 are "busy".
    with running_server(workers=1, queue_size=1, prefix="busy/planner") as (_server, endpoint):
        with PlannerClient(endpoint, prefix="busy/planner", timeout=30.0) as c:
            payload = _req(method="udmp-closed-form")
            t0 = time.monotonic()
            handlers = [
                c._session.get("busy/planner/plan", payload=payload, timeout=30.0) for _ in range(6)
            ]
            replies = [list(h) for h in handlers]
            elapsed = time.monotonic() - t0
            assert all(len(r) == 1 for r in replies)
            codes = [
                "ok" if r[0].ok is not None else json.loads(r[0].err.payload.to_bytes())["code"]
                for r in replies
            ]
            assert sorted(codes) == ["busy"] * 4 + ["ok"] * 2, codes
            assert elapsed < 10.0
            counts = c.status()["counts"]
            assert counts["busy"] == 4 and counts["ok"] >= 2
            # occupy the worker and the slot, then the client raises busy as its error
            held = [
                c._session.get("busy/planner/plan", payload=payload, timeout=30.0) for _ in range(2)
            ]
            with pytest.raises(ServiceBusyError, match="retry later"):
                c.plan(ROBOT, TASK, "udmp-closed-form")
            assert all(r.ok is not None for h in held for r in h)


@pytest.mark.timing
def test_request_over_its_time_budget_is_timed_out(client):
    t0 = time.monotonic()
    with pytest.raises(PlanningTimeout) as info:  # spent before planning starts
        client.plan(ROBOT, TASK, "udmp-closed-form", allowed_planning_time=1e-4)
    assert info.value.field == "allowed_planning_time"
    with pytest.raises(PlanningTimeout):  # the planner itself runs past it (~0.03 s)
        client.plan(ROBOT, TASK, "udmp-closed-form", allowed_planning_time=0.005)
    assert time.monotonic() - t0 < 3.0  # answered, not left to the client's timeout


@pytest.mark.timing
def test_closed_form_plans_wait_for_each_other_within_their_budget(monkeypatch):
    """Thread pools plan GIL-bound methods one at a time; the wait counts as budget.

    The closed forms now release the GIL (compiled), so no shipped method holds it: they
    are marked GIL-bound here to exercise the lock."""
    for name in ("pseudoinverse", "udmp-closed-form"):
        monkeypatch.setattr(type(planner.get_method(name)), "holds_gil", True)
    proc = RequestProcessor(serialize_gil_bound=True)
    task = {"waypoints": {"t": [0.0, 2.0], "p": [[0, 0, 0], [0.5, 0, 0]], "dt": 0.2}}
    body = _req(task=task, allowed_planning_time=0.5)  # plans in ~0.03 s
    assert proc.process("plan", body).ok  # warm caches
    with proc._gil_bound:  # another closed-form plan is running
        t0 = time.monotonic()
        outcome = proc.process("plan", body)
        waited = time.monotonic() - t0
    assert outcome.code == "timed_out" and b"waiting for a closed-form planner" in outcome.body
    assert 0.45 < waited < 1.5
    assert proc.process("plan", body).ok  # the lock is free again


@pytest.mark.timing
def test_no_reply_is_an_error_not_a_hang(service):
    with PlannerClient(service[1], prefix="nobody/home", timeout=0.5) as c:
        t0 = time.monotonic()
        with pytest.raises(NoReplyError):
            c.status()
        assert time.monotonic() - t0 < 3.0


# --------------------------------------------------------------------------- auth


def test_user_password_auth(tmp_path):
    (tmp_path / "credentials.txt").write_text("mission:s3cret\n")
    config = {
        "transport": {
            "auth": {
                "usrpwd": {
                    "user": "planner",
                    "password": "planner-pw",
                    "dictionary_file": str(tmp_path / "credentials.txt"),
                }
            }
        }
    }
    with running_server(config=config, prefix="secure/planner", **LIGHT) as (_, endpoint):
        with pytest.raises(ServiceUnreachableError):  # no credentials: session refused
            PlannerClient(endpoint, prefix="secure/planner", timeout=5.0)
        wrong = {"transport": {"auth": {"usrpwd": {"user": "mission", "password": "guess"}}}}
        with pytest.raises(ServiceUnreachableError):
            PlannerClient(endpoint, prefix="secure/planner", timeout=5.0, config=wrong)
        good = tmp_path / "client.json5"
        good.write_text('{transport: {auth: {usrpwd: {user: "mission", password: "s3cret"}}}}')
        with PlannerClient(endpoint, prefix="secure/planner", timeout=20.0, config=good) as c:
            assert c.plan(ROBOT, TASK, "pseudoinverse").q.shape == (201, 9)


def test_access_control_limits_who_may_plan(tmp_path):
    """usrpwd identifies the user; access_control lets "viewer" read status, not plan."""
    (tmp_path / "credentials.txt").write_text("mission:s3cret\nviewer:v1ew\n")
    query_reply = {
        "flows": ["ingress", "egress"],
        "messages": ["query", "reply"],
        "permission": "allow",
    }
    config = {
        "transport": {
            "auth": {
                "usrpwd": {
                    "user": "planner",
                    "password": "planner-pw",
                    "dictionary_file": str(tmp_path / "credentials.txt"),
                }
            }
        },
        "access_control": {
            "enabled": True,
            "default_permission": "deny",
            "rules": [
                {"id": "all", "key_exprs": ["acl/planner/**"], **query_reply},
                {"id": "read", "key_exprs": ["acl/planner/status"], **query_reply},
            ],
            "subjects": [
                {"id": "missions", "usernames": ["mission"]},
                {"id": "viewers", "usernames": ["viewer"]},
            ],
            "policies": [
                {"rules": ["all"], "subjects": ["missions"]},
                {"rules": ["read"], "subjects": ["viewers"]},
            ],
        },
    }

    def creds(user: str, password: str) -> dict:
        return {"transport": {"auth": {"usrpwd": {"user": user, "password": password}}}}

    with running_server(config=config, prefix="acl/planner", **LIGHT) as (_, endpoint):
        with PlannerClient(
            endpoint, prefix="acl/planner", timeout=1.0, config=creds("viewer", "v1ew")
        ) as viewer:
            assert viewer.status()["prefix"] == "acl/planner"
            with pytest.raises(NoReplyError):  # the router drops the denied query
                viewer.plan(ROBOT, TASK, "pseudoinverse")
        with PlannerClient(
            endpoint, prefix="acl/planner", timeout=20.0, config=creds("mission", "s3cret")
        ) as mission:
            assert mission.plan(ROBOT, TASK, "pseudoinverse").t.size == 201


# --------------------------------------------------------------------------- tls


def _openssl_ca_and_server_cert(d: Path, openssl: str) -> None:
    def run(args: str) -> None:
        subprocess.run([openssl, *args.split()], cwd=d, check=True, capture_output=True, timeout=30)

    key = "-newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes"
    run(
        f"req -x509 {key} -keyout ca.key -out ca.pem -days 2 -subj /CN=uvms-planner-test-CA"
        " -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign"
    )
    run(f"req {key} -keyout server.key -out server.csr -subj /CN=localhost")
    (d / "server.ext").write_text(
        "basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature\n"
        "extendedKeyUsage=serverAuth\nsubjectAltName=IP:127.0.0.1,DNS:localhost\n"
    )
    run(
        "x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out server.pem"
        " -days 2 -extfile server.ext"
    )


def _cryptography_ca_and_server_cert(d: Path) -> None:
    import datetime
    import ipaddress

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    def name(cn: str) -> x509.Name:
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])

    def write(stem: str, key: ec.EllipticCurvePrivateKey, cert: x509.Certificate) -> None:
        (d / f"{stem}.key").write_bytes(
            key.private_bytes(
                serialization.Encoding.PEM,
                serialization.PrivateFormat.PKCS8,
                serialization.NoEncryption(),
            )
        )
        (d / f"{stem}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))

    now = datetime.datetime.now(datetime.timezone.utc)
    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca_usage = x509.KeyUsage(
        digital_signature=False,
        content_commitment=False,
        key_encipherment=False,
        data_encipherment=False,
        key_agreement=False,
        key_cert_sign=True,
        crl_sign=True,
        encipher_only=False,
        decipher_only=False,
    )
    ca = (
        x509.CertificateBuilder()
        .subject_name(name("uvms-planner test CA"))
        .issuer_name(name("uvms-planner test CA"))
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
        .add_extension(ca_usage, critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    sans = [x509.IPAddress(ipaddress.ip_address("127.0.0.1")), x509.DNSName("localhost")]
    server = (
        x509.CertificateBuilder()
        .subject_name(name("localhost"))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.SubjectAlternativeName(sans), critical=False)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    write("ca", ca_key, ca)
    write("server", key, server)


def make_tls_files(d: Path) -> dict[str, Path]:
    """A throwaway CA and a server certificate for 127.0.0.1/localhost (EC P-256, 2 days).

    Made with the ``openssl`` command if present, else the ``cryptography`` package; the
    calling test is skipped if neither is available. Returns the paths of ``ca``
    (certificate), ``cert`` and ``key`` (the server's certificate and PKCS#8 key), PEM.
    """
    d.mkdir(parents=True, exist_ok=True)
    openssl = shutil.which("openssl")
    if openssl is not None:
        _openssl_ca_and_server_cert(d, openssl)
    else:
        pytest.importorskip(
            "cryptography", reason="neither the openssl command nor cryptography is available"
        )
        _cryptography_ca_and_server_cert(d)
    return {"ca": d / "ca.pem", "cert": d / "server.pem", "key": d / "server.key"}


@pytest.mark.timing
def test_tls_only_clients_trusting_the_ca_get_a_plan(tmp_path):
    """A `--config` file listening on tls/ with a certificate: the CA is needed to plan."""
    tls = make_tls_files(tmp_path / "pki")
    other = make_tls_files(tmp_path / "other-pki")  # a CA that did not sign the server
    prefix = "tls/planner"
    for _ in range(5):
        port = free_port()
        server_file = tmp_path / "server.json5"
        server_file.write_text(
            json.dumps(
                {
                    "listen": {"endpoints": [f"tls/127.0.0.1:{port}"]},
                    "transport": {
                        "link": {
                            "tls": {
                                "listen_certificate": str(tls["cert"]),
                                "listen_private_key": str(tls["key"]),
                            }
                        }
                    },
                }
            )
        )
        server = PlannerServer(config=server_file, prefix=prefix, **LIGHT)
        try:
            server.start()
        except ServiceError:  # port taken between the probe and the bind: retry
            continue
        break
    else:
        raise RuntimeError("could not start a TLS server")
    endpoint = f"tls/127.0.0.1:{port}"

    def ca_config(ca: Path) -> dict:
        return {"transport": {"link": {"tls": {"root_ca_certificate": str(ca)}}}}

    try:
        assert json.loads(server._zconfig.get_json("listen/endpoints")) == [endpoint]
        client_file = tmp_path / "client.json5"
        client_file.write_text(
            f'{{connect: {{endpoints: ["{endpoint}"]}}, '
            f'transport: {{link: {{tls: {{root_ca_certificate: "{tls["ca"]}"}}}}}}}}'
        )
        with PlannerClient(prefix=prefix, timeout=20.0, config=client_file) as c:
            plan = c.plan(ROBOT, TASK, "pseudoinverse")
            assert plan.q.shape == (201, 9) and plan.method == "pseudoinverse"
        refused = {
            "tls without the CA": (endpoint, None),
            "tls trusting another CA": (endpoint, ca_config(other["ca"])),
            "plain tcp to the tls port": (f"tcp/127.0.0.1:{port}", None),
        }
        for case, (connect, config) in refused.items():
            t0 = time.monotonic()
            with pytest.raises((ServiceUnreachableError, NoReplyError)):
                with PlannerClient(connect, prefix=prefix, timeout=1.0, config=config) as c:
                    c.status()  # only reached if the session opened: then no reply
            assert time.monotonic() - t0 < 5.0, case
        assert server.status()["counts"]["ok"] == 1  # only the trusted client's plan
    finally:
        server.close()


# --------------------------------------------------------------------------- command line


def test_uvms_plan_request_writes_a_plan_file(service, tmp_path, local_plan):
    out = tmp_path / "plan.npz"
    args = add_request_arguments(ArgumentParser()).parse_args(
        [
            "--connect",
            service[1],
            "--task",
            TASK,
            "--method",
            "pseudoinverse",
            "--out",
            str(out),
            "--timeout",
            "20",
        ]
    )
    assert run_request(args) == 0
    assert_same_plan(planner.Plan.load(out), local_plan)


@contextlib.contextmanager
def served(prefix: str, *args: str) -> Iterator[tuple[subprocess.Popen, str, Path]]:
    """``uvms-plan serve`` in a subprocess on a free loopback port, once it is ready.

    Yields (process, endpoint, log file); the process is killed if still running after.
    """
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "serve.log"
        with open(log_path, "w") as log_file:
            proc = subprocess.Popen(
                [
                    sys.executable,
                    "-c",
                    "import sys, service; sys.exit(service.serve_main(sys.argv[1:]))",
                    "--listen",
                    endpoint,
                    "--prefix",
                    prefix,
                    *args,
                ],
                stdout=subprocess.PIPE,
                stderr=log_file,
                text=True,
                env=env,
            )
        try:
            line = proc.stdout.readline()  # "ready" once the queryables are declared
            assert "ready" in line, (line, log_path.read_text())
            yield proc, endpoint, log_path
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


def test_serve_process_closes_cleanly_on_sigterm():
    with served("sig/planner", "--log-level", "WARNING") as (proc, endpoint, _):
        with PlannerClient(endpoint, prefix="sig/planner", timeout=10.0) as c:
            assert c.status()["prefix"] == "sig/planner"
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10.0) == 0

"""What a request cannot do to the service: stall it, leak internals, flood its memory.

Regressions of issue 16: a closed-form grid too large for its budget (item 1), error
replies that named internal arguments or printed numpy reprs and 300-digit numbers, raw
numerical warnings in the server log (5), 50 MB bodies received whole (12).
"""

from __future__ import annotations

import json
import re
import threading
import time
import warnings

import numpy as np
import pytest
import zenoh
from test_service import ROBOT, TASK, _req, plain_session, running_server, served

import planner
from service import PlannerClient, RequestProcessor
from service.redact import REQUEST_FIELDS, public_message
from service.zconfig import MESSAGE_SIZE_KEY, server_config

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

#: The request of the issue: within every documented limit, 400,001 integration steps
#: (84.6 s before the deadline was checked in the loop; ~7 s with the compiled closed forms).
ISSUE_REQUEST = _req(task={"name": TASK, "params": {"dt": 1e-4}}, allowed_planning_time=5)
#: Obviously too large for its budget: 1e5 grid intervals in 1 s (>= 3.2 s by the cost model).
HOPELESS_REQUEST = _req(task={"name": TASK, "params": {"dt": 1e-4}}, allowed_planning_time=1)


@pytest.fixture(scope="module")
def processor():
    """A processor with its robot and dynamics loaded, as a served worker is (``warm``
    without the NLP builds): a request is prepared against them before it is admitted."""
    proc = RequestProcessor()
    proc.catalogue.dynamics(proc.catalogue.robot(ROBOT))
    return proc


# --------------------------------------------------------------------------- item 1


@pytest.mark.timing
def test_a_grid_too_large_for_its_budget_is_refused_at_once_and_the_next_is_served():
    with running_server(workers=1, prefix="cost/planner") as (_, endpoint):
        with PlannerClient(endpoint, prefix="cost/planner", timeout=30.0) as c:
            session = c._session
            # the closed forms' compiled functions are loaded (or compiled, on a fresh
            # cache: 1.5 s each, which no deadline can interrupt) before the timing
            c.plan(ROBOT, TASK, "pseudoinverse", allowed_planning_time=30.0)
            t0 = time.monotonic()
            hopeless = session.get("cost/planner/plan", payload=HOPELESS_REQUEST, timeout=30.0)
            (refused,) = list(hopeless)
            refused_in = time.monotonic() - t0
            t0 = time.monotonic()
            heavy = session.get("cost/planner/plan", payload=ISSUE_REQUEST, timeout=30.0)
            arrived: dict = {}  # the heavy reply and when it came (not the plan after it)

            def wait_for_heavy() -> None:
                arrived["replies"] = list(heavy)
                arrived["at"] = time.monotonic()

            waiter = threading.Thread(target=wait_for_heavy, daemon=True)
            waiter.start()
            plan = c.plan(ROBOT, TASK, "pseudoinverse", allowed_planning_time=30.0)
            waiter.join(30.0)
            (reply,) = arrived["replies"]
            elapsed = arrived["at"] - t0
    err = json.loads(refused.err.payload.to_bytes())
    assert err["code"] == "timed_out" and err["field"] == "allowed_planning_time"
    assert err["message"].startswith("refused") and "1e+05 intervals" in err["message"]
    assert refused_in < 0.5
    # the issue's request: accepted (the cost model's bound is below 5 s), stopped by the
    # deadline inside the resolution or the collision check, answered within budget + 0.5 s
    err = json.loads(reply.err.payload.to_bytes())
    assert err["code"] == "timed_out" and err["field"] == "allowed_planning_time", err
    assert plan.t.size == 201  # served right after, on the only worker
    assert elapsed < 5.0 + 0.5


@pytest.mark.parametrize(
    "method, dt, budget",
    [
        ("pseudoinverse", 1e-4, 1.0),
        ("pseudoinverse", 1e-3, 0.1),
        ("udmp-closed-form", 2e-4, 1.0),
        ("udmp-closed-form", 2e-3, 0.1),
    ],
)
@pytest.mark.timing
def test_the_refusal_comes_before_any_planning(processor, method, dt, budget):
    t0 = time.monotonic()
    outcome = processor.process(
        "plan",
        _req(
            task={"name": TASK, "params": {"dt": dt}}, method=method, allowed_planning_time=budget
        ),
    )
    assert outcome.code == "timed_out" and b"refused" in outcome.body
    # the method's own lower bound (10 s square, 4 substeps, 3 joints) is over the budget
    m = planner.get_method(method)
    cost = m.cost(processor.catalogue.robot(ROBOT), 10.0, dt, m.options(None))
    assert cost.least > budget and 0 < cost.reserve < cost.least
    assert time.monotonic() - t0 < 0.5


@pytest.mark.parametrize("method, budget", [("pseudoinverse", 2.0), ("udmp-closed-form", 2.5)])
@pytest.mark.timing
def test_an_accepted_closed_form_request_is_answered_within_its_budget(processor, method, budget):
    """5e4 intervals, 2e5 steps: 1.6 s (pseudoinverse) and 2.1 s (UDMP) by the cost model,
    so accepted; 3.9 s and 6.2 s measured here, so stopped by the deadline."""
    body = _req(task={"name": TASK, "params": {"dt": 2e-4}}, method=method)
    processor.process("plan", _req(method=method))  # caches: robot, dynamics, task
    t0 = time.monotonic()
    outcome = processor.process("plan", _with_budget(body, budget))
    elapsed = time.monotonic() - t0
    assert b"refused" not in outcome.body
    assert outcome.code in ("timed_out", "ok")  # "ok" only on a machine 2x faster
    assert elapsed < budget + 0.5


def _with_budget(body: bytes, budget: float) -> bytes:
    obj = json.loads(body)
    obj["allowed_planning_time"] = budget
    return json.dumps(obj).encode()


def test_ordinary_requests_are_not_refused(processor):
    for task in ({"name": TASK}, {"name": "circle"}, {"name": TASK, "params": {"dt": 0.01}}):
        outcome = processor.process("plan", _req(task=task, allowed_planning_time=10.0))
        assert outcome.ok, outcome.body[:300]


# --------------------------------------------------------------------------- item 5

#: Requests whose errors came from below the declared models (issue 16, item 5).
DEEP_ERRORS = {
    "limits +-1e308 (allocation weights)": _req(
        method="udmp-closed-form", actuator_limits={"T2": [-1e308, 1e308]}
    ),
    "waypoints +-1e308 (spline coeffs)": _req(
        task={"waypoints": {"t": [0, 5, 10], "p": [[0, 0, 0], [-1e308, 0, 0], [1e308, 0, 0]]}}
    ),
    "dt 1e-300 (300-digit grid size)": _req(task={"name": TASK, "params": {"dt": 1e-300}}),
    "weights T2 +-1e308": _req(options={"T2": [-1e308, 1e308]}),
}


def assert_public(err: dict) -> None:
    """A request path or no field; no numpy repr; no number with more than 4 digits."""
    field, message = err["field"], err["message"]
    assert field is None or re.match(r"[^.\[]+", field).group(0) in REQUEST_FIELDS, err
    assert "array(" not in message and "np." not in message and "dtype" not in message, err
    for number in re.findall(r"\d+\.\d+", message):  # 1.06249842 -> 1.062; 0.0001 is fine
        assert len(number.replace(".", "").lstrip("0")) <= 4, err
    assert not re.search(r"\d{7,}", message), err  # 300 digits -> 1e+301
    assert len(message) <= 1000


@pytest.mark.parametrize("case", sorted(DEEP_ERRORS))
def test_error_replies_name_request_paths_and_short_numbers(processor, case):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcome = processor.process("plan", DEEP_ERRORS[case])
    assert not outcome.ok
    assert_public(json.loads(outcome.body))
    assert [w for w in caught if issubclass(w.category, RuntimeWarning)] == []


def _overflowing(monkeypatch):
    """Make every plan overflow once in numpy before planning: no request within the
    declared ranges overflows any more (the ranges of issue 16 item 4 closed the ones
    found), so the counting is tested with an overflow of our own."""
    solve_context = planner.solve_context

    def overflow_then_plan(*args, **kwargs):
        np.float64(1e308) * np.float64(10.0)  # RuntimeWarning: overflow
        return solve_context(*args, **kwargs)

    monkeypatch.setattr(planner, "solve_context", overflow_then_plan)


def test_numerical_warnings_are_counted_not_printed(processor, monkeypatch):
    _overflowing(monkeypatch)
    body = _req()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcome = processor.process("plan", body)
    assert outcome.ok
    assert [str(w.message) for w in caught] == []
    assert outcome.fields["numerical_warnings"] >= 1
    # in a worker process (one request at a time) Python-level RuntimeWarnings count too
    capturing = RequestProcessor(capture_warnings=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        outcome = capturing.process("plan", body)
        warnings.warn("outside a request", RuntimeWarning, stacklevel=1)
    assert [str(w.message) for w in caught] == ["outside a request"]  # filters restored
    assert outcome.fields["numerical_warnings"] >= 1


def test_public_message_shortens_numpy_reprs_and_long_numbers():
    weights = np.array([1.06249842, np.inf, 1.00000416, 1.0, 1.0, 1.0, 1.24999369, 5.0])
    text = public_message(f"weights must be positive, got {weights!r} and {np.float64(1 / 3)!r}")
    assert (
        text
        == "weights must be positive, got [1.062, inf, 1, 1., 1., 1., ...] (8 values) and 0.3333"
    )
    grid = f"grid of {10.0 / 1e-300:.0f} intervals"  # the 302-character message of the issue
    assert public_message(grid) == "grid of 1e+301 intervals"
    kept = "task.waypoints.t[12] = 3.5 in plan-request/1 (T2: 1e+04, 123456 steps, id 425d8e4)"
    assert public_message(kept) == kept
    assert public_message("x" * 5000).endswith("...") and len(public_message("x" * 5000)) == 1000


# --------------------------------------------------------------------------- item 12


def test_the_service_caps_the_messages_it_receives():
    cfg = server_config(max_message_size=5 << 20)
    assert json.loads(cfg.get_json(MESSAGE_SIZE_KEY)) == 5 << 20
    mine = server_config(
        {"transport": {"link": {"rx": {"max_message_size": 1 << 24}}}}, max_message_size=5 << 20
    )
    assert json.loads(mine.get_json(MESSAGE_SIZE_KEY)) == 1 << 24  # the user's value stays
    assert json.loads(server_config().get_json(MESSAGE_SIZE_KEY)) == 1 << 30  # Zenoh's default


def _rss_peak_mb(pid: int) -> float:
    status = open(f"/proc/{pid}/status").read()
    return int(re.search(r"VmHWM:\s+(\d+)", status).group(1)) / 1024


def test_a_50_mb_body_is_dropped_before_it_is_buffered_and_warnings_stay_out_of_the_log():
    with served("cap/planner", "--workers", "1") as (proc, endpoint, log_path):
        with plain_session(endpoint) as session:
            before = _rss_peak_mb(proc.pid)
            replies = list(
                session.get(
                    "cap/planner/plan",
                    payload=b"x" * 50_000_000,
                    timeout=3.0,
                    congestion_control=zenoh.CongestionControl.BLOCK,
                )
            )
            after = _rss_peak_mb(proc.pid)
            # no reply from the service: only Zenoh's own timeout marker
            assert [(r.ok, r.err.payload.to_bytes()) for r in replies] == [(None, b"Timeout")]
            ok = list(session.get("cap/planner/plan", payload=_req(), timeout=30.0))
            overflow = DEEP_ERRORS["limits +-1e308 (allocation weights)"]
            (err,) = list(session.get("cap/planner/plan", payload=overflow, timeout=30.0))
        assert ok and ok[0].ok is not None  # the link and the service are fine
        assert_public(json.loads(err.err.payload.to_bytes()))
        log = log_path.read_text()
    assert after - before < 20.0, (before, after)
    # no raw warning in the log; the out-of-range request has its log line
    assert "RuntimeWarning" not in log and "encountered in" not in log, log
    assert re.search(r"plan id=None .* status=invalid_request", log)

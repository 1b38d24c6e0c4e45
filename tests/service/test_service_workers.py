"""The worker pool: warm processes by default, threads as an option, deaths, shutdown.

Regressions of issue 16: one dead worker process failed every in-flight request with
BrokenProcessPool (item 10); the default pool planned one request at a time and paid the
NLP build on the first request (13); SIGTERM waited for running plans (1).
"""

from __future__ import annotations

import json
import os
import signal
import time

import pytest
from test_service import ROBOT, TASK, _req, assert_same_plan, running_server, served

import planner
from service import PlannerClient

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

#: A closed-form plan the cost model accepts (>= 3.2 s estimated) that runs ~7 s here
#: (1e5 intervals: compiled resolution ~1 s, then the collision check of 1e5 postures).
SLOW = _req(task={"name": TASK, "params": {"dt": 1e-4}}, allowed_planning_time=60.0)


def _code(reply) -> str:
    return "ok" if reply.ok is not None else json.loads(reply.err.payload.to_bytes())["code"]


def _wait_until(predicate, timeout: float = 30.0) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError("condition not reached")
        time.sleep(0.05)


def test_default_pool_is_warm_processes_the_first_nlp_request_finds_its_build():
    with running_server(prefix="warm/planner") as (server, endpoint):
        assert server.executor == "process" and len(server.worker_pids()) == 2
        assert os.getpid() not in server.worker_pids()
        with PlannerClient(endpoint, prefix="warm/planner", timeout=60.0) as c:
            reply = c.plan_reply(
                _plan_request({"name": TASK, "params": {"ramp": True}}, "udmp-nlp")
            )
            status = c.status()
    assert reply.plan.stats["cache"] == "memory"  # built (or loaded) at start, not now
    assert status["executor"] == "process" and status["counts"]["ok"] == 1


def _plan_request(task, method):
    from service import wire

    return wire.PlanRequest(robot=ROBOT, task=task, method=method, allowed_planning_time=50.0)


def test_threads_remain_an_option(paper_robot):
    want = planner.plan(paper_robot, TASK, method="pseudoinverse")
    with running_server(executor="thread", warm=False, prefix="thr/planner") as (srv, ep):
        assert srv.worker_pids() == []
        with PlannerClient(ep, prefix="thr/planner", timeout=30.0) as c:
            assert_same_plan(c.plan(ROBOT, TASK, "pseudoinverse"), want)
            assert c.status()["executor"] == "thread"


def test_a_dead_worker_fails_only_the_request_it_was_planning(paper_robot):
    want = planner.plan(paper_robot, TASK, method="pseudoinverse")
    with running_server(workers=2, prefix="die/planner") as (server, endpoint):
        with PlannerClient(endpoint, prefix="die/planner", timeout=60.0) as c:
            get = c._session.get
            slow = [get("die/planner/plan", payload=SLOW, timeout=60.0) for _ in range(2)]
            _wait_until(lambda: c.status()["running"] == 2)
            quick = [get("die/planner/plan", payload=_req(), timeout=60.0) for _ in range(3)]
            time.sleep(0.3)
            victim = server.worker_pids()[0]
            os.kill(victim, signal.SIGKILL)
            slow_replies = [list(h) for h in slow]
            quick_replies = [list(h) for h in quick]
            assert all(len(r) == 1 for r in slow_replies + quick_replies)
            codes = sorted(_code(r[0]) for r in slow_replies)
            assert codes == ["internal", "ok"], codes  # only the one on the dead worker
            (dead,) = [r[0] for r in slow_replies if r[0].ok is None]
            message = json.loads(dead.err.payload.to_bytes())["message"]
            assert "worker process planning this request died" in message and "-9" in message
            for r in quick_replies:  # queued behind: planned by the survivor or the new one
                assert r[0].ok is not None
                assert_same_plan(_plan(r[0]), want)
            pids = server.worker_pids()
            assert len(pids) == 2 and victim not in pids  # restarted
            assert c.plan(ROBOT, TASK, "pseudoinverse").t.size == want.t.size


def _plan(reply):
    from service import wire

    return wire.decode_plan_reply(reply.ok.payload.to_bytes()).plan


@pytest.mark.parametrize("executor", ["process", "thread"])
@pytest.mark.timing
def test_sigterm_stops_running_plans_after_the_grace_time(executor):
    args = ("--executor", executor, "--shutdown-grace", "1", "--workers", "1")
    with served("term/planner", *args) as (proc, endpoint, log_path):
        with PlannerClient(endpoint, prefix="term/planner", timeout=60.0) as c:
            running = c._session.get("term/planner/plan", payload=SLOW, timeout=60.0)
            queued = c._session.get("term/planner/plan", payload=_req(), timeout=60.0)
            _wait_until(lambda: c.status()["running"] == 1)
            t0 = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            replies = [list(running), list(queued)]
            assert proc.wait(timeout=30.0) == 0
            closed_in = time.monotonic() - t0
        log = log_path.read_text()
    codes = [_code(r[0]) for r in replies]
    assert codes == ["busy", "busy"], codes  # "shutting down; retry later"
    assert closed_in < 1.0 + 2.0, closed_in  # grace + start-to-exit, not the plan's ~5 s
    assert "Traceback" not in log, log


def _children(pid: int) -> list[int]:
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = open(f"/proc/{entry}/stat").read()
            except OSError:
                continue
            if int(stat.rpartition(")")[2].split()[1]) == pid:
                kids.append(int(entry))
    return kids


def test_workers_exit_when_the_service_is_killed():
    with served("orphan/planner", "--workers", "2") as (proc, _endpoint, _log):
        children = _children(proc.pid)  # 2 workers and multiprocessing's resource tracker
        assert len(children) >= 2
        proc.kill()  # SIGKILL: no shutdown code runs
        proc.wait()
    _wait_until(lambda: not any(os.path.exists(f"/proc/{c}") for c in children), 10.0)

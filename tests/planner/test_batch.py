"""Tests of ``planner.batch``: manifests, the local pool, Dask, failures, resume, fault pairs."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError
from planner import batch
from planner.batch import fault_pairs
from planner.batch.progress import Progress
from planner.cli import batch as batch_cli

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

# A short square (8 harmonics, 0.1 s grid): ~0.1-0.3 s per plan.
SHORT_SQUARE = {"name": "square", "params": {"harmonics": 8, "dt": 0.1}}

MANIFEST = """
[[jobs]]
id = "pinv"
robot = "paper-uvms"
task = {name = "square", params = {harmonics = 8, dt = 0.1}}
method = "pseudoinverse"

[[jobs]]
id = "bad-robot"
robot = "no-such-robot"
task = "square"

[[jobs]]
id = "bad-option"
robot = "paper-uvms"
task = {name = "square", params = {harmonics = 8, dt = 0.1}}
options = {bogus = 1.0}

[sweep]
robots = ["paper-uvms"]
tasks = [{name = "square", params = {harmonics = 8, dt = 0.1}}]
methods = ["udmp-closed-form"]
fault_sets = [[], [{actuator = 0, time = 1.0}]]
"""


def crash_on_marker(job_id: str, request: dict) -> dict:
    """Job function for the tests: the worker process dies on the job ``crash``."""
    if job_id == "crash":
        os._exit(3)
    return batch.plan_job(job_id, request)


@pytest.fixture()
def manifest(tmp_path: Path) -> Path:
    path = tmp_path / "manifest.toml"
    path.write_text(MANIFEST, encoding="utf-8")
    return path


def _plan_direct(request: dict) -> planner.Plan:
    return planner.plan(
        request["robot"],
        request["task"],
        method=request.get("method", "udmp-closed-form"),
        faults=[(f["actuator"], f["time"]) for f in request.get("faults", [])],
    )


# --------------------------------------------------------------------------- manifests


def test_manifest_expands_sweep_with_stable_ids(manifest: Path, tmp_path: Path) -> None:
    jobs = batch.load_manifest(manifest)
    assert [j.id for j in jobs[:3]] == ["pinv", "bad-robot", "bad-option"]
    assert len(jobs) == 3 + 2  # 1 robot x 1 task x 1 method x 2 fault sets
    sweep = jobs[3:]
    assert all(j.id.startswith("job-") and len(j.id) == 16 for j in sweep)
    assert sweep[0].id != sweep[1].id
    assert sweep[1].request["faults"] == [{"actuator": 0, "time": 1.0}]
    assert sweep[1].faults_label == "0@1.0"
    # the same request gives the same id, whatever the manifest format
    again = batch.load_manifest(manifest)
    assert [j.id for j in again] == [j.id for j in jobs]
    jsonl = tmp_path / "m.jsonl"
    jsonl.write_text(
        "\n".join(json.dumps({k: v for k, v in j.request.items() if k != "id"}) for j in sweep),
        encoding="utf-8",
    )
    assert [j.id for j in batch.load_manifest(jsonl)] == [j.id for j in sweep]


def test_manifest_errors_name_the_field(tmp_path: Path) -> None:
    dup = tmp_path / "dup.toml"
    dup.write_text('[[jobs]]\nid = "a"\nrobot = "x"\ntask = "square"\n' * 2, encoding="utf-8")
    with pytest.raises(InvalidRequestError, match=r"jobs\[1\]\.id: 'a' repeats jobs\[0\]"):
        batch.load_manifest(dup)
    bad = tmp_path / "bad.toml"
    bad.write_text('[sweep]\nrobots = ["paper-uvms"]\ntasks = ["square"]\nmethod = "x"\n')
    with pytest.raises(InvalidRequestError, match=r"sweep\.method: unknown key") as info:
        batch.load_manifest(bad)
    assert info.value.field == "sweep.method"
    yaml = tmp_path / "jobs.yaml"
    yaml.write_text("jobs: []\n")
    with pytest.raises(InvalidRequestError, match=r"must end in \.toml or \.jsonl"):
        batch.load_manifest(yaml)


# --------------------------------------------------------------------------- execution


def _check_results(result: batch.BatchResult, jobs: list[batch.BatchJob]) -> None:
    recs = result.by_id()
    assert set(recs) == {j.id for j in jobs}
    assert recs["bad-robot"].error["code"] == "unknown_name"
    assert recs["bad-robot"].error["field"] == "robot"
    assert recs["bad-option"].error["code"] == "invalid_request"
    assert recs["bad-option"].error["field"] == "options.bogus"
    assert result.n_ok == 3 and result.n_failed == 2
    out = result.out_dir
    for job in jobs:
        path = out / f"{job.file_stem}.npz"
        assert path.exists() == recs[job.id].ok
    # summaries: one line per job, CSV with a header
    lines = (out / "summary.jsonl").read_text().splitlines()
    assert sorted(json.loads(line)["id"] for line in lines) == sorted(recs)
    assert len((out / "summary.csv").read_text().splitlines()) == len(jobs) + 1


def test_local_and_dask_runs_agree(manifest: Path, tmp_path: Path) -> None:
    jobs = batch.load_manifest(manifest)
    local = batch.run_jobs(jobs, tmp_path / "local", workers=2, progress=False)
    _check_results(local, jobs)
    # a batch job gives exactly the plan of a direct call
    pinv = planner.Plan.load(tmp_path / "local" / "pinv.npz")
    direct = _plan_direct(jobs[0].request)
    np.testing.assert_array_equal(pinv.F, direct.F)
    assert local.by_id()["pinv"].metrics["effort_integral"] == direct.metrics["effort_integral"]

    dask = batch.run_jobs(jobs, tmp_path / "dask", dask="local:2", progress=False)
    assert dask.backend == "dask-local:2"
    _check_results(dask, jobs)
    for job in jobs:
        a, b = local.by_id()[job.id], dask.by_id()[job.id]
        assert a.status == b.status
        assert a.metrics == pytest.approx(b.metrics, rel=1e-12, abs=0.0)
        if a.ok:
            pa = planner.Plan.load(tmp_path / "local" / f"{job.file_stem}.npz")
            pb = planner.Plan.load(tmp_path / "dask" / f"{job.file_stem}.npz")
            np.testing.assert_allclose(pa.q, pb.q, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(pa.F, pb.F, rtol=1e-12, atol=1e-9)


def test_thread_executor_gives_the_plans_of_direct_calls(manifest: Path, tmp_path: Path) -> None:
    """Threads of this process: the same records and the plans of direct calls."""
    jobs = batch.load_manifest(manifest)
    threads = batch.run_jobs(jobs, tmp_path, workers=2, executor="thread", progress=False)
    assert threads.backend == "threads:2"
    _check_results(threads, jobs)
    for job in jobs:
        if threads.by_id()[job.id].ok:
            got = planner.Plan.load(tmp_path / f"{job.file_stem}.npz")
            np.testing.assert_array_equal(got.F, _plan_direct(job.request).F)
    with pytest.raises(InvalidRequestError, match="executor"):
        batch.run_jobs(jobs, tmp_path / "x", executor="fork", progress=False)


def test_cli_picks_threads_for_closed_form_batches_only() -> None:
    default = {"robot": "paper-uvms", "task": "square"}  # the default method: udmp-closed-form
    closed = batch.jobs_from_requests([{**default, "method": "pseudoinverse"}, default])
    assert batch_cli._executor("auto", closed) == "thread"
    for other in ("udmp-nlp", "magic"):
        mixed = batch.jobs_from_requests(
            [
                {"robot": "paper-uvms", "task": "square", "method": m}
                for m in ("pseudoinverse", other)
            ]
        )
        assert batch_cli._executor("auto", mixed) == "process"
    assert batch_cli._executor("process", closed) == "process"


def test_dead_worker_is_recorded_and_the_rest_complete(tmp_path: Path) -> None:
    requests = [
        {
            "id": f"ok-{i}",
            "robot": "paper-uvms",
            "task": SHORT_SQUARE,
            "method": "pseudoinverse",
            "faults": [{"actuator": i, "time": 2.0}],
        }
        for i in range(4)
    ]
    requests.insert(1, {"id": "crash", "robot": "paper-uvms", "task": SHORT_SQUARE})
    jobs = batch.jobs_from_requests(requests)
    result = batch.run_jobs(jobs, tmp_path, workers=2, job_function=crash_on_marker, progress=False)
    recs = result.by_id()
    assert recs["crash"].status == "failed"
    assert recs["crash"].error["code"] == "worker_died"
    assert [recs[f"ok-{i}"].status for i in range(4)] == ["ok"] * 4
    assert result.n_failed == 1
    for i in range(4):
        assert planner.Plan.load(tmp_path / f"ok-{i}.npz").faults == ((i, 2.0),)


@pytest.mark.slow
def test_dead_dask_worker_is_recorded_and_the_rest_complete(tmp_path: Path) -> None:
    # the nanny restarts a dead worker and the scheduler re-runs its tasks; a task that
    # kills 1 + allowed-failures (default 3) workers ends as KilledWorker (~10-15 s here)
    requests = [
        {"id": f"ok-{i}", "robot": "paper-uvms", "task": SHORT_SQUARE, "method": "pseudoinverse"}
        for i in range(3)
    ]
    requests.insert(1, {"id": "crash", "robot": "paper-uvms", "task": SHORT_SQUARE})
    jobs = batch.jobs_from_requests(requests)
    result = batch.run_jobs(
        jobs, tmp_path, dask="local:2", job_function=crash_on_marker, progress=False
    )
    recs = result.by_id()
    assert recs["crash"].error["code"] == "worker_died"
    assert "KilledWorker" in recs["crash"].error["message"]
    assert [recs[f"ok-{i}"].status for i in range(3)] == ["ok"] * 3


def test_a_dask_cluster_that_loses_every_worker_for_good_ends_the_batch(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # it used to wait for ever: Dask closes a nanny for good when its restarted worker has
    # not registered within the lost-worker timeout (on a loaded machine a worker that
    # imports the planner takes longer than Dask's 15 s); here 0.1 s, so the one nanny is
    # closed after the crash and no worker is left
    from planner.batch import dask_cluster
    from planner.batch.dask_cluster import run_dask

    monkeypatch.setattr(dask_cluster, "LOCAL_RESTART_TIMEOUT", "0.1s")

    requests = [
        {"id": "crash", "robot": "paper-uvms", "task": SHORT_SQUARE, "method": "pseudoinverse"},
        {"id": "after", "robot": "paper-uvms", "task": SHORT_SQUARE, "method": "pseudoinverse"},
    ]
    jobs = batch.jobs_from_requests(requests)
    done: dict[str, dict] = {}
    import threading

    run = threading.Thread(
        target=run_dask,
        args=(jobs, "local:1", crash_on_marker),
        kwargs={
            "on_done": lambda job, outcome, wall: done.setdefault(job.id, outcome),
            "no_worker_timeout": 3.0,
        },
        daemon=True,
    )
    run.start()
    run.join(timeout=120.0)  # 20-30 s here; the old code never returned
    assert not run.is_alive(), "the batch waits for a cluster without workers"
    assert set(done) == {"crash", "after"}
    for outcome in done.values():
        assert outcome["status"] == "failed" and outcome["error"]["code"] == "worker_died"
    assert any("no worker for 3 s" in o["error"]["message"] for o in done.values())


def test_resume_completes_only_what_is_missing(tmp_path: Path) -> None:
    requests = [
        {
            "robot": "paper-uvms",
            "task": SHORT_SQUARE,
            "method": "pseudoinverse",
            "faults": [{"actuator": i, "time": 1.0}],
        }
        for i in range(5)
    ]
    jobs = batch.jobs_from_requests(requests)
    first = batch.run_jobs(jobs, tmp_path, workers=1, max_jobs=2, progress=False)
    assert [r.id for r in first.records] == [j.id for j in jobs[:2]]
    # damage one finished plan: resume must redo it
    (tmp_path / f"{jobs[0].file_stem}.npz").write_bytes(b"not a zip file")
    second = batch.run_jobs(jobs, tmp_path, workers=2, resume=True, progress=False)
    assert second.skipped == (jobs[1].id,)
    assert sorted(r.id for r in second.records) == sorted([jobs[0].id, *[j.id for j in jobs[2:]]])
    assert second.n_failed == 0
    summary = batch.read_summary(tmp_path)
    assert set(summary) == {j.id for j in jobs} and all(r.ok for r in summary.values())
    lines = (tmp_path / "summary.jsonl").read_text().splitlines()
    assert len(lines) == 5  # resume rewrote the summary: one line per job
    third = batch.run_jobs(jobs, tmp_path, resume=True, progress=False)
    assert third.records == () and len(third.skipped) == 5


def test_progress_bar_and_log_lines() -> None:
    rec = batch.JobRecord("j1", "r", "square", "m", "", "ok", None, 0.1, 0.2, "h:1")
    log = io.StringIO()
    bar = Progress(2, stream=log)
    bar.update(rec)
    assert log.getvalue().startswith("batch: 1/2 j1 ok (0.20 s), 0 failed, ETA ")

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty = Tty()
    bar = Progress(2, stream=tty)
    bar.update(rec)
    bar.update(batch.JobRecord("j2", "r", "t", "m", "", "failed", {"code": "x"}, 0, 0, ""))
    assert "\r[" + "#" * 15 + "." * 15 + "] 1/2 done, 0 failed" in tty.getvalue()
    assert tty.getvalue().endswith("2/2 done, 1 failed, ETA 00:00 \n")


# --------------------------------------------------------------------------- fault pairs


def test_fault_pairs_authority_matches_allocation_rank(tmp_path: Path) -> None:
    import models

    robot = models.load_robot("paper-uvms")
    jobs = fault_pairs.fault_pairs_jobs(task=SHORT_SQUARE, method="pseudoinverse")
    assert len(jobs) == 1 + 8 + 28
    result = batch.run_jobs(jobs, tmp_path, workers=2, progress=False)
    # the closed forms refuse, as the NLP does, the fault sets that lose authority (12)
    failed = [r for r in result.records if not r.ok]
    assert len(failed) == 12 and all(r.error["code"] == "infeasible" for r in failed)
    rows = {r.id: r for r in fault_pairs.fault_pairs_table(tmp_path)}
    assert rows["fp-none"].effort_ratio == 1.0 and rows["fp-none"].authority
    E = np.asarray(robot.allocation_matrix)  # (6+n, p)
    names = list(robot.actuator_names)
    deficient = []
    for row in rows.values():
        keep = [i for i, n in enumerate(names) if n not in row.failed]
        full_rank = np.linalg.matrix_rank(E[:, keep]) == E.shape[0]
        # authority is kept exactly when the surviving columns of E span tau's space
        assert row.authority == full_rank, row.id
        if not full_rank:
            deficient.append(row.failed)
            assert not row.feasible
        # feasibility is exactly "authority and no thruster over its limits"
        assert row.feasible == (row.authority and row.thruster_time_over_limits == 0.0)
    # two of the same four-thruster group (T1-T4 horizontal, T5-T8 vertical) leave 3
    # directions to 2 thrusters: 2 x C(4, 2) = 12 pairs; no single fault loses authority
    assert len(deficient) == 12 and all(len(f) == 2 for f in deficient)
    csv_path, png = fault_pairs.write_fault_pairs_report(list(rows.values()), tmp_path)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(csv_path.read_text().splitlines()) == 1 + 37
    text = fault_pairs.format_fault_pairs(list(rows.values()))
    assert "of 28 thruster pairs feasible" in text


def test_cli_handler_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import argparse

    parser = argparse.ArgumentParser(prog="uvms-plan batch")
    batch_cli.add_arguments(parser)
    good = tmp_path / "good.jsonl"
    req = {"robot": "paper-uvms", "task": SHORT_SQUARE, "method": "pseudoinverse"}
    good.write_text(json.dumps(req) + "\n# a comment\n\n", encoding="utf-8")
    args = parser.parse_args([str(good), "--out", str(tmp_path / "a"), "--workers", "1"])
    assert batch_cli.run(args) == 0
    assert "batch: 1 ok, 0 failed, 0 skipped (resume)" in capsys.readouterr().out
    bad_job = tmp_path / "bad.jsonl"
    bad_job.write_text(json.dumps({**req, "method": "magic"}) + "\n", encoding="utf-8")
    args = parser.parse_args([str(bad_job), "-o", str(tmp_path / "b"), "--no-progress"])
    assert batch_cli.run(args) == 1
    assert batch.read_summary(tmp_path / "b").popitem()[1].error["code"] == "unknown_name"
    broken = tmp_path / "broken.jsonl"
    broken.write_text("{not json\n", encoding="utf-8")
    args = parser.parse_args([str(broken), "-o", str(tmp_path / "c")])
    assert batch_cli.run(args) == 2
    assert "line 1 is not JSON" in capsys.readouterr().err


def test_plan_job_in_process_robot_file_and_errors() -> None:
    preset = Path(__file__).resolve().parents[2] / "models" / "presets" / "paper-uvms.toml"
    req = {
        "schema": "uvms-planner/plan-request/1",
        "robot": str(preset),
        "task": SHORT_SQUARE,
        "method": "pseudoinverse",
    }
    out = batch.plan_job("file", req)
    assert out["status"] == "ok" and out["error"] is None
    by_name = planner.plan("paper-uvms", SHORT_SQUARE, method="pseudoinverse")
    np.testing.assert_array_equal(out["plan"].q, by_name.q)
    # the service decoder validates: unknown keys are refused before any planning
    bad = batch.plan_job("bad", {**req, "colour": "red"})
    assert bad["status"] == "failed" and bad["plan"] is None
    assert bad["error"]["code"] == "invalid_request" and bad["error"]["field"] == "colour"


# ------------------------------------------------------------- failures that stay alone

NON_FINITE = """
[[jobs]]
id = "inf-time"
robot = "paper-uvms"
task = {name = "square", params = {harmonics = 8, dt = 0.1}}
method = "pseudoinverse"
faults = [{actuator = 0, time = inf}]

[[jobs]]
id = "nan-budget"
robot = "paper-uvms"
task = {name = "square", params = {harmonics = 8, dt = 0.1}}
method = "pseudoinverse"
allowed_planning_time = nan

[[jobs]]
id = "fine"
robot = "paper-uvms"
task = {name = "square", params = {harmonics = 8, dt = 0.1}}
method = "pseudoinverse"
"""


def _strict_json(line: str) -> dict:
    def refuse(name: str) -> None:
        raise ValueError(f"{name} in a summary line")

    return json.loads(line, parse_constant=refuse)


def test_non_finite_jobs_fail_alone_and_resume_runs_them_again(tmp_path: Path) -> None:
    path = tmp_path / "m.toml"
    path.write_text(NON_FINITE, encoding="utf-8")
    jobs = batch.load_manifest(path)
    out = tmp_path / "out"
    result = batch.run_jobs(jobs, out, workers=1, progress=False)
    recs = result.by_id()
    assert recs["fine"].ok
    assert recs["inf-time"].error["field"] == "faults[0].time"
    assert recs["nan-budget"].error["field"] == "allowed_planning_time"
    assert all(r.error["code"] == "invalid_request" for r in (recs["inf-time"], recs["nan-budget"]))
    lines = [_strict_json(x) for x in (out / "summary.jsonl").read_text().splitlines()]
    assert {x["id"]: x["request"].get("allowed_planning_time") for x in lines}[
        "nan-budget"
    ] == "NaN"
    again = batch.run_jobs(jobs, out, workers=1, resume=True, progress=False)
    assert again.skipped == ("fine",)
    assert sorted(r.id for r in again.records) == ["inf-time", "nan-budget"]
    assert again.n_failed == 2


def test_ids_that_sanitise_alike_get_their_own_plan_files(tmp_path: Path) -> None:
    ids = ["x/y", "x_y", "x:y"]
    requests = [
        {
            "id": jid,
            "robot": "paper-uvms",
            "task": SHORT_SQUARE,
            "method": "pseudoinverse",
            "faults": [{"actuator": i, "time": 1.0}],
        }
        for i, jid in enumerate(ids)
    ]
    jobs = batch.jobs_from_requests(requests)
    assert len({j.file_stem for j in jobs}) == 3 and jobs[1].file_stem == "x_y"
    result = batch.run_jobs(jobs, tmp_path, workers=1, progress=False)
    assert result.n_ok == 3
    assert len(list(tmp_path.glob("*.npz"))) == 3
    for i, job in enumerate(jobs):
        assert planner.Plan.load(tmp_path / f"{job.file_stem}.npz").faults == ((i, 1.0),)
    with pytest.raises(InvalidRequestError, match=r"letter case") as info:
        batch.jobs_from_requests([{**requests[0], "id": "Job"}, {**requests[1], "id": "job"}])
    assert info.value.field == "jobs[1].id"


def test_resume_reruns_jobs_whose_plan_file_is_corrupt(tmp_path: Path) -> None:
    from test_plan_file import _crafted

    requests = [
        {"robot": "paper-uvms", "task": SHORT_SQUARE, "method": "pseudoinverse", "faults": f}
        for f in ([], [{"actuator": 1, "time": 1.0}], [{"actuator": 2, "time": 1.0}])
    ]
    jobs = batch.jobs_from_requests(requests)
    batch.run_jobs(jobs, tmp_path, workers=1, progress=False)
    first = tmp_path / f"{jobs[0].file_stem}.npz"
    first.write_bytes(_crafted()["q NaN"])  # a valid zip holding NaN (it used to load)
    second = tmp_path / f"{jobs[1].file_stem}.npz"
    second.write_bytes(second.read_bytes()[: second.stat().st_size // 2])
    again = batch.run_jobs(jobs, tmp_path, workers=1, resume=True, progress=False)
    assert again.skipped == (jobs[2].id,)
    assert sorted(r.id for r in again.records) == sorted([jobs[0].id, jobs[1].id])
    assert again.n_failed == 0 and np.isfinite(planner.Plan.load(first).q).all()


def _children(pid: int) -> list[int]:
    """Pids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited (nobody may reap it in a container)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")
@pytest.mark.timing
def test_workers_exit_when_the_batch_process_is_killed(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    slow = {"name": "square", "params": {"harmonics": 30, "dt": 2e-4}}  # a few s per job
    manifest = tmp_path / "m.jsonl"
    manifest.write_text(
        "\n".join(
            json.dumps(
                {"robot": "paper-uvms", "task": slow, "method": "pseudoinverse", "id": f"j{i}"}
            )
            for i in range(8)
        ),
        encoding="utf-8",
    )
    cmd = [sys.executable, "-m", "planner.cli", "batch", str(manifest), "-o", str(tmp_path / "o")]
    # closed-form jobs run on threads by default (--executor auto): ask for processes
    args = ["--workers", "2", "--executor", "process", "--no-progress"]
    parent = subprocess.Popen([*cmd, *args], cwd=tmp_path)
    children: list[int] = []
    try:
        deadline = time.monotonic() + 60.0
        while len(_children(parent.pid)) < 3 and time.monotonic() < deadline:  # 2 + tracker
            time.sleep(0.2)
        children = _children(parent.pid)
        assert len(children) >= 3, children
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10.0
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert [c for c in children if _alive(c)] == []
    finally:  # never leave a process of this test behind
        if parent.poll() is None:
            parent.kill()
            parent.wait(timeout=10)
        for c in children:
            if _alive(c):
                os.kill(c, signal.SIGKILL)


def _fake_nlp_result(out: Path, jid: str, F_scale: float, objective: float) -> None:
    """A results-folder entry: a plan of constant thrust ``F_scale`` N on every thruster of
    paper-uvms over 1 s (effort 8 F_scale^2 N^2 s) and its summary line."""
    n, nd, p = 4, 9, 11
    t = np.linspace(0.0, 1.0, n + 1)
    plan = planner.Plan(
        t=t,
        q=np.zeros((n + 1, nd)),
        w=np.zeros((n + 1, nd)),
        w_dot=np.zeros((n + 1, nd)),
        F=np.full((n, p), F_scale),
        ee=np.zeros((n + 1, 3)),
        ee_ref=np.zeros((n + 1, 3)),
        method="udmp-nlp",
        robot_name="paper-uvms",
        stats={"objective": objective},
    )
    plan.save(out / f"{jid}.npz")
    rec = batch.JobRecord(jid, "paper-uvms", "square", "udmp-nlp", "", "ok", None, 0.0, 0.0, "")
    with open(out / "summary.jsonl", "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec.to_json()) + "\n")


def test_fault_pairs_keep_the_better_start_and_flag_local_minima(tmp_path: Path) -> None:
    """Two starts per fault set: the lower NLP objective is kept (not the lower effort).
    T1 alone ends above T1+T2 in objective from both starts: a worse local optimum (a
    pair's feasible set is inside its single's), flagged; T3 alone costs more effort than
    T3+T4 at a lower objective: flagged as effort, not optimum."""
    starts = ("ik", "udmp-closed-form")
    jobs = fault_pairs.fault_pairs_jobs(task=SHORT_SQUARE, method="udmp-nlp", starts=starts)
    assert len(jobs) == 2 * 37 and {j.id for j in jobs} >= {
        "fp-T1-T2.ik",
        "fp-none.udmp-closed-form",
    }
    assert jobs[1].request["options"] == {"initial_guess": "udmp-closed-form"}
    for jid, F, obj in [
        ("fp-none.ik", 10.0, 1.0),
        ("fp-none.udmp-closed-form", 10.0, 1.0),
        ("fp-T1.ik", 12.0, 9.0),  # higher effort, lower objective: kept
        ("fp-T1.udmp-closed-form", 11.0, 9.5),
        ("fp-T1-T2.ik", 11.5, 5.0),
        ("fp-T3.ik", 14.0, 2.0),
        ("fp-T3-T4.udmp-closed-form", 13.0, 3.0),
    ]:
        _fake_nlp_result(tmp_path, jid, F, obj)
    rows = {r.id: r for r in fault_pairs.fault_pairs_table(tmp_path)}
    t1 = rows["fp-T1"]
    assert (t1.start, t1.starts, t1.objective) == ("ik", 2, 9.0)
    assert t1.effort_ratio == pytest.approx(1.44)
    assert (rows["fp-T3-T4"].start, rows["fp-T3-T4"].starts) == ("udmp-closed-form", 1)
    assert rows["fp-T5"].status == "missing"
    notes = fault_pairs.fault_pairs_notes(list(rows.values()))
    assert len(notes) == 2
    assert (
        notes[0].startswith("T1 alone has a higher NLP objective") and "local optimum" in notes[0]
    )
    assert notes[1].startswith("T3 alone costs more effort") and "not what the NLP" in notes[1]
    text = fault_pairs.format_fault_pairs(list(rows.values()))
    assert "from 2 starts (ik, udmp-closed-form)" in text and text.count("note: ") == 2

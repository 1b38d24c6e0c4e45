"""The ``fault-pairs`` sweep's ``"nearest"`` start: each fault set also starts from the
kept plan of the fault sets with one thruster fewer, run in stages."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import planner
from planner import batch
from planner.batch import fault_pairs
from planner.batch.fault_pairs_start import START_FROM

RAMPED = {"name": "square", "params": {"ramp": True, "harmonics": 8, "dt": 0.1}}


def _fake(out: Path, jid: str, objective: float, ok: bool = True) -> None:
    """A results-folder entry of job ``jid`` with an NLP ``objective``."""
    n, nd, p = 4, 9, 11
    plan = planner.Plan(
        t=np.linspace(0.0, 1.0, n + 1),
        q=np.zeros((n + 1, nd)),
        w=np.zeros((n + 1, nd)),
        w_dot=np.zeros((n + 1, nd)),
        F=np.zeros((n, p)),
        ee=np.zeros((n + 1, 3)),
        ee_ref=np.zeros((n + 1, 3)),
        method="udmp-nlp",
        robot_name="paper-uvms",
        stats={"objective": objective},
    )
    if ok:
        plan.save(out / f"{jid}.npz")
    status, error = ("ok", None) if ok else ("failed", {"code": "solver", "message": "x"})
    rec = batch.JobRecord(jid, "paper-uvms", "square", "udmp-nlp", "", status, error, 0, 0, "")
    with open(out / "summary.jsonl", "a", encoding="utf-8") as fh:
        fh.write(json.dumps(rec.to_json()) + "\n")


def test_default_nlp_starts_are_the_cold_default_and_the_nearest_plan() -> None:
    jobs = fault_pairs.fault_pairs_jobs(task=RAMPED, method="udmp-nlp")
    ids = [j.id for j in jobs]
    assert len(jobs) == 37 + 36  # no "nearest" start for the healthy robot
    assert ids[:3] == ["fp-none.udmp-closed-form", "fp-T1.udmp-closed-form", "fp-T1.nearest"]
    nearest = jobs[2].request
    assert "options" not in nearest and START_FROM not in nearest  # given by the run


def test_a_nearest_job_starts_from_the_better_converged_subset(tmp_path: Path) -> None:
    for jid, objective, ok in [
        ("fp-none.udmp-closed-form", 1.0, True),
        ("fp-T1.udmp-closed-form", 9.0, True),
        ("fp-T1.nearest", 8.0, True),  # the better of T1's starts
        ("fp-T2.udmp-closed-form", 5.0, False),  # failed: no start
        ("fp-T2.nearest", 7.5, True),
        ("fp-T3.udmp-closed-form", 3.0, False),
        ("fp-T3.nearest", 2.0, False),
    ]:
        _fake(tmp_path, jid, objective, ok)
    sweep = fault_pairs._sweep("paper-uvms", RAMPED, "udmp-nlp", 0.0, None, None)
    jobs_of: dict[str, list] = {}
    for job, failed, _ in sweep:
        jobs_of.setdefault(fault_pairs.set_id(failed), []).append(job)
    records = batch.read_summary(tmp_path)
    by_id = {job.id: (job, failed, start) for job, failed, start in sweep}
    t1t2 = fault_pairs._with_start(by_id["fp-T1-T2.nearest"], jobs_of, records, tmp_path)
    assert Path(t1t2.request[START_FROM]).name == "fp-T2.nearest.npz"  # 7.5 < 8.0
    t1 = fault_pairs._with_start(by_id["fp-T1.nearest"], jobs_of, records, tmp_path)
    assert Path(t1.request[START_FROM]).name == "fp-none.udmp-closed-form.npz"
    # T3 and T4 have no converged plan: T3-T4 has no nearest start, its cold one stays
    assert fault_pairs._with_start(by_id["fp-T3-T4.nearest"], jobs_of, records, tmp_path) is None
    cold = by_id["fp-T3-T4.udmp-closed-form"]
    assert fault_pairs._with_start(cold, jobs_of, records, tmp_path) is cold[0]


@pytest.mark.slow
def test_the_staged_sweep_plans_from_the_nearest_plan_and_keeps_every_stage(
    tmp_path: Path,
) -> None:
    """The real sweep on a short, coarse problem (ramped 10 s square, 20 intervals: too
    coarse for the link rows between the nodes, so plans are judged planned, not safe).
    Measured there: the nearest start took 15-33 iterations per set, the cold one 38-141."""
    result = fault_pairs.run_fault_pairs(
        tmp_path,
        task=RAMPED,
        method="udmp-nlp",
        options={"intervals": 20},
        workers=2,
        progress=False,
    )
    summary = batch.read_summary(tmp_path)
    assert len(summary) == len(result.records) == 37 + 36
    refused = [r for r in summary.values() if not r.ok]  # the 12 pairs without authority
    assert len(refused) == 2 * 12 and {r.error["code"] for r in refused} == {"infeasible"}
    its = {"nearest": 0, "udmp-closed-form": 0}
    for jid, rec in summary.items():
        set_id, _, start = jid.partition(".")
        if not rec.ok or set_id == "fp-none":
            continue
        plan = planner.Plan.load(tmp_path / f"{jid}.npz")
        assert len(plan.t) == 21 and plan.stats["success"]
        its[start] += plan.stats["iterations"]
        if start == "nearest":
            assert plan.stats["start"]["guess"] == "nearest"
            source = plan.stats["start"]["from"].partition(".")[0]  # fp-<subset>
            failed = set(set_id.removeprefix("fp-").split("-"))
            subset = set() if source == "fp-none" else set(source.removeprefix("fp-").split("-"))
            assert subset < failed and len(subset) == len(failed) - 1
    assert its["nearest"] < 0.7 * its["udmp-closed-form"], its
    rows = {r.id: r for r in fault_pairs.fault_pairs_table(tmp_path)}
    assert rows["fp-T1"].starts == 2 and rows["fp-none"].starts == 1

"""The ``fault-pairs`` sweep's table: every fault set judged from its plans (module
:mod:`planner.batch.fault_pairs` defines the sweep, feasibility and the starts).

:class:`FaultPairRow` per fault set, :func:`fault_pairs_table` reads the results folder
(the better plan of a set's starts kept), :func:`fault_pairs_notes` flags the local
optima a pair's smaller feasible set reveals.
"""

from __future__ import annotations

import itertools
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.errors import PlanFileError
from planner.batch.results import read_summary

__all__ = ["FaultPairRow", "fault_pairs_notes", "fault_pairs_table", "fault_sets", "set_id"]


@dataclass(frozen=True)
class FaultPairRow:
    """One fault set of the sweep.

    Attributes
    ----------
    id
        Job id (``fp-none``, ``fp-T3``, ``fp-T1-T2``).
    failed
        Names of the failed thrusters (empty for the healthy robot).
    status
        Job status (``ok`` / ``failed`` / ``missing``).
    feasible
        See the module docstring.
    authority
        ``allocation_unmet_max <= authority_tol``.
    as_nominal
        Authority kept and thruster peak ratio <= the healthy robot's.
    unmet_max
        ``max |tau - E F|`` [N, N m].
    thruster_peak_ratio
        Largest ``|F_i| / limit_i`` over thrusters and time [-].
    thruster_time_over_limits
        Time with any thruster outside its limits [s].
    effort
        ``int sum_thrusters F_i^2 dt`` [N^2 s].
    effort_ratio
        ``effort / effort(no fault)`` [-] (NaN if either is missing).
    error
        Error message of a failed job.
    start
        The start of the kept plan (``""`` for a single-start sweep).
    starts
        Number of starts whose job finished.
    objective
        The kept plan's NLP objective (NaN for closed forms).
    """

    id: str
    failed: tuple[str, ...]
    status: str
    feasible: bool
    authority: bool
    as_nominal: bool
    unmet_max: float
    thruster_peak_ratio: float
    thruster_time_over_limits: float
    effort: float
    effort_ratio: float
    error: str = ""
    start: str = ""
    starts: int = 1
    objective: float = math.nan


def fault_sets(names: list[str]) -> list[tuple[str, ...]]:
    return [(), *[(n,) for n in names], *itertools.combinations(names, 2)]


def set_id(failed: tuple[str, ...]) -> str:
    return "fp-" + ("-".join(failed) if failed else "none")


def _candidates(summary: dict, sid: str) -> list[tuple[str, str]]:
    """``(job id, start)`` of a fault set's jobs in the summary: the plain id (one start)
    or ``<sid>.<start>`` for each start."""
    found = [(jid, jid[len(sid) + 1 :]) for jid in summary if jid.startswith(sid + ".")]
    return sorted(found) or [(sid, "")]


def _better(a: dict, b: dict) -> bool:
    """Whether the measured plan ``a`` beats ``b`` (same fault set, other start)."""
    if math.isfinite(a["objective"]) and math.isfinite(b["objective"]):
        return a["objective"] < b["objective"]
    return a["effort"] < b["effort"]


def fault_pairs_table(
    out_dir: str | os.PathLike,
    robot: str = "paper-uvms",
    authority_tol: float = 1e-3,
) -> list[FaultPairRow]:
    """Read the sweep's results folder and judge every fault set (see module docstring)."""
    import models
    import planner

    rob = models.load_robot(robot)
    p = rob.n_thrusters
    names = list(rob.actuator_names[:p])
    limits = np.asarray(rob.actuator_limits, dtype=float)[:p]  # (p, 2)
    E6 = np.asarray(rob.allocation_matrix, dtype=float)[:6, :p]  # vehicle rows
    summary = read_summary(out_dir)

    def measure(jid: str) -> tuple[str, dict | None, str]:
        """``(status, values or None, error)`` of one job's plan."""
        rec = summary.get(jid)
        if rec is None or not rec.ok:
            err = "" if rec is None else str((rec.error or {}).get("message", ""))
            return ("missing" if rec is None else rec.status), None, err
        try:
            plan = planner.Plan.load(Path(out_dir) / f"{jid}.npz")
        except PlanFileError as exc:
            return "failed", None, str(exc)
        F = np.asarray(plan.F)[:, :p]  # (N, p) thrusters
        dt = np.diff(plan.t)  # (N,)
        ratio = np.maximum(F / limits[:, 1], F / limits[:, 0])  # both limits: lo < 0 < hi
        over = ((F > limits[:, 1] * (1 + 1e-9)) | (F < limits[:, 0] * (1 + 1e-9))).any(axis=1)
        return (
            "ok",
            {
                "unmet_max": float(plan.stats.get("allocation_unmet_max", math.nan)),
                "peak": float(ratio.max()),
                "over": float((over * dt).sum()),
                "effort": float(np.sum(np.sum(F**2, axis=1) * dt)),
                "objective": float(plan.stats.get("objective", math.nan)),
            },
            "",
        )

    raw = []
    for failed in fault_sets(names):
        sid = set_id(failed)
        kept: tuple | None = None
        tried = 0
        for jid, start in _candidates(summary, sid):
            status, v, err = measure(jid)
            tried += status != "missing"
            if kept is None or (v is not None and (kept[3] is None or _better(v, kept[3]))):
                kept = (sid, failed, status, v, err, start)
        raw.append((*kept, max(tried, 1)))
    base = next((r[3] for r in raw if r[0] == "fp-none" and r[3] is not None), None)
    rows = []
    for jid, failed, status, v, err, start, tried in raw:
        if v is None:
            rows.append(
                FaultPairRow(
                    jid,
                    failed,
                    status,
                    False,
                    False,
                    False,
                    math.nan,
                    math.nan,
                    math.nan,
                    math.nan,
                    math.nan,
                    err,
                    start,
                    tried,
                )
            )
            continue
        # Structural authority: the healthy thrusters span every body-frame direction.
        # Closed-form plans also report the force their allocation could not produce;
        # NLP plans satisfy tau = E F by construction (no such figure: NaN).
        healthy = [i for i in range(p) if names[i] not in failed]
        authority = bool(np.linalg.matrix_rank(E6[:, healthy], tol=1e-9) == 6)
        if math.isfinite(v["unmet_max"]):
            authority = authority and v["unmet_max"] <= authority_tol
        rows.append(
            FaultPairRow(
                id=jid,
                failed=failed,
                status=status,
                feasible=authority and v["over"] == 0.0,
                authority=authority,
                as_nominal=authority
                and base is not None
                and v["peak"] <= base["peak"] * (1 + 1e-6),
                unmet_max=v["unmet_max"],
                thruster_peak_ratio=v["peak"],
                thruster_time_over_limits=v["over"],
                effort=v["effort"],
                effort_ratio=v["effort"] / base["effort"]
                if base and base["effort"] > 0
                else math.nan,
                start=start,
                starts=tried,
                objective=v["objective"],
            )
        )
    return rows


def fault_pairs_notes(rows: list[FaultPairRow]) -> list[str]:
    """One line per single fault that costs more than a pair containing it (effort, or
    NLP objective: then the single's solve is a worse local optimum, module docstring)."""
    single = {r.failed[0]: r for r in rows if len(r.failed) == 1 and r.status == "ok"}
    notes = []
    for r in rows:
        if len(r.failed) != 2 or r.status != "ok":
            continue
        for name in r.failed:
            s = single.get(name)
            if s is None:
                continue
            if math.isfinite(s.objective) and s.objective > r.objective:
                notes.append(
                    f"{name} alone has a higher NLP objective ({s.objective:.4g}) than "
                    f"{'+'.join(r.failed)} ({r.objective:.4g}), whose feasible set is "
                    f"smaller: the {name} solve stopped in a worse local optimum "
                    f"(starts tried: {s.starts})"
                )
            elif s.effort_ratio > r.effort_ratio:
                why = (
                    f"objective {s.objective:.4g} <= {r.objective:.4g}: effort is not what "
                    "the NLP minimises"
                    if math.isfinite(s.objective)
                    else "closed-form plans, no optimum"
                )
                notes.append(
                    f"{name} alone costs more effort ({s.effort_ratio:.4g}) than "
                    f"{'+'.join(r.failed)} ({r.effort_ratio:.4g}); {why}"
                )
    return notes

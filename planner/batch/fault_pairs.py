"""The built-in sweep ``fault-pairs``: every pair of failed thrusters, feasibility and cost.

Jobs: the healthy robot (id ``fp-none``), every single thruster fault (``fp-T3``) and
every unordered pair (``fp-T1-T2``), all failing at ``fault_time`` [s], for one robot,
task and method (default ``paper-uvms``, ``square``, ``udmp-closed-form``). For the
8 thrusters of ``paper-uvms``: 1 + 8 + 28 = 37 jobs.

Feasible
--------
A fault set is **feasible** when the plan (a) keeps full authority: the healthy
thrusters span all six body-frame force/moment directions (rank of their columns of
``E``) and, for closed-form plans, reproduce the demanded generalised forces,
``max_k |tau_k - E F_k|_inf <= authority_tol`` (plan stat ``allocation_unmet_max``;
default 1e-3 N or N m; NLP plans meet ``tau = E F`` by construction), and
(b) stays inside the thrust limits: no thruster is outside ``[min, max]`` at any
interval (``thruster_time_over_limits == 0`` s, equivalently
``thruster_peak_ratio <= 1``). The closed-form planners do not clip forces, so (b) is
judged on the unclipped feedforward. A failed job (e.g. the closed-form resolution
diverged) is not feasible.

Every method refuses (``infeasible``, before solving) the fault sets whose healthy
thrusters lose authority in some direction: on paper-uvms the 12 pairs within one group
(horizontal T1-T4 or vertical T5-T8). With ``--method udmp-nlp`` (and a task with a
smooth start, e.g. the ramped square) the other plans are inside the limits by
construction wherever the NLP converges: 16 of the 28 pairs are feasible.

Because a plan of the healthy robot may already exceed the limits (the default
``square`` does with the closed-form methods: peak ``|F|/limit`` about 9), the table also
says whether a fault set is **as nominal**: full authority and a thruster peak ratio no
larger than the healthy robot's (``<= (1 + 1e-6)`` times it): the faults cost no extra
peak thrust.

Energy cost
-----------
``effort_ratio = effort(faults) / effort(no fault)`` with
``effort = int sum_i F_i(t)^2 dt`` over the thrusters [N^2 s] (joint motors left out).

Starts
------
The NLP finds local optima. With ``--method udmp-nlp`` every fault set is solved from
several starts (``starts``, default :data:`NLP_STARTS`) and the table keeps the better: a
converged plan before a failed one, then the lower NLP objective (the same problem from
two starts), else the lower effort; ``start`` says which, ``objective`` its value. A start
is an ``initial_guess`` of the NLP (``"udmp-closed-form"``, its cold default, or
``"ik"``; job ids ``fp-T1-T2.udmp-closed-form``) or ``"nearest"``
(:data:`NEAREST`, ids ``fp-T1-T2.nearest``): the nearest solved plan, the kept plan of
the fault sets with one thruster fewer (a pair's better single, a single's healthy
plan), re-planned from its first instant with this fault set
(:func:`planner.batch.fault_pairs_start.nearest_plan_job`: its trajectory and its thrust
re-allocated to the healthy thrusters as a primal start, on the same grid and to the
same tolerance as the cold plans). :func:`run_fault_pairs` therefore runs the sweep in
three stages, by the number of failed thrusters; a ``nearest`` job whose subsets have no
converged plan is left out. The closed forms are deterministic: one start, plain ids.

:func:`fault_pairs_notes` flags a single fault that costs more than a pair containing
it. Failing one more thruster only shrinks the feasible set, so a pair's optimal
objective can never be below its single's: where it is, the single's solve stopped in a
worse local optimum. Effort is not what the NLP minimises, so a pair may cost less
effort than its single at a higher objective; the note says which it is.
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path
from typing import Any

from models.errors import InvalidRequestError
from planner.batch.fault_pairs_report import (
    format_fault_pairs,
    plot_fault_pairs,
    write_fault_pairs_report,
)
from planner.batch.fault_pairs_start import NEAREST, START_FROM, nearest_plan_job
from planner.batch.fault_pairs_table import (
    FaultPairRow,
    fault_pairs_notes,
    fault_pairs_table,
    fault_sets,
    set_id,
)
from planner.batch.manifest import BatchJob, jobs_from_requests
from planner.batch.results import BatchResult, JobRecord, ResultsFolder, read_summary
from planner.batch.run import run_jobs

__all__ = [
    "NEAREST",
    "NLP_STARTS",
    "FaultPairRow",
    "fault_pairs_jobs",
    "fault_pairs_notes",
    "fault_pairs_table",
    "format_fault_pairs",
    "plot_fault_pairs",
    "run_fault_pairs",
    "write_fault_pairs_report",
]

#: Starts of an NLP sweep: the NLP's cold default and the nearest solved plan.
NLP_STARTS = ("udmp-closed-form", NEAREST)


def fault_pairs_jobs(
    robot: str = "paper-uvms",
    task: Any = "square",
    method: str = "udmp-closed-form",
    fault_time: float = 0.0,
    options: dict | None = None,
    starts: tuple[str, ...] | None = None,
) -> list[BatchJob]:
    """The jobs of the sweep (healthy, every single and every pair of thruster faults),
    each from every start (module docstring).

    Parameters
    ----------
    robot
        Robot preset name or file.
    task
        Task name or spec (request schema).
    method
        Planning method.
    fault_time
        Time the thrusters fail [s], >= 0.
    options
        Planner options for every job.
    starts
        ``initial_guess`` values of the NLP or ``"nearest"``, one job per fault set and
        start (default :data:`NLP_STARTS` for ``udmp-nlp``, none for the closed forms).
        A ``"nearest"`` job has no plan to start from yet (:func:`run_fault_pairs` gives
        it one), and the healthy robot has none.
    """
    return [job for job, _, _ in _sweep(robot, task, method, fault_time, options, starts)]


def _sweep(
    robot: str,
    task: Any,
    method: str,
    fault_time: float,
    options: dict | None,
    starts: tuple[str, ...] | None,
) -> list[tuple[BatchJob, tuple[str, ...], str | None]]:
    """``(job, failed thrusters, start)`` of every job of the sweep."""
    import models

    if not (isinstance(fault_time, int | float) and math.isfinite(fault_time) and fault_time >= 0):
        raise InvalidRequestError(
            f"fault_time: must be a finite time >= 0 s, got {fault_time!r}", field="fault_time"
        )
    rob = models.load_robot(robot)
    names = list(rob.actuator_names[: rob.n_thrusters])
    if starts is None:
        starts = NLP_STARTS if method == "udmp-nlp" else ()
    requests, parts = [], []
    for failed in fault_sets(names):
        for start in starts or (None,):
            if start == NEAREST and not failed:
                continue
            req: dict[str, Any] = {
                "id": set_id(failed) if start is None else f"{set_id(failed)}.{start}",
                "robot": robot,
                "task": task,
                "method": method,
            }
            if failed:
                req["faults"] = [
                    {"actuator": names.index(n), "time": float(fault_time)} for n in failed
                ]
            guess = start not in (None, NEAREST)
            opts = {**(options or {}), **({"initial_guess": start} if guess else {})}
            if opts:
                req["options"] = opts
            requests.append(req)
            parts.append((failed, start))
    jobs = jobs_from_requests(requests, where="fault-pairs")
    return [(job, failed, start) for job, (failed, start) in zip(jobs, parts)]


def run_fault_pairs(
    out_dir: str | os.PathLike,
    *,
    robot: str = "paper-uvms",
    task: Any = "square",
    method: str = "udmp-closed-form",
    fault_time: float = 0.0,
    options: dict | None = None,
    starts: tuple[str, ...] | None = None,
    **run: Any,
) -> BatchResult:
    """Run the sweep into ``out_dir`` in three stages (healthy, singles, pairs), each
    ``"nearest"`` job starting from the kept plan of its subsets (module docstring).

    ``run`` goes to :func:`~planner.batch.run.run_jobs` (``workers``, ``executor``,
    ``dask``, ``resume``, ``max_jobs``, ``progress``, ``stream``); the summaries hold
    every stage's records. Returns the records of the jobs run now.
    """
    out = Path(out_dir)
    sweep = _sweep(robot, task, method, fault_time, options, starts)
    stages: dict[int, list[tuple[BatchJob, tuple[str, ...], str | None]]] = {}
    for item in sweep:
        stages.setdefault(len(item[1]), []).append(item)
    kept = {set_id(failed): [] for _, failed, _ in sweep}  # fault set -> its job ids
    for job, failed, _ in sweep:
        kept[set_id(failed)].append(job)
    records: dict[str, JobRecord] = read_summary(out) if run.get("resume") else {}
    left = run.pop("max_jobs", None)
    ran: list[JobRecord] = []
    skipped: list[str] = []
    wall, backend = 0.0, ""
    for size in sorted(stages):
        todo = [j for j in (_with_start(item, kept, records, out) for item in stages[size]) if j]
        if left is not None and left <= 0:
            break
        result = run_jobs(todo, out, max_jobs=left, job_function=nearest_plan_job, **run)
        records.update(read_summary(out))
        ResultsFolder(out, list(records.values())).close()  # every stage's lines
        ran += result.records
        skipped += result.skipped
        wall, backend = wall + result.wall_time, result.backend
        left = None if left is None else left - len(result.records)
    return BatchResult(out, tuple(ran), tuple(sorted(skipped)), wall, backend)


def _with_start(
    item: tuple[BatchJob, tuple[str, ...], str | None],
    jobs_of: dict[str, list[BatchJob]],
    records: dict[str, JobRecord],
    out: Path,
) -> BatchJob | None:
    """The job (a ``"nearest"`` one with the plan file it starts from: the lowest NLP
    objective among the converged plans of the fault sets with one thruster fewer), or
    None for a ``"nearest"`` job whose subsets have none."""
    job, failed, start = item
    if start != NEAREST:
        return job
    best: tuple[float, Path] | None = None
    for drop in failed:
        subset = tuple(n for n in failed if n != drop)
        for other in jobs_of.get(set_id(subset), []):
            rec = records.get(other.id)
            path = out / f"{other.file_stem}.npz"
            objective = _objective(path) if rec is not None and rec.ok else None
            if objective is not None and (best is None or objective < best[0]):
                best = (objective, path)
    if best is None:
        return None
    return replace(job, request={**job.request, START_FROM: str(best[1])})


def _objective(path: Path) -> float | None:
    """The NLP objective of a plan file (None when unreadable)."""
    import planner

    try:
        value = planner.Plan.load(path).stats.get("objective")
    except Exception:  # a missing or corrupt plan is no start
        return None
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else None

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
several starts (``starts``, default :data:`NLP_STARTS`: the NLP's own kinematic guess
and the closed-form UDMP plan; job ids ``fp-T1-T2.ik``, ``fp-T1-T2.udmp-closed-form``)
and the table keeps the better: a converged plan before a failed one, then the lower NLP
objective (the same problem from two starts), else the lower effort; ``start`` says which,
``objective`` its value. The closed forms are deterministic: one start, plain ids.
(A warm start from the no-fault optimum is not offered: requests carry no plan to start
from.)

:func:`fault_pairs_notes` flags a single fault that costs more than a pair containing
it. Failing one more thruster only shrinks the feasible set, so a pair's optimal
objective can never be below its single's: where it is, the single's solve stopped in a
worse local optimum. Effort is not what the NLP minimises, so a pair may cost less
effort than its single at a higher objective; the note says which it is.
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import InvalidRequestError, PlanFileError
from planner.batch.manifest import BatchJob, jobs_from_requests
from planner.batch.results import read_summary

__all__ = [
    "NLP_STARTS",
    "FaultPairRow",
    "fault_pairs_jobs",
    "fault_pairs_notes",
    "fault_pairs_table",
    "format_fault_pairs",
    "plot_fault_pairs",
    "write_fault_pairs_report",
]

#: Starts of an NLP sweep (the NLP's ``initial_guess`` option).
NLP_STARTS = ("ik", "udmp-closed-form")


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


def _fault_sets(names: list[str]) -> list[tuple[str, ...]]:
    return [(), *[(n,) for n in names], *itertools.combinations(names, 2)]


def _set_id(failed: tuple[str, ...]) -> str:
    return "fp-" + ("-".join(failed) if failed else "none")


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
        ``initial_guess`` values of the NLP, one job per fault set and start (default
        :data:`NLP_STARTS` for ``udmp-nlp``, none for the closed forms).
    """
    import models

    if not (isinstance(fault_time, int | float) and math.isfinite(fault_time) and fault_time >= 0):
        raise InvalidRequestError(
            f"fault_time: must be a finite time >= 0 s, got {fault_time!r}", field="fault_time"
        )
    rob = models.load_robot(robot)
    names = list(rob.actuator_names[: rob.n_thrusters])
    if starts is None:
        starts = NLP_STARTS if method == "udmp-nlp" else ()
    requests = []
    for failed in _fault_sets(names):
        for start in starts or (None,):
            req: dict[str, Any] = {
                "id": _set_id(failed) if start is None else f"{_set_id(failed)}.{start}",
                "robot": robot,
                "task": task,
                "method": method,
            }
            if failed:
                req["faults"] = [
                    {"actuator": names.index(n), "time": float(fault_time)} for n in failed
                ]
            opts = {**(options or {}), **({"initial_guess": start} if start else {})}
            if opts:
                req["options"] = opts
            requests.append(req)
    return jobs_from_requests(requests, where="fault-pairs")


def _candidates(summary: dict, set_id: str) -> list[tuple[str, str]]:
    """``(job id, start)`` of a fault set's jobs in the summary: the plain id (one start)
    or ``set_id.<start>`` for each start."""
    found = [(jid, jid[len(set_id) + 1 :]) for jid in summary if jid.startswith(set_id + ".")]
    return sorted(found) or [(set_id, "")]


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
    for failed in _fault_sets(names):
        set_id = _set_id(failed)
        kept: tuple | None = None
        tried = 0
        for jid, start in _candidates(summary, set_id):
            status, v, err = measure(jid)
            tried += status != "missing"
            if kept is None or (v is not None and (kept[3] is None or _better(v, kept[3]))):
                kept = (set_id, failed, status, v, err, start)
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


def format_fault_pairs(rows: list[FaultPairRow]) -> str:
    """Plain-text table of the sweep."""
    head = (
        f"{'failed':<10} {'status':<8} {'feasible':<8} {'authority':<9} {'as nominal':<10} "
        f"{'peak|F|/lim':>11} {'t over [s]':>10} {'effort ratio':>12}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{'+'.join(r.failed) or 'none':<10} {r.status:<8} {r.feasible!s:<8} "
            f"{r.authority!s:<9} {r.as_nominal!s:<10} {r.thruster_peak_ratio:>11.3g} "
            f"{r.thruster_time_over_limits:>10.3g} {r.effort_ratio:>12.3g}"
        )
    n_pairs = sum(len(r.failed) == 2 for r in rows)
    n_ok = sum(len(r.failed) == 2 and r.feasible for r in rows)
    n_nom = sum(len(r.failed) == 2 and r.as_nominal for r in rows)
    lines.append(
        f"{n_ok} of {n_pairs} thruster pairs feasible; {n_nom} as nominal "
        "(authority kept, no extra peak thrust)"
    )
    if any(r.start for r in rows):
        starts = sorted({r.start for r in rows if r.start})
        lines.append(
            f"each fault set from {len(starts)} starts ({', '.join(starts)}), the better kept"
        )
    lines += [f"note: {n}" for n in fault_pairs_notes(rows)]
    return "\n".join(lines)


def plot_fault_pairs(
    rows: list[FaultPairRow], path: str | os.PathLike, title: str = "thruster fault pairs"
) -> Path:
    """Heat map PNG: colour = effort ratio (log scale), cell text = peak ratio, X = infeasible.

    The diagonal holds the single faults. Needs matplotlib (Agg backend, imported here).

    Raises
    ------
    InvalidRequestError
        matplotlib is not installed (``field="matplotlib"``).
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.colors import LogNorm
    except ImportError as exc:
        raise InvalidRequestError(
            "matplotlib: the fault-pairs heat map needs matplotlib; pip install matplotlib",
            field="matplotlib",
        ) from exc
    names = sorted({n for r in rows for n in r.failed}, key=lambda s: (len(s), s))
    idx = {n: i for i, n in enumerate(names)}
    m = len(names)
    cost = np.full((m, m), np.nan)
    peak = np.full((m, m), np.nan)
    feas = np.zeros((m, m), dtype=bool)
    auth = np.zeros((m, m), dtype=bool)
    for r in rows:
        if not r.failed:
            continue
        i, j = idx[r.failed[0]], idx[r.failed[-1]]
        for a, b in ((i, j), (j, i)):
            cost[a, b] = r.effort_ratio
            peak[a, b] = r.thruster_peak_ratio
            feas[a, b] = r.feasible
            auth[a, b] = r.authority
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    finite = cost[np.isfinite(cost) & (cost > 0)]
    norm = LogNorm(vmin=finite.min(), vmax=finite.max()) if finite.size else None
    im = ax.imshow(np.ma.masked_invalid(cost), cmap="viridis", norm=norm)
    fig.colorbar(im, ax=ax, label="thruster effort / no-fault effort")
    for a in range(m):
        for b in range(m):
            if np.isnan(cost[a, b]):
                ax.text(b, a, "fail", ha="center", va="center", fontsize=7, color="red")
                continue
            label = f"{peak[a, b]:.2g}" if auth[a, b] else "no auth."
            box = {"facecolor": "white", "alpha": 0.6, "pad": 0.5, "lw": 0}
            ax.text(b, a, label, ha="center", va="center", fontsize=6, color="black", bbox=box)
            if not feas[a, b]:
                ax.plot([b - 0.45, b + 0.45], [a - 0.45, a + 0.45], color="red", lw=0.8)
    ax.set_xticks(range(m), names)
    ax.set_yticks(range(m), names)
    ax.set_xlabel("failed thruster")
    ax.set_ylabel("failed thruster")
    n_ok = sum(len(r.failed) == 2 and r.feasible for r in rows)
    ax.set_title(
        f"{title}\n(text: peak |F|/limit, 'no auth.': authority lost; slash: infeasible;"
        f" {n_ok} pairs feasible)",
        fontsize=9,
    )
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def write_fault_pairs_report(
    rows: list[FaultPairRow], out_dir: str | os.PathLike
) -> tuple[Path, Path]:
    """Write ``fault_pairs.csv`` and ``fault_pairs.png`` into ``out_dir``."""
    out = Path(out_dir)
    csv_path = out / "fault_pairs.csv"
    with open(csv_path, "w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh)
        keys = list(asdict(rows[0]))
        w.writerow(keys)
        for r in rows:
            d = asdict(r)
            d["failed"] = "+".join(r.failed)
            w.writerow([d[k] for k in keys])
    png = plot_fault_pairs(rows, out / "fault_pairs.png")
    return csv_path, png

"""Job records and the results folder of a batch: plan files and the summary lines.

* ``<id>.npz``: the plan of each successful job (:meth:`planner.Plan.save`), written to a
  temporary name then renamed, so a crash never leaves a half-written plan;
* ``summary.jsonl`` and ``summary.csv``: one line per finished job (``SUMMARY_COLUMNS``;
  the JSON line also holds the request and every scalar metric), appended and flushed as
  each job finishes, so a crash loses nothing that finished.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from models import json_codec
from models.errors import PlanFileError
from planner.batch.manifest import BatchJob
from planner.plan_result import Plan

__all__ = [
    "METRIC_COLUMNS",
    "SUMMARY_COLUMNS",
    "BatchResult",
    "JobRecord",
    "ResultsFolder",
    "read_summary",
    "valid_results",
]

#: Scalar metrics copied into the CSV summary (the JSON lines hold every scalar metric).
METRIC_COLUMNS = (
    "ee_error_max",
    "ee_error_rms",
    "thrust_peak_ratio_max",
    "time_over_limits",
    "effort_integral",
    "drag_norm_integral",
    "vehicle_peak_acceleration",
)
#: Columns of ``summary.csv``: times in s (``plan_time`` inside the worker, ``wall_time``
#: from submission to result), then :data:`METRIC_COLUMNS`.
SUMMARY_COLUMNS = (
    "id",
    "robot",
    "task",
    "method",
    "faults",
    "status",
    "error_code",
    "error_field",
    "error_message",
    "plan_time",
    "wall_time",
    "worker",
    *METRIC_COLUMNS,
)


@dataclass(frozen=True)
class JobRecord:
    """The summary line of one finished job.

    Attributes
    ----------
    id, robot, task, method, faults
        From the job (``faults`` as ``"actuator@time;..."``).
    status
        ``"ok"`` or ``"failed"``.
    error
        ``{"code", "message", "field"}`` for a failed job, else None. Codes are the
        service's (``invalid_request``, ``unknown_name``, ``infeasible``, ``timed_out``,
        ``solver_failed``, ``internal``) plus ``worker_died``.
    plan_time
        Wall time of the job inside its worker [s] (NaN when the worker died).
    wall_time
        From submission to result, in the parent [s].
    worker
        ``host:pid`` of the worker (empty when it died).
    metrics
        Scalar plan metrics (see :func:`planner.metrics.plan_metrics`).
    request
        The plan request.
    """

    id: str
    robot: str
    task: str
    method: str
    faults: str
    status: str
    error: dict | None
    plan_time: float
    wall_time: float
    worker: str
    metrics: dict = field(default_factory=dict)
    request: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_json(self) -> dict:
        """The summary line's object (:func:`models.json_codec.to_json`: non-finite
        numbers as ``"NaN"``, ``"Infinity"``, ``"-Infinity"``, and so are those of a
        request holding them, which fails alone with the decoder's message)."""
        return json_codec.to_json(
            {
                "id": self.id,
                "robot": self.robot,
                "task": self.task,
                "method": self.method,
                "faults": self.faults,
                "status": self.status,
                "error": self.error,
                "plan_time": self.plan_time,
                "wall_time": self.wall_time,
                "worker": self.worker,
                "metrics": self.metrics,
                "request": self.request,
            }
        )

    @classmethod
    def from_json(cls, obj: dict) -> JobRecord:
        """The record of a summary line (``null`` times and metrics, as summaries of
        earlier versions wrote non-finite ones, read as NaN)."""
        obj = json_codec.from_json(obj)
        return cls(
            id=str(obj["id"]),
            robot=str(obj.get("robot", "")),
            task=str(obj.get("task", "")),
            method=str(obj.get("method", "")),
            faults=str(obj.get("faults", "")),
            status=str(obj["status"]),
            error=obj.get("error"),
            plan_time=_nan_if_none(obj.get("plan_time")),
            wall_time=_nan_if_none(obj.get("wall_time")),
            worker=str(obj.get("worker", "")),
            metrics={k: _nan_if_none(v) for k, v in (obj.get("metrics") or {}).items()},
            request=dict(obj.get("request") or {}),
        )

    def csv_row(self) -> list[str]:
        err = self.error or {}
        row = [
            self.id,
            self.robot,
            self.task,
            self.method,
            self.faults,
            self.status,
            str(err.get("code") or ""),
            str(err.get("field") or ""),
            str(err.get("message") or ""),
            _fmt(self.plan_time),
            _fmt(self.wall_time),
            self.worker,
        ]
        row += [_fmt(self.metrics.get(k, math.nan)) for k in METRIC_COLUMNS]
        return row


@dataclass(frozen=True)
class BatchResult:
    """What a batch run did.

    Attributes
    ----------
    out_dir
        The results folder.
    records
        One :class:`JobRecord` per job run in this call, in completion order.
    skipped
        Ids of jobs skipped by ``resume`` (valid results already there).
    wall_time
        Duration of the run [s], including pool / cluster start-up.
    backend
        ``"local:N"``, ``"dask-local:N"`` or the scheduler address.
    """

    out_dir: Path
    records: tuple[JobRecord, ...]
    skipped: tuple[str, ...]
    wall_time: float
    backend: str

    @property
    def n_ok(self) -> int:
        return sum(r.ok for r in self.records)

    @property
    def n_failed(self) -> int:
        return sum(not r.ok for r in self.records)

    def by_id(self) -> dict[str, JobRecord]:
        return {r.id: r for r in self.records}


def _nan_if_none(v: Any) -> Any:
    return math.nan if v is None else v


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def _scalar_metrics(metrics: dict) -> dict:
    return {
        k: float(v)
        for k, v in metrics.items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    }


class ResultsFolder:
    """Appends summary lines (flushed) and writes plan files atomically."""

    def __init__(self, out_dir: Path, keep: Sequence[JobRecord]) -> None:
        self.out_dir = out_dir
        out_dir.mkdir(parents=True, exist_ok=True)
        self._write_fresh(keep)
        self._jsonl = open(out_dir / "summary.jsonl", "a", encoding="utf-8")
        self._csv_fh = open(out_dir / "summary.csv", "a", encoding="utf-8", newline="")
        self._csv = csv.writer(self._csv_fh)

    def _write_fresh(self, keep: Sequence[JobRecord]) -> None:
        for name, text in (
            (
                "summary.jsonl",
                "".join(json_codec.dumps(r.to_json()) + "\n" for r in keep),
            ),
            ("summary.csv", _csv_text(keep)),
        ):
            tmp = self.out_dir / (name + ".tmp")
            tmp.write_text(text, encoding="utf-8")
            os.replace(tmp, self.out_dir / name)

    def plan_path(self, job: BatchJob) -> Path:
        return self.out_dir / f"{job.file_stem}.npz"

    def add(self, job: BatchJob, outcome: dict, wall_time: float) -> JobRecord:
        plan = outcome.get("plan")
        error = outcome.get("error")
        status = outcome.get("status", "failed")
        metrics: dict = {}
        if status == "ok" and plan is not None:
            metrics = _scalar_metrics(plan.metrics)
            tmp = self.out_dir / f".{job.file_stem}.npz.tmp"
            try:
                plan.save(tmp)
                os.replace(tmp, self.plan_path(job))
            except OSError as exc:
                status = "failed"
                error = {
                    "code": "internal",
                    "message": f"cannot write plan file: {exc}",
                    "field": None,
                }
        record = JobRecord(
            id=job.id,
            robot=job.robot,
            task=job.task_label,
            method=job.method,
            faults=job.faults_label,
            status=status,
            error=error,
            plan_time=float(outcome.get("plan_time", math.nan)),
            wall_time=wall_time,
            worker=str(outcome.get("worker", "")),
            metrics=metrics,
            request=job.request,
        )
        self._jsonl.write(json_codec.dumps(record.to_json()) + "\n")
        self._jsonl.flush()
        self._csv.writerow(record.csv_row())
        self._csv_fh.flush()
        return record

    def close(self) -> None:
        self._jsonl.close()
        self._csv_fh.close()


def _csv_text(records: Sequence[JobRecord]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(SUMMARY_COLUMNS)
    for r in records:
        w.writerow(r.csv_row())
    return buf.getvalue()


def read_summary(out_dir: str | os.PathLike) -> dict[str, JobRecord]:
    """The summary records of a results folder, by id (the last line of an id wins).

    A truncated last line (a crash while writing) is ignored.
    """
    path = Path(out_dir) / "summary.jsonl"
    out: dict[str, JobRecord] = {}
    if not path.exists():
        return out
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            rec = JobRecord.from_json(json.loads(line))
        except (json.JSONDecodeError, KeyError, TypeError):
            continue
        out[rec.id] = rec
    return out


def valid_results(out_dir: Path, jobs: Sequence[BatchJob]) -> list[JobRecord]:
    """Records of ``jobs`` that finished ``ok`` and whose plan file loads."""
    previous = read_summary(out_dir)
    keep = []
    for job in jobs:
        rec = previous.get(job.id)
        if rec is None or not rec.ok:
            continue
        try:
            Plan.load(out_dir / f"{job.file_stem}.npz")
        except PlanFileError:
            continue
        keep.append(rec)
    return keep

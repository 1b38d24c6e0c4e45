"""Batch manifests: TOML (``[[jobs]]`` and/or a ``[sweep]``) or JSON Lines of plan requests.

A job is a ``uvms-planner/plan-request/1`` object (the service's request schema; the
``schema`` key may be left out in a manifest) with a stable id: the ``id`` it is given,
or ``"job-"`` + the first 12 hex digits of the SHA-256 of its canonical JSON (sorted
keys, no ``id``), so the same request always gets the same id and ``--resume`` can
recognise it.

TOML sweep (cartesian product, in the order robots x tasks x methods x fault_sets)::

    [sweep]
    robots = ["paper-uvms"]
    tasks = ["square", {name = "square", params = {period = 20.0}}]
    methods = ["pseudoinverse", "udmp-closed-form"]
    fault_sets = [[], [{actuator = 0, time = 6.0}]]
    # optional, applied to every expanded job:
    # options = {...}, actuator_limits = ..., start_state = {...}, allowed_planning_time = 5.0,
    # environment = {current = [0.0, 0.3, 0.0], ...}
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from pydantic import Field

from models.declared import Declared
from models.errors import InvalidRequestError
from models.json_codec import canonical
from planner.requests.schema_ids import PLAN_REQUEST

__all__ = [
    "BatchJob",
    "Manifest",
    "Sweep",
    "expand_sweep",
    "job_id",
    "jobs_from_requests",
    "load_manifest",
]

_SWEEP_COMMON = (
    "options",
    "actuator_limits",
    "start_state",
    "allowed_planning_time",
    "environment",
)
_FILE_SAFE = re.compile(r"[^A-Za-z0-9_.\-]")


@dataclass(frozen=True)
class BatchJob:
    """One job of a batch.

    Attributes
    ----------
    id
        Stable id; also the plan file's stem (:attr:`file_stem`).
    request
        The plan request (JSON-able dict with ``schema`` and ``id``).
    """

    id: str
    request: dict

    @property
    def file_stem(self) -> str:
        """The plan file's name without ``.npz``: the id itself when it is made of
        ``[A-Za-z0-9_.-]`` only, else the id with every other character replaced by ``_``
        and ``~`` plus 8 hex digits of its SHA-256 appended (``"x/y"`` -> ``x_y~...``): ``~``
        never appears in a plain id, so two ids never share a file."""
        if _FILE_SAFE.search(self.id) is None:
            return self.id
        digest = hashlib.sha256(self.id.encode("utf-8")).hexdigest()[:8]
        return f"{_FILE_SAFE.sub('_', self.id)[:96]}~{digest}"

    @property
    def robot(self) -> str:
        return str(self.request.get("robot", ""))

    @property
    def method(self) -> str:
        return str(self.request.get("method", "udmp-closed-form"))

    @property
    def task_label(self) -> str:
        """The task's name, or ``waypoints`` / ``samples``."""
        task = self.request.get("task")
        if isinstance(task, str):
            return task
        if isinstance(task, Mapping):
            if "name" in task:
                return str(task["name"])
            for kind in ("waypoints", "samples"):
                if kind in task:
                    return kind
        return "?"

    @property
    def faults_label(self) -> str:
        """Faults as ``"0@6;4@6"`` (actuator@time [s]), empty for none."""
        out = []
        for f in self.request.get("faults") or ():
            if isinstance(f, Mapping):
                out.append(f"{f.get('actuator')}@{f.get('time')}")
            else:
                out.append(str(f))
        return ";".join(out)


def job_id(request: Mapping) -> str:
    """The request's ``id`` if given, else ``"job-" + sha256(canonical JSON)[:12]``."""
    given = request.get("id")
    if given is not None:
        if not isinstance(given, str) or not given.strip():
            raise InvalidRequestError(f"id: must be a non-empty string, got {given!r}", field="id")
        return given
    body = {k: v for k, v in request.items() if k not in ("id", "schema")}
    return "job-" + hashlib.sha256(canonical(body).encode("utf-8")).hexdigest()[:12]


def jobs_from_requests(requests: Iterable[Mapping], where: str = "jobs") -> list[BatchJob]:
    """Turn plan requests into jobs (fills ``schema`` and ``id``; ids must be unique).

    The requests are *not* validated here: each is decoded by the worker with the
    service's decoder, so a bad request becomes one failed job, not a failed batch.
    """
    jobs: list[BatchJob] = []
    seen: dict[str, int] = {}
    files: dict[str, int] = {}
    for i, req in enumerate(requests):
        if not isinstance(req, Mapping):
            raise InvalidRequestError(
                f"{where}[{i}]: a job must be a table / JSON object, got {type(req).__name__}",
                field=f"{where}[{i}]",
            )
        body = dict(req)
        body.setdefault("schema", PLAN_REQUEST)
        jid = job_id(body)
        if jid in seen:
            raise InvalidRequestError(
                f"{where}[{i}].id: {jid!r} repeats {where}[{seen[jid]}] (ids must be unique; "
                "two identical requests without an id get the same id)",
                field=f"{where}[{i}].id",
            )
        seen[jid] = i
        body["id"] = jid
        job = BatchJob(id=jid, request=body)
        other = files.setdefault(job.file_stem.casefold(), i)
        if other != i:
            raise InvalidRequestError(
                f"{where}[{i}].id: {jid!r} and {where}[{other}].id {jobs[other].id!r} differ only "
                "in letter case: their plan files would be one file on a case-insensitive "
                "file system",
                field=f"{where}[{i}].id",
            )
        jobs.append(job)
    return jobs


#: A list of request pieces, at least one (each checked when its job runs).
Choices = Annotated[list[Any], Field(min_length=1)]


class Sweep(Declared):
    """A ``[sweep]`` table: the cartesian product robots x tasks x methods x fault_sets,
    with the other fields applied to every job (each job's request is validated when it
    runs, so one bad combination is one failed job)."""

    where: ClassVar[str] = "sweep"

    robots: Choices
    tasks: Choices
    methods: Choices = Field(default_factory=lambda: ["udmp-closed-form"])
    fault_sets: Annotated[list[list[Any]], Field(min_length=1)] = Field(
        default_factory=lambda: [[]]
    )
    options: Any = None
    actuator_limits: Any = None
    start_state: Any = None
    allowed_planning_time: Any = None
    environment: Any = None

    def requests(self) -> list[dict[str, Any]]:
        """The plan requests of the sweep, in product order."""
        common = self.model_dump(include=set(_SWEEP_COMMON), exclude_none=True)
        out = []
        for robot, task, method, faults in itertools.product(
            self.robots, self.tasks, self.methods, self.fault_sets
        ):
            req: dict[str, Any] = {
                "schema": PLAN_REQUEST,
                "robot": robot,
                "task": task,
                "method": method,
            }
            if faults:
                req["faults"] = faults
            req.update(common)
            out.append(req)
        return out


class Manifest(Declared):
    """A TOML manifest: ``[[jobs]]`` (plan requests) and/or a ``[sweep]``."""

    root: ClassVar[str] = "the manifest"

    jobs: list[Any] = Field(default_factory=list)
    sweep: Sweep = None


def expand_sweep(sweep: Mapping) -> list[dict]:
    """The plan requests of a ``[sweep]`` table (cartesian product, see module doc).

    Raises
    ------
    InvalidRequestError
        An unknown key, an empty or missing list (``field="sweep.<key>"``).
    """
    return Sweep.parse(sweep).requests()


def load_manifest(path: str | os.PathLike) -> list[BatchJob]:
    """Read a manifest: ``.toml`` (``[[jobs]]`` then ``[sweep]``) or ``.jsonl`` / ``.ndjson``.

    Raises
    ------
    InvalidRequestError
        The file is missing, unreadable, not TOML / JSON, has unknown top-level keys, no
        jobs, or repeated ids. Individual requests are validated when they run.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidRequestError(f"manifest: cannot read {p} ({exc})", field="manifest") from None
    if p.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except (tomllib.TOMLDecodeError, RecursionError) as exc:
            reason = exc if isinstance(exc, tomllib.TOMLDecodeError) else "nested too deeply"
            raise InvalidRequestError(
                f"manifest: {p} is not valid TOML ({reason})", field="manifest"
            ) from None
        manifest = Manifest.parse(data)
        requests = list(manifest.jobs)
        if manifest.sweep is not None:
            requests += manifest.sweep.requests()
    elif p.suffix.lower() in (".jsonl", ".ndjson", ".json"):
        requests = []
        for lineno, line in enumerate(text.splitlines(), 1):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            try:
                requests.append(json.loads(line))
            except (json.JSONDecodeError, RecursionError) as exc:
                reason = exc.msg if isinstance(exc, json.JSONDecodeError) else "nested too deeply"
                raise InvalidRequestError(
                    f"manifest: {p} line {lineno} is not JSON ({reason})",
                    field=f"line {lineno}",
                ) from None
    else:
        raise InvalidRequestError(
            f"manifest: {p} must end in .toml or .jsonl (got {p.suffix!r})", field="manifest"
        )
    if not requests:
        raise InvalidRequestError(f"manifest: {p} holds no jobs", field="manifest")
    return jobs_from_requests(requests)

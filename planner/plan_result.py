"""The ``Plan`` result: joint references, feedforward actuator forces, diagnostics.

A plan file is a numpy ``.npz`` archive with the arrays ``t, q, w, w_dot, F, ee, ee_ref``
(and ``ee_raw`` if present) plus one UTF-8 JSON string ``meta`` holding the format
version, the robot, method, options, faults, stats and metrics. Nothing is pickled:
files are read by :func:`planner.plan_file.read_plan_file`, which checks every member.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from models import json_codec
from models._arrays import readonly as _ro
from models.errors import PlanFileError
from planner.plan_file import ARRAYS as _ARRAYS
from planner.plan_file import PLAN_FORMAT, read_plan_file
from planner.tasks.spectrum import describe_grid

__all__ = ["PLAN_FORMAT", "Plan", "describe_violation"]


@dataclass(frozen=True)
class Plan:
    """A planned motion on the grid ``t`` (N+1 nodes).

    Attributes
    ----------
    t : (N+1,) [s]
    q, w, w_dot : (N+1, 6+n)
        Generalised coordinates, quasi-velocities and their time derivatives.
    F : (N, p)
        Feedforward actuator forces on the intervals ``[t_k, t_k+1)`` [N, N m].
    ee, ee_ref : (N+1, 3)
        Achieved (forward kinematics of ``q``) and demanded end-effector NED positions [m].
    method : str
    robot_name : str
    options : dict
        The options the planner ran with (JSON-able).
    faults : tuple of (actuator index, time [s])
    stats : dict
        Solver diagnostics (status, iterations, times, residuals).
    metrics : dict
        Figures of merit (see :func:`planner.metrics.plan_metrics`).
    ee_raw : (N+1, 3) or None
        The raw (unsmoothed) task path, for plots and error reports.
    task_name : str
    environment : dict
        The environment the plan was made for (seabed, obstacles, clearance; the form of
        :class:`planner.requests.Environment`), empty if none was given.
    task_spec : dict
        The task's JSON spec (``planner.load_task(task_spec)`` rebuilds it), empty when
        unknown (plans from files of earlier versions).
    task_origin : (3,) or None
        The NED position [m] the task's offsets are placed at (``ee_ref[0]`` for a plan
        from the task's start; a re-plan starting at ``t[0] > 0`` keeps its plan's).
        :func:`planner.replan` needs both.
    """

    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    F: np.ndarray
    ee: np.ndarray
    ee_ref: np.ndarray
    method: str
    robot_name: str
    options: dict = field(default_factory=dict)
    faults: tuple = ()
    stats: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    ee_raw: np.ndarray | None = None
    task_name: str = ""
    environment: dict = field(default_factory=dict)
    task_spec: dict = field(default_factory=dict)
    task_origin: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in (*_ARRAYS, "ee_raw", "task_origin"):
            val = getattr(self, name)
            if val is not None:
                object.__setattr__(self, name, _ro(val))
        n = self.t.shape[0]
        for name in ("q", "w", "w_dot", "ee", "ee_ref"):
            if getattr(self, name).shape[0] != n:
                raise PlanFileError(
                    f"plan.{name}: has {getattr(self, name).shape[0]} rows, t has {n}",
                    field=name,
                )
        if self.F.shape[0] != n - 1:
            raise PlanFileError(
                f"plan.F: must have N = {n - 1} rows, got {self.F.shape[0]}", field="F"
            )

    # -- sizes -----------------------------------------------------------------------
    @property
    def n_intervals(self) -> int:
        return self.t.shape[0] - 1

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    # -- persistence -----------------------------------------------------------------
    def meta(self) -> dict[str, Any]:
        return {
            "format": PLAN_FORMAT,
            "method": self.method,
            "robot": self.robot_name,
            "task": self.task_name,
            "options": self.options,
            "faults": [list(f) for f in self.faults],
            "stats": self.stats,
            "metrics": self.metrics,
            "environment": self.environment,
            "task_spec": self.task_spec,
            "task_origin": None if self.task_origin is None else self.task_origin.tolist(),
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write the plan as ``.npz`` (arrays) with JSON metadata; no pickle."""
        arrays = {name: getattr(self, name) for name in _ARRAYS}
        if self.ee_raw is not None:
            arrays["ee_raw"] = self.ee_raw
        meta = json_codec.dumps(self.meta())
        with open(path, "wb") as fh:
            np.savez_compressed(fh, meta=np.array(meta), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Plan:
        """Read a plan file written by :meth:`save` (checked: :mod:`planner.plan_file`).

        Raises
        ------
        PlanFileError
            The file is missing, corrupt, inconsistent or of another format version (the
            message names the file, ``field`` the member or metadata field).
        """
        arrays, meta = read_plan_file(path)
        return cls(
            **{k: arrays[k] for k in _ARRAYS},
            ee_raw=arrays.get("ee_raw"),
            method=meta.get("method", ""),
            robot_name=meta.get("robot", ""),
            task_name=meta.get("task", ""),
            options=json_codec.from_json(meta.get("options", {})),
            faults=tuple(tuple(f) for f in meta.get("faults", [])),
            stats=json_codec.from_json(meta.get("stats", {})),
            metrics=json_codec.from_json(meta.get("metrics", {})),
            environment=meta.get("environment") or {},
            task_spec=meta.get("task_spec") or {},
            task_origin=meta.get("task_origin"),
        )

    def summary_rows(self) -> list[tuple[str, str]]:
        """Rows of a short human-readable summary (used by the CLI)."""
        m = self.metrics
        rows = [
            ("method", self.method),
            ("robot / task", f"{self.robot_name} / {self.task_name}"),
            ("horizon", f"{self.duration:.2f} s, {self.n_intervals} intervals"),
            ("status", str(self.stats.get("status", "?"))),
            ("plan time", f"{self.stats.get('solve_time', float('nan')):.3f} s"),
        ]
        if self.metrics.get("min_clearance") is not None:
            rows.append(
                (
                    "closest approach",
                    f"{m['min_clearance']:.4g} m beyond the clearance ({m.get('closest_pair')})",
                )
            )
        for key, label, unit in (
            ("ee_error_max", "task error max", "m"),
            ("ee_error_rms", "task error RMS", "m"),
            ("ee_error_between_max", "task error between nodes", "m"),
            ("thrust_peak_ratio_max", "peak |F| / limit (worst)", ""),
            ("yaw_range", "yaw range", "rad"),
            ("time_over_limits", "time over limits (any)", "s"),
            ("effort_integral", "integral of |F|^2", "N^2 s"),
            ("drag_norm_integral", "integral of |D w|", "N s"),
            ("vehicle_peak_acceleration", "vehicle peak accel.", "m/s^2"),
        ):
            if key in m:
                rows.append((label, f"{m[key]:.4g} {unit}".strip()))
        over = m.get("actuators_over_limits")
        if over:
            rows.append(("over limits", ", ".join(over)))
        if self.stats.get("grid"):
            rows.append(("grid", describe_grid(self.stats["grid"])))
        for v in self.stats.get("violations") or ():
            rows.append(("VIOLATION", describe_violation(v)))
        return rows


def describe_violation(v: dict[str, Any]) -> str:
    """One line for an entry of ``stats["violations"]``."""
    kind = v.get("kind")
    if kind == "thrust":
        return (
            f"{v['actuator']} needs {v['peak_ratio']:.3g} x its limit at t = {v['time']:.2f} s "
            f"({v['time_over']:.2f} s over)"
        )
    if kind == "task":
        if v.get("at_end"):  # the window covers the plan: only its end is judged
            return (
                f"task: the plan ends {v['error']:.3g} m from the task at t = {v['time']:.2f} s "
                f"(tolerance {v['tolerance']:.3g} m; catching up from the start takes "
                f"{v['window']:.3g} s, longer than the plan)"
            )
        line = (
            f"task: the end-effector is {v['error']:.3g} m from the task at t = {v['time']:.2f} s "
            f"(tolerance {v['tolerance']:.3g} m; off it for {v['time_over']:.2f} s"
        )
        if v["window"] > 0.0:
            line += f", judged from t = {v['checked_from']:.2f} s"
        return line + ")"
    if kind == "surface":
        return (
            f"{v['body']} {v['height']:.3g} m above the surface at t = {v['time']:.2f} s "
            f"(out of the water from {v['from']:.2f} to {v['until']:.2f} s)"
        )
    if kind == "joint_limit":
        return f"{v['joint']} {v['excess']:.3g} rad past its limit at t = {v['time']:.2f} s"
    if kind == "collision":
        line = (
            f"collision {v['pair']}: {-v['clearance']:.3g} m inside the {v['required']:.3g} m "
            f"clearance at t = {v['time']:.2f} s"
        )
        if "from" in v and v["until"] > v["from"]:
            line += f" (inside from {v['from']:.2f} to {v['until']:.2f} s)"
        if v.get("between_nodes"):
            line += ", between nodes (the nodes are clear)"
        return line
    return str(v)

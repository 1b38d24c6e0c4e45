"""Running a comparison: plan with every method of a scenario, fly each plan in closed loop,
check the claims, write the report.

The report folder gets ``report.txt`` (the printed table and the claims), ``report.json``
(the same table, the claims, every metric), ``metrics.csv`` (the table), the PNGs of
:mod:`planner.plots` and ``postures.png`` (:func:`planner.drawing.posture_strip`: the
robot at 6 instants of every method's plan, one row per method, bodies in contact in
magenta). A method that fails (planning or simulation) is a row with status
``failed`` (or ``sim-failed``) and its error message, not a crash.

Every row carries the three end-effector errors of :mod:`planner.comparison.tracking`
(against its own plan, the geometric path, the task reference). A method row may
override the scenario's faults, actuator limits, controller and gains; the closed loops
are built once per distinct (limits, controller).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from models.dynamics import Dynamics
from models.robot import Robot
from planner.api import plan as plan_task
from planner.comparison.report import (
    check_claims,
    method_table,
    report_document,
    report_text,
    write_report_files,
)
from planner.comparison.scenarios import Scenario, load_scenario, method_spec
from planner.comparison.tracking import plan_errors, rollout_errors
from planner.comparison.unforeseen import planning_faults, policy
from planner.drawing import posture_strip
from planner.plan_result import Plan
from planner.plots import plot_all, series_from
from planner.simulation import ClosedLoop, Rollout
from planner.tasks import Task, load_task

__all__ = ["POSTURES", "Comparison", "run_comparison"]

#: File name of the posture strip in a report folder.
POSTURES = "postures.png"
#: Simulation keys of a scenario passed on to the run: the true current (planner.simulate).
_CURRENT_KEYS = ("current", "current_error", "current_disturbance")


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`run_comparison`.

    ``rows``: per method label ``{"method", "status", "error", "plan_metrics",
    "plan_stats", "sim_metrics"}``; ``table``: ``{"columns", "rows"}`` exactly as printed
    (values rounded to 4 significant digits, ``None`` where not available);
    ``claims``: ``[{"text", "holds" (True/False/None), "detail"}]``; ``files``: written.
    """

    scenario: Scenario
    rows: dict
    table: dict
    claims: tuple
    text: str
    files: tuple = ()
    plans: dict = field(default_factory=dict, repr=False, compare=False)
    rollouts: dict = field(default_factory=dict, repr=False, compare=False)


class _MethodRun(NamedTuple):
    """One method's report row, and its plan and rollout where they were made."""

    row: dict
    plan: Plan | None
    rollout: Rollout | None


def run_comparison(
    scenario: Scenario | str | os.PathLike,
    *,
    methods: list[str] | None = None,
    out_dir: str | os.PathLike | None = None,
    simulate: bool = True,
    plots: bool = True,
) -> Comparison:
    """Plan with every method of the scenario, simulate each, check the claims, and write
    the report into ``out_dir`` (if given).

    Parameters
    ----------
    scenario
        A :class:`Scenario`, a scenario name or a path to a scenario file.
    methods
        Method labels or method names to keep (default: all of the scenario's); a name
        not in the scenario is added with default options.
    simulate
        ``False``: plans only (the table's closed-loop columns are empty, plots from the
        plans).
    plots
        Write the PNGs (needs matplotlib).
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    robot = scn.load_robot()
    faults = robot.normalize_faults(scn.faults)
    loops = _Loops(scn) if simulate else None
    rows: dict[str, dict] = {}
    plans: dict[str, Plan] = {}
    rollouts: dict[str, Rollout] = {}
    for spec in _method_specs(scn, methods):
        label = spec["label"]
        run = _run_method(spec, scn, robot, loops)
        rows[label] = run.row
        if run.plan is not None:
            plans[label] = run.plan
        if run.rollout is not None:
            rollouts[label] = run.rollout

    table = method_table(rows)
    claims = check_claims(scn, rows, plans, rollouts)
    text = report_text(scn, table, claims, rows)
    files: list[str] = []
    if out_dir is not None:
        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        doc = report_document(scn, faults, table, claims, rows)
        files = write_report_files(d, text, doc, table)
        if plots and plans:
            series = [series_from(k, plans[k], rollouts.get(k)) for k in plans]
            files += plot_all(
                series,
                d,
                dof_names=robot.dof_names,
                actuator_names=robot.actuator_names,
                limits=robot.actuator_limits,
                faults=list(faults),
                title=scn.name,
            )
            strip = d / POSTURES
            posture_strip(robot, plans, strip, title=f"{scn.name}: postures over each plan")
            files.append(str(strip))
    return Comparison(scn, rows, table, tuple(claims), text, tuple(files), plans, rollouts)


def _method_specs(scn: Scenario, methods: list[str] | None) -> list[dict]:
    """The scenario's method specs, or those named in ``methods`` (label or method name;
    an unknown name gets default options)."""
    specs = list(scn.methods)
    if not methods:
        return specs
    keep = []
    for m in methods:
        found = [s for s in specs if m in (s["label"], s["method"])]
        keep += found or [method_spec(m)]
    return keep


class _Loops:
    """The scenario's closed loops, one per (actuator limits, controller), built on use."""

    def __init__(self, scn: Scenario) -> None:
        self._scn = scn
        self._built: dict[tuple, ClosedLoop] = {}

    def get(self, robot: Robot, controller: str) -> ClosedLoop:
        key = (np.asarray(robot.actuator_limits).tobytes(), controller)
        if key not in self._built:
            sim = self._scn.simulation
            self._built[key] = ClosedLoop(
                robot,
                model_error=self._scn.model_error,
                seed=self._scn.seed,
                thrusters=self._scn.thrusters,
                dt=sim.get("dt", 0.002),
                control_dt=sim.get("control_dt", 0.01),
                allocation_backend=sim.get("allocation_backend", "osqp"),
                controller=controller,
            )
        return self._built[key]


def _anchored_task(scn: Scenario, plan: Plan) -> Task:
    """The scenario's task placed where the plan placed it (``plan.task_origin``)."""
    return load_task(scn.task).anchored(plan.task_origin)


def _run_method(spec: dict, scn: Scenario, robot: Robot, loops: _Loops | None) -> _MethodRun:
    """Plan one method (and fly it if ``loops``); a failure is the row's status.

    The row's own ``faults``, ``actuator_limits``, ``controller`` and ``gains`` replace the
    scenario's where given.
    """
    row: dict[str, Any] = {
        "method": spec["method"],
        "options": spec["options"],
        "status": "ok",
        "error": None,
    }
    overrides = {k: spec.get(k) for k in ("faults", "actuator_limits", "controller", "gains")}
    row["overrides"] = {k: v for k, v in overrides.items() if v is not None}
    sim_opts = scn.simulation
    controller = spec.get("controller") or sim_opts.get("controller", "computed-torque")
    t0 = time.perf_counter()
    try:
        if spec.get("actuator_limits"):
            robot = robot.with_actuator_limits(spec["actuator_limits"])
        fault_list = scn.faults if spec.get("faults") is None else spec["faults"]
        faults = robot.normalize_faults(fault_list)
        pl = plan_task(
            robot,
            scn.task,
            method=spec["method"],
            faults=planning_faults(spec, faults),
            options=spec["options"] or None,
            start_state=scn.start_state,
            dynamics=None,
            environment=spec.get("environment", scn.environment),
        )
    except Exception as e:
        row.update(status="failed", error=f"plan: {type(e).__name__}: {e}")
        return _MethodRun(row, None, None)
    row["plan_time"] = time.perf_counter() - t0
    task = _anchored_task(scn, pl)
    row["plan_metrics"] = {**pl.metrics, **plan_errors(task, pl.ee)}
    row["plan_stats"] = dict(pl.stats)
    row["plan_stats"].setdefault("solve_time", row["plan_time"])
    row["status"] = pl.stats.get("status", "ok")  # "violations": thrust, limits, collisions
    if loops is None:
        return _MethodRun(row, pl, None)
    try:
        loop = loops.get(robot, controller)
        ro = loop.run(
            pl,
            faults=faults,
            noise=scn.noise,
            gains=spec.get("gains") or sim_opts.get("gains"),
            duration=sim_opts.get("duration"),
            replanning=policy(spec),
            **{k: sim_opts[k] for k in _CURRENT_KEYS if k in sim_opts},
        )
    except Exception as e:
        row.update(status="sim-failed", error=f"simulate: {type(e).__name__}: {e}")
        return _MethodRun(row, pl, None)
    row["sim_metrics"] = {**ro.metrics, **_flight_errors(loop.nominal, task, ro)}
    if ro.metrics.get("diverged"):
        row["status"] = "diverged"
    return _MethodRun(row, pl, ro)


def _flight_errors(dyn: Dynamics, task: Task, ro: Rollout) -> dict[str, float]:
    """:func:`~planner.comparison.tracking.rollout_errors` of a flight (NaN if diverged)."""
    if not np.all(np.isfinite(ro.ee)):
        return {}
    return rollout_errors(dyn, task, ro.t, ro.q_ref, ro.ee)

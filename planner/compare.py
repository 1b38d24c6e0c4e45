"""Several methods on one robot / task / fault scenario, side by side (``uvms-plan compare``).

A *scenario* is a TOML file (named ones in ``planner/scenarios/``; copy one and edit it)::

    name = "square-unified"
    description = "..."
    robot = "paper-uvms"                 # preset name or robot file path
    thrusters = "healey"                 # healey | first-order | ideal
    noise = "paper"                      # or a table: position = [mean, std], ...
    model_error = 0.1
    seed = 0
    faults = [{actuator = "T1", time = 6.0}, {actuator = "T5", time = 6.0}]
    [task]                               # as planner.load_task's spec dict
    name = "square"
    params = {ramp = true}
    [actuator_limits]                    # optional overrides, name = [min, max]
    T1 = [-400.0, 400.0]
    [simulation]                         # optional: dt, control_dt, duration
    dt = 0.002
    [[methods]]
    method = "pseudoinverse"
    [[methods]]
    method = "udmp-closed-form"
    label = "udmp (case I)"
    options = {case = 1}
    [[claims]]                           # the paper's qualitative claims, checked in the run
    text = "UDMP uses less electrical energy than the pseudoinverse"
    metric = "energy"                    # a rollout metric, or "plan.<metric>"
    method = "udmp-closed-form"          # a method label
    less_than = "pseudoinverse"          # another label ... or: at_most = <number>

The report folder gets ``report.txt`` (the printed table and the claims), ``report.json``
(the same table, the claims, every metric), ``metrics.csv`` (the table) and the PNGs of
:mod:`planner.plots`. A method that fails (planning or simulation) is a row with status
``failed`` and its error message, not a crash.
"""

from __future__ import annotations

import csv
import importlib.resources
import json
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from models.errors import InvalidRequestError, UnknownNameError
from models.robot import Robot, load_robot

__all__ = [
    "TABLE_COLUMNS",
    "Comparison",
    "Scenario",
    "format_table",
    "jsonable",
    "list_scenarios",
    "load_scenario",
    "run_comparison",
]

#: (column, metric key, source) of the printed table; source "plan" or "sim".
TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("plan_time_s", "solve_time", "stats"),
    ("plan_peak/limit", "thrust_peak_ratio_max", "plan"),
    ("ee_rms_m", "ee_error_rms", "sim"),
    ("ee_max_m", "ee_error_max", "sim"),
    ("energy_J", "energy", "sim"),
    ("drag_int_Ns", "drag_norm_integral", "sim"),
    ("peak/limit", "thrust_peak_ratio_max", "sim"),
    ("t_sat_s", "time_at_saturation_total", "sim"),
    ("veh_acc_max", "vehicle_peak_acceleration", "sim"),
    ("veh_speed_max", "vehicle_peak_speed", "sim"),
    ("wall/sim", "wall_time_ratio", "sim"),
)

_SCENARIO_KEYS = {
    "name",
    "description",
    "robot",
    "task",
    "faults",
    "actuator_limits",
    "noise",
    "model_error",
    "seed",
    "thrusters",
    "simulation",
    "methods",
    "claims",
    "reference",
}
_SIM_KEYS = {"dt", "control_dt", "duration", "allocation_backend", "gains"}
_METHOD_KEYS = {"method", "label", "options"}
_CLAIM_KEYS = {"text", "metric", "method", "less_than", "at_most", "at_least"}


def _sig(x: Any) -> Any:
    """Round to the 4 significant digits the table prints (None/str unchanged)."""
    if isinstance(x, float | int | np.floating) and not isinstance(x, bool):
        x = float(x)
        if not math.isfinite(x):
            return None
        return float(f"{x:.4g}")
    return x


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file (see the module docstring for the format)."""

    name: str
    description: str
    robot: str
    task: Any
    methods: tuple[dict, ...]
    faults: tuple = ()
    actuator_limits: dict | None = None
    noise: Any = None
    model_error: float = 0.0
    seed: int = 0
    thrusters: str = "healey"
    simulation: dict = field(default_factory=dict)
    claims: tuple[dict, ...] = ()
    reference: str = ""
    source: str = ""

    def load_robot(self) -> Robot:
        """The robot with the scenario's actuator-limit overrides."""
        robot = load_robot(self.robot)
        if self.actuator_limits:
            robot = robot.with_actuator_limits(self.actuator_limits)
        return robot


def _scenario_dir() -> Path:
    return Path(str(importlib.resources.files("planner") / "scenarios"))


def list_scenarios() -> dict[str, str]:
    """Named scenarios -> one-line description."""
    out = {}
    for p in sorted(_scenario_dir().glob("*.toml")):
        with open(p, "rb") as fh:
            out[p.stem] = tomllib.load(fh).get("description", "").strip().splitlines()[0:1]
        out[p.stem] = out[p.stem][0] if out[p.stem] else ""
    return out


def _check_keys(d: Mapping, allowed: set, where: str) -> None:
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise InvalidRequestError(
            f"{where}.{unknown[0]}: unknown key; allowed: {sorted(allowed)}",
            field=f"{where}.{unknown[0]}",
        )


def load_scenario(name_or_path: str | os.PathLike | Mapping) -> Scenario:
    """A scenario by name (see :func:`list_scenarios`), from a TOML path, or from a dict.

    Raises
    ------
    UnknownNameError
        Unknown name (the message lists the named scenarios).
    InvalidRequestError
        Unknown keys, missing ``robot``/``task``/``methods``, bad values.
    """
    source = "<dict>"
    if isinstance(name_or_path, Mapping):
        data = dict(name_or_path)
    else:
        s = os.fspath(name_or_path)
        path = Path(s)
        if not (path.suffix == ".toml" or path.exists()):
            path = _scenario_dir() / f"{s}.toml"
            if not path.exists():
                raise UnknownNameError(
                    f"scenario: unknown scenario {s!r}; available: {sorted(list_scenarios())} "
                    "or a path to a .toml file",
                    field="scenario",
                )
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except FileNotFoundError:
            raise InvalidRequestError(f"scenario: no file {s!r}", field="scenario") from None
        except tomllib.TOMLDecodeError as e:
            raise InvalidRequestError(f"scenario: {s}: invalid TOML: {e}", field="scenario") from e
        source = str(path)
        data.setdefault("name", path.stem)
    _check_keys(data, _SCENARIO_KEYS, "scenario")
    for key in ("robot", "task", "methods"):
        if key not in data:
            raise InvalidRequestError(f"scenario.{key}: is required", field=f"scenario.{key}")
    methods = []
    for i, m in enumerate(data["methods"]):
        if not isinstance(m, Mapping) or "method" not in m:
            raise InvalidRequestError(
                f"scenario.methods[{i}]: must be a table with 'method'",
                field=f"scenario.methods[{i}]",
            )
        _check_keys(m, _METHOD_KEYS, f"scenario.methods[{i}]")
        methods.append(
            {
                "method": m["method"],
                "label": m.get("label", m["method"]),
                "options": dict(m.get("options", {})),
            }
        )
    labels = [m["label"] for m in methods]
    if len(set(labels)) != len(labels):
        raise InvalidRequestError(
            f"scenario.methods: labels must be unique, got {labels}", field="scenario.methods"
        )
    sim = dict(data.get("simulation", {}))
    _check_keys(sim, _SIM_KEYS, "scenario.simulation")
    claims = []
    for i, c in enumerate(data.get("claims", [])):
        _check_keys(c, _CLAIM_KEYS, f"scenario.claims[{i}]")
        if not {"text", "metric", "method"} <= set(c) or not (
            {"less_than", "at_most", "at_least"} & set(c)
        ):
            raise InvalidRequestError(
                f"scenario.claims[{i}]: needs text, metric, method and one of less_than, "
                "at_most, at_least",
                field=f"scenario.claims[{i}]",
            )
        claims.append(dict(c))
    me = data.get("model_error", 0.0)
    if not isinstance(me, int | float) or not 0 <= me <= 0.9:
        raise InvalidRequestError(
            f"scenario.model_error: must be in [0, 0.9], got {me!r}", field="scenario.model_error"
        )
    noise = data.get("noise")
    if isinstance(noise, Mapping):
        noise = {k: tuple(v) for k, v in noise.items()}
    return Scenario(
        name=str(data["name"]),
        description=str(data.get("description", "")).strip(),
        robot=str(data["robot"]),
        task=data["task"],
        methods=tuple(methods),
        faults=tuple(
            (f["actuator"], float(f["time"])) if isinstance(f, Mapping) else tuple(f)
            for f in data.get("faults", [])
        ),
        actuator_limits=dict(data["actuator_limits"]) if data.get("actuator_limits") else None,
        noise=noise,
        model_error=float(me),
        seed=int(data.get("seed", 0)),
        thrusters=str(data.get("thrusters", "healey")),
        simulation=sim,
        claims=tuple(claims),
        reference=str(data.get("reference", "")),
        source=source,
    )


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


def _row_values(row: dict) -> list[Any]:
    vals = []
    for _, key, src in TABLE_COLUMNS:
        d = {
            "plan": row.get("plan_metrics"),
            "sim": row.get("sim_metrics"),
            "stats": row.get("plan_stats"),
        }[src] or {}
        vals.append(_sig(d.get(key)))
    return vals


def format_table(table: dict) -> str:
    """Plain-text table: one row per method, columns as :data:`TABLE_COLUMNS`."""
    head = ["method", "status", *table["columns"]]
    body = []
    for r in table["rows"]:
        cells = [r["method"], r["status"]]
        cells += ["-" if v is None else f"{v:.4g}" for v in r["values"]]
        body.append(cells)
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body)]
    lines = [
        "  ".join(
            str(c).rjust(w) if i > 1 else str(c).ljust(w)
            for i, (c, w) in enumerate(zip(cells, widths))
        )
        for cells in [head, *body]
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def parse_table(text: str) -> dict:
    """Inverse of :func:`format_table` (used by the tests: JSON == printed table)."""
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    head = lines[0].split()
    rows = []
    for ln in lines[2:]:
        cells = ln.split()
        n = len(head) - 2
        label_parts = cells[: len(cells) - n - 1]
        rows.append(
            {
                "method": " ".join(label_parts),
                "status": cells[len(label_parts)],
                "values": [None if c == "-" else float(c) for c in cells[-n:]],
            }
        )
    return {"columns": head[2:], "rows": rows}


def _metric(row: dict, metric: str) -> Any:
    if metric.startswith("plan."):
        return (row.get("plan_metrics") or {}).get(metric[5:])
    return (row.get("sim_metrics") or {}).get(metric)


def _check_claims(scn: Scenario, rows: dict) -> list[dict]:
    out = []
    for c in scn.claims:
        row = rows.get(c["method"])
        v = _metric(row, c["metric"]) if row else None
        holds, detail = None, ""
        if row is None:
            detail = f"method {c['method']!r} not in this run"
        elif not isinstance(v, int | float):
            detail = f"{c['method']}: {c['metric']} not available ({row['status']})"
        elif "less_than" in c:
            other = rows.get(c["less_than"])
            w = _metric(other, c["metric"]) if other else None
            if not isinstance(w, int | float):
                detail = f"{c['less_than']}: {c['metric']} not available"
            else:
                holds = bool(v < w)
                detail = f"{c['metric']}: {c['method']} {v:.4g} vs {c['less_than']} {w:.4g}"
        elif "at_most" in c:
            holds = bool(v <= float(c["at_most"]))
            detail = f"{c['metric']}: {c['method']} {v:.4g} (at most {c['at_most']})"
        else:
            holds = bool(v >= float(c["at_least"]))
            detail = f"{c['metric']}: {c['method']} {v:.4g} (at least {c['at_least']})"
        out.append({"text": c["text"], "holds": holds, "detail": detail})
    return out


def jsonable(x: Any) -> Any:
    """``x`` with numpy arrays and scalars as Python lists and numbers, dict keys as
    strings, and NaN / infinities as ``None`` (strict JSON)."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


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
    import planner
    from planner.plots import plot_all, series_from
    from planner.simulation import ClosedLoop

    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    specs = list(scn.methods)
    if methods:
        keep = []
        for m in methods:
            found = [s for s in specs if m in (s["label"], s["method"])]
            keep += found or [{"method": m, "label": m, "options": {}}]
        specs = keep
    robot = scn.load_robot()
    faults = robot.normalize_faults(scn.faults)
    sim_opts = dict(scn.simulation)
    loop = None
    if simulate:
        loop = ClosedLoop(
            robot,
            model_error=scn.model_error,
            seed=scn.seed,
            thrusters=scn.thrusters,
            dt=sim_opts.get("dt", 0.002),
            control_dt=sim_opts.get("control_dt", 0.01),
            allocation_backend=sim_opts.get("allocation_backend", "osqp"),
        )
    rows: dict[str, dict] = {}
    plans, rollouts = {}, {}
    for spec in specs:
        label = spec["label"]
        row: dict[str, Any] = {
            "method": spec["method"],
            "options": spec["options"],
            "status": "ok",
            "error": None,
        }
        t0 = time.perf_counter()
        try:
            pl = planner.plan(
                robot,
                scn.task,
                method=spec["method"],
                faults=faults,
                options=spec["options"] or None,
                dynamics=None,
            )
        except Exception as e:
            row.update(status="failed", error=f"plan: {type(e).__name__}: {e}")
            rows[label] = row
            continue
        row["plan_time"] = time.perf_counter() - t0
        row["plan_metrics"] = pl.metrics
        row["plan_stats"] = dict(pl.stats)
        row["plan_stats"].setdefault("solve_time", row["plan_time"])
        plans[label] = pl
        if loop is not None:
            try:
                ro = loop.run(
                    pl,
                    faults=faults,
                    noise=scn.noise,
                    gains=sim_opts.get("gains"),
                    duration=sim_opts.get("duration"),
                )
            except Exception as e:
                row.update(status="sim-failed", error=f"simulate: {type(e).__name__}: {e}")
                rows[label] = row
                continue
            rollouts[label] = ro
            row["sim_metrics"] = ro.metrics
            if ro.metrics.get("diverged"):
                row["status"] = "diverged"
        rows[label] = row

    table = {
        "columns": [c for c, _, _ in TABLE_COLUMNS],
        "rows": [
            {"method": k, "status": r["status"], "values": _row_values(r)} for k, r in rows.items()
        ],
    }
    claims = _check_claims(scn, rows)
    text = _report_text(scn, table, claims, rows)
    files: list[str] = []
    if out_dir is not None:
        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        (d / "report.txt").write_text(text + "\n")
        doc = {
            "schema": "uvms-planner/compare-report/1",
            "scenario": {
                "name": scn.name,
                "description": scn.description,
                "robot": scn.robot,
                "task": scn.task,
                "faults": [list(f) for f in faults],
                "actuator_limits": scn.actuator_limits,
                "noise": scn.noise,
                "model_error": scn.model_error,
                "seed": scn.seed,
                "thrusters": scn.thrusters,
                "simulation": scn.simulation,
                "source": scn.source,
            },
            "table": table,
            "claims": claims,
            "methods": rows,
        }
        (d / "report.json").write_text(json.dumps(jsonable(doc), indent=1))
        with open(d / "metrics.csv", "w", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow(["method", "status", *table["columns"]])
            for r in table["rows"]:
                wr.writerow(
                    [r["method"], r["status"], *["" if v is None else repr(v) for v in r["values"]]]
                )
        files = [str(d / n) for n in ("report.txt", "report.json", "metrics.csv")]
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
    return Comparison(scn, rows, table, tuple(claims), text, tuple(files), plans, rollouts)


def _report_text(scn: Scenario, table: dict, claims: list[dict], rows: dict) -> str:
    out = [
        f"scenario: {scn.name}  (robot {scn.robot}, thrusters {scn.thrusters}, "
        f"model error {scn.model_error:g}, noise {scn.noise or 'none'}, seed {scn.seed})"
    ]
    if scn.description:
        out.append(scn.description)
    out += ["", format_table(table)]
    errs = [(k, r["error"]) for k, r in rows.items() if r.get("error")]
    if errs:
        out += ["", "failures:"] + [f"  {k}: {e}" for k, e in errs]
    if claims:
        out += ["", "paper's claims in this run:"]
        for c in claims:
            verdict = {True: "yes", False: "NO", None: "n/a"}[c["holds"]]
            out.append(f"  [{verdict}] {c['text']} -- {c['detail']}")
    out += [
        "",
        "columns: plan_time_s planning wall time [s]; plan_peak/limit the plan's "
        "feedforward peak |F|/limit; ee_rms_m, ee_max_m closed-loop end-effector error "
        "[m]; energy_J electrical energy [J]; drag_int_Ns int |D w| dt [N s]; peak/limit "
        "delivered peak |F|/limit; t_sat_s time any healthy actuator is saturated [s]; "
        "veh_acc_max, veh_speed_max vehicle peak linear acceleration [m/s^2] and speed "
        "[m/s]; wall/sim simulation wall time / simulated time.",
    ]
    return "\n".join(out)

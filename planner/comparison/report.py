"""The comparison report: the table of methods, the paper's claims, the report files.

The printed table (:data:`TABLE_COLUMNS`, 4 significant digits) is the same in
``report.txt``, ``report.json`` and ``metrics.csv``; :func:`parse_table` reads it back.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from models import json_codec
from planner.comparison.scenarios import Scenario
from planner.comparison.unforeseen import replan_lines
from planner.tasks.spectrum import describe_grid

__all__ = [
    "TABLE_COLUMNS",
    "check_claims",
    "format_table",
    "jsonable",
    "method_table",
    "parse_table",
    "report_document",
    "report_text",
    "write_report_files",
]

#: (column, metric key, source) of the printed table; source "plan" (plan metrics),
#: "stats" (plan stats) or "sim" (rollout metrics).
TABLE_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("plan_time_s", "solve_time", "stats"),
    ("plan_peak/limit", "thrust_peak_ratio_max", "plan"),
    ("plan_task_rms_m", "ee_error_rms", "plan"),
    ("own_rms_m", "own_error_rms", "sim"),
    ("own_max_m", "own_error_max", "sim"),
    ("path_rms_m", "path_error_rms", "sim"),
    ("path_max_m", "path_error_max", "sim"),
    ("task_rms_m", "task_error_rms", "sim"),
    ("energy_J", "energy", "sim"),
    ("drag_int_Ns", "drag_norm_integral", "sim"),
    ("peak/limit", "thrust_peak_ratio_max", "sim"),
    ("t_sat_s", "time_at_saturation_total", "sim"),
    ("t_lim_s", "delivered_at_limit_time_total", "sim"),
    ("n_lim", "delivered_at_limit_count_total", "sim"),
    ("use_mean", "thrust_use_mean", "sim"),
    ("t_resv_s", "time_in_reserve", "sim"),
    ("veh_acc_max", "vehicle_peak_acceleration", "sim"),
    ("veh_speed_max", "vehicle_peak_speed", "sim"),
    ("wall/sim", "wall_time_ratio", "sim"),
)


def _sig(x: Any) -> Any:
    """Round to the 4 significant digits the table prints (None/str unchanged)."""
    if isinstance(x, float | int | np.floating) and not isinstance(x, bool):
        x = float(x)
        if not math.isfinite(x):
            return None
        return float(f"{x:.4g}")
    return x


def _row_values(row: dict) -> list[Any]:
    """The table values of one method row (None where not available)."""
    vals = []
    for _, key, src in TABLE_COLUMNS:
        d = {
            "plan": row.get("plan_metrics"),
            "sim": row.get("sim_metrics"),
            "stats": row.get("plan_stats"),
        }[src] or {}
        vals.append(_sig(d.get(key)))
    return vals


def method_table(rows: dict) -> dict:
    """``{"columns", "rows"}`` of the printed table from the method ``rows`` (by label)."""
    return {
        "columns": [c for c, _, _ in TABLE_COLUMNS],
        "rows": [
            {"method": k, "status": r["status"], "values": _row_values(r)} for k, r in rows.items()
        ],
    }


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


def _array_difference(c: dict, plans: dict, rollouts: dict) -> tuple[bool | None, str]:
    """A ``differs_from`` claim: the largest ``|a - b|`` of two plans' arrays
    (``plan.F``, ...) or two flights' (``F_cmd``, ...)."""
    on_plan = c["metric"].startswith("plan.")
    source = plans if on_plan else rollouts
    a, b = source.get(c["method"]), source.get(c["differs_from"])
    if a is None or b is None:
        missing = c["method"] if a is None else c["differs_from"]
        return None, f"method {missing!r} has no {'plan' if on_plan else 'flight'} in this run"
    name = c["metric"][5:] if on_plan else c["metric"]
    x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
    if x.shape != y.shape:
        return None, f"{c['metric']}: the plans' grids differ ({x.shape} vs {y.shape})"
    diff = np.abs(x - y)
    k, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
    d = float(diff[k, j])
    holds = d >= float(c["at_least"]) if "at_least" in c else d <= float(c["at_most"])
    bound = f"at least {c['at_least']}" if "at_least" in c else f"at most {c['at_most']}"
    return holds, (
        f"max |{c['metric']} {c['method']} - {c['differs_from']}| = {d:.4g} at t = "
        f"{float(a.t[k]):.3g} s, column {j} ({bound})"
    )


def check_claims(
    scn: Scenario, rows: dict, plans: dict | None = None, rollouts: dict | None = None
) -> list[dict]:
    """``[{"text", "holds", "detail", "why"}]`` per claim of ``scn`` on the method ``rows``
    (and, for ``differs_from`` claims, their ``plans`` and ``rollouts`` by label).

    ``holds`` is ``None`` where a method or its metric is not in this run (failed, or
    plans only), with the reason in ``detail``.
    """
    out = []
    for c in scn.claims:
        if "differs_from" in c:
            holds, detail = _array_difference(c, plans or {}, rollouts or {})
            out.append({"text": c["text"], "holds": holds, "detail": detail, "why": c.get("why")})
            continue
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
                f = float(c.get("factor", 1.0))
                holds = bool(v < f * w)
                times = f"{f:g} x " if f != 1.0 else ""
                detail = f"{c['metric']}: {c['method']} {v:.4g} vs {times}{c['less_than']} {w:.4g}"
        elif "at_most" in c:
            holds = bool(v <= float(c["at_most"]))
            detail = f"{c['metric']}: {c['method']} {v:.4g} (at most {c['at_most']})"
        else:
            holds = bool(v >= float(c["at_least"]))
            detail = f"{c['metric']}: {c['method']} {v:.4g} (at least {c['at_least']})"
        out.append({"text": c["text"], "holds": holds, "detail": detail, "why": c.get("why")})
    return out


def report_text(scn: Scenario, table: dict, claims: list[dict], rows: dict) -> str:
    """What ``report.txt`` holds and ``uvms-plan compare`` prints: the scenario line, the
    table, the failures, the claims and a legend of the columns."""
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
    out += _weights_lines(rows)
    out += _grid_lines(rows)
    out += replan_lines(rows)
    if claims:
        out += ["", "paper's claims in this run:"]
        for c in claims:
            verdict = {True: "yes", False: "NO", None: "n/a"}[c["holds"]]
            out.append(f"  [{verdict}] {c['text']} -- {c['detail']}")
    out += [
        "",
        "columns: plan_time_s planning wall time [s]; plan_peak/limit the plan's "
        "feedforward peak |F|/limit; plan_task_rms_m the plan's end-effector RMS distance "
        "from the task reference (before any flight) [m]; closed loop [m]: own_rms_m, "
        "own_max_m error against the method's own plan (the fair tracking figure), "
        "path_rms_m, path_max_m distance to the task's geometric path (any timing), "
        "task_rms_m error against the task reference at the same time; "
        "energy_J electrical energy [J]; drag_int_Ns int |D w| dt [N s]; peak/limit "
        "delivered peak |F|/limit; t_sat_s time any healthy actuator's command is "
        "saturated [s]; t_lim_s time any healthy actuator delivers its physical limit "
        "(within 1 %) [s], n_lim how often (episodes, all actuators); use_mean the thrust "
        "budget used: time mean of the largest share of its limit a healthy thruster is "
        "commanded; t_resv_s time that share is inside the 10 % reserve [s]; "
        "veh_acc_max, veh_speed_max vehicle peak linear acceleration [m/s^2] and speed "
        "[m/s]; wall/sim simulation wall time / simulated time.",
    ]
    return "\n".join(out)


def _weights_lines(rows: dict) -> list[str]:
    """The UDMP weights ``h_i`` each method planned with (its plan stats), if any."""
    lines = []
    for label, r in rows.items():
        st = r.get("plan_stats") or {}
        if st.get("weights"):
            h = ", ".join(f"{v:.3g}" for v in st["weights"])
            freq = st.get("weight_frequencies_hz") or []
            parts = [f"{k} {f:.3g} Hz" for k, f in zip(("vehicle", "arm"), freq) if f == f]
            hz = f" ({', '.join(parts)})" if parts else ""
            lines.append(f"  {label}: h = [{h}]  {st.get('weights_basis', '')}{hz}")
    if not lines:
        return []
    return ["", "weights h_i of the weighted pseudoinverses (per coordinate):", *lines]


def _grid_lines(rows: dict) -> list[str]:
    """How each grid-planned method's grid samples the task (``stats["grid"]``), if any."""
    lines = [
        f"  {label}: {describe_grid(r['plan_stats']['grid'])}"
        for label, r in rows.items()
        if (r.get("plan_stats") or {}).get("grid")
    ]
    return ["", "planning grids:", *lines] if lines else []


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


def report_document(
    scn: Scenario, faults: list, table: dict, claims: list[dict], rows: dict
) -> dict:
    """The ``report.json`` document (schema ``uvms-planner/compare-report/1``), JSON-able.

    ``faults`` are the scenario's faults as ``(index, time [s])`` of its robot.
    """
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
    return jsonable(doc)


def write_report_files(out_dir: Path, text: str, document: dict, table: dict) -> list[str]:
    """Write ``report.txt``, ``report.json`` and ``metrics.csv`` into ``out_dir``."""
    (out_dir / "report.txt").write_text(text + "\n")
    (out_dir / "report.json").write_text(json_codec.dumps(document, indent=1))
    with open(out_dir / "metrics.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["method", "status", *table["columns"]])
        for r in table["rows"]:
            wr.writerow(
                [r["method"], r["status"], *["" if v is None else repr(v) for v in r["values"]]]
            )
    return [str(out_dir / n) for n in ("report.txt", "report.json", "metrics.csv")]

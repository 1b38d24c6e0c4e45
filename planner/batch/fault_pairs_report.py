"""The ``fault-pairs`` sweep's report: the text table, the heat map and the CSV
(:mod:`planner.batch.fault_pairs_table` judges the fault sets)."""

from __future__ import annotations

import csv
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from models.errors import InvalidRequestError
from planner.batch.fault_pairs_table import FaultPairRow, fault_pairs_notes

__all__ = ["format_fault_pairs", "plot_fault_pairs", "write_fault_pairs_report"]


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

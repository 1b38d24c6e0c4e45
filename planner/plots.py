"""PNG plots of a comparison in the style of the paper's figures (matplotlib, Agg).

Each function takes a list of :class:`Series` (one per method) and writes one PNG.
matplotlib is an optional dependency (``pip install "uvms-planner[plot]"``): it is imported
lazily, and a missing install raises :class:`models.errors.SolverError` saying so.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from models.errors import SolverError

__all__ = ["PLOTS", "Series", "plot_all", "pyplot", "series_from"]

_STYLES = ("-", "--", "-.", ":")
_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")


@dataclass(frozen=True)
class Series:
    """What the plots need of one method's run.

    ``t`` (K+1,) [s], ``q`` (K+1, 6+n), ``q_ref`` (K+1, 6+n) or None, ``ee``/``ee_ref``
    (K+1, 3) [m], ``t_F`` (K,) [s] and ``F`` (K, p) [N, N m] (delivered, or the plan's
    feedforward), ``power`` (K, p) [W] or None.
    """

    label: str
    t: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray | None
    ee: np.ndarray
    ee_ref: np.ndarray
    t_F: np.ndarray
    F: np.ndarray
    power: np.ndarray | None


def series_from(label: str, plan: Any, rollout: Any = None) -> Series:
    """A :class:`Series` from a rollout (closed loop) or, without one, from the plan."""
    if rollout is not None:
        return Series(
            label,
            rollout.t,
            rollout.q,
            rollout.q_ref,
            rollout.ee,
            rollout.ee_ref,
            rollout.t[:-1],
            rollout.F_delivered,
            rollout.power,
        )
    return Series(label, plan.t, plan.q, None, plan.ee, plan.ee_ref, plan.t[:-1], plan.F, None)


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (headless); a missing matplotlib raises
    :class:`models.errors.SolverError` saying what to install."""
    try:
        import matplotlib
    except ImportError as e:  # pragma: no cover - depends on the install
        raise SolverError(
            "plots need matplotlib: pip install 'uvms-planner[plot]' (or pip install "
            "matplotlib), or run compare with --no-plots",
            field="plots",
        ) from e
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _finish(plt, fig, path: str, title: str, dpi: int = 100) -> None:
    """Title, lay out, write ``path`` and release the figure."""
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def _style(i: int) -> dict:
    return {"color": _COLOURS[i % len(_COLOURS)], "linestyle": _STYLES[i % len(_STYLES)]}


def plot_path(series: list[Series], path: str, title: str = "") -> None:
    """Task-space path in the horizontal plane: desired (dashed) vs actual (solid)."""
    plt = pyplot()
    n = len(series)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.2), squeeze=False)
    for ax, s in zip(axes[0], series):
        ax.plot(s.ee_ref[:, 1], s.ee_ref[:, 0], "k--", lw=1.2, label="desired")
        ax.plot(s.ee[:, 1], s.ee[:, 0], "b-", lw=1.4, label="actual")
        ax.set_xlabel("y (east) [m]")
        ax.set_ylabel("x (north) [m]")
        ax.set_title(s.label)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    _finish(plt, fig, path, title or "End-effector path", dpi=110)


def plot_joints(series: list[Series], names: list[str], path: str, title: str = "") -> None:
    """Joint-space trajectories: one panel per coordinate, methods overlaid."""
    plt = pyplot()
    nd = series[0].q.shape[1]
    cols = 3
    rows = int(np.ceil(nd / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(12, 2.6 * rows), squeeze=False)
    for j in range(rows * cols):
        ax = axes[j // cols][j % cols]
        if j >= nd:
            ax.axis("off")
            continue
        scale = 1.0 if j < 3 else 180.0 / np.pi
        unit = "m" if j < 3 else "deg"
        for i, s in enumerate(series):
            ax.plot(s.t, scale * s.q[:, j], lw=1.2, label=s.label, **_style(i))
        ax.set_title(f"{names[j]} [{unit}]", fontsize=9)
        ax.grid(True, alpha=0.3)
        if j // cols == rows - 1 or j + cols >= nd:
            ax.set_xlabel("t [s]")
    axes[0][0].legend(fontsize=7)
    _finish(plt, fig, path, title or "Joint-space trajectories")


def plot_thrust(
    series: list[Series],
    names: list[str],
    limits: np.ndarray,
    faults: list[tuple[int, float]],
    path: str,
    title: str = "",
) -> None:
    """Actuator forces against their limits (dotted), fault times marked (red vertical)."""
    plt = pyplot()
    p = len(names)
    cols = 4
    rows = int(np.ceil(p / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(13, 2.4 * rows), squeeze=False)
    for j in range(rows * cols):
        ax = axes[j // cols][j % cols]
        if j >= p:
            ax.axis("off")
            continue
        for i, s in enumerate(series):
            ax.plot(s.t_F, s.F[:, j], lw=1.0, label=s.label, **_style(i))
        for v in limits[j]:
            ax.axhline(v, color="k", ls=":", lw=1.0)
        for idx, tf in faults:
            if idx == j:
                ax.axvline(tf, color="r", lw=1.5)
                ax.text(tf, limits[j][1], " fault", color="r", fontsize=7, va="top")
        ax.set_title(names[j], fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7)
    _finish(plt, fig, path, title or "Actuator forces against limits (dotted); faults in red")


def plot_power_energy(series: list[Series], path: str, title: str = "") -> None:
    """Total electrical power [W] and cumulative energy [kJ] over time."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, s in enumerate(series):
        if s.power is None:
            continue
        P = np.clip(s.power, 0.0, None).sum(axis=1)
        dt = np.diff(s.t)
        E = np.concatenate([[0.0], np.cumsum(P * dt)])
        axes[0].plot(s.t_F, P, lw=1.0, label=s.label, **_style(i))
        axes[1].plot(s.t, E / 1e3, lw=1.4, label=s.label, **_style(i))
    axes[0].set_ylabel("power [W]")
    axes[1].set_ylabel("energy [kJ]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    _finish(plt, fig, path, title or "Electrical power and energy")


def plot_surge_sway(series: list[Series], path: str, title: str = "") -> None:
    """Vehicle motion: x-y path of the body origin, and x(t), y(t)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for i, s in enumerate(series):
        st = _style(i)
        axes[0].plot(s.q[:, 1], s.q[:, 0], lw=1.4, label=s.label, **st)
        axes[1].plot(s.t, s.q[:, 0], lw=1.2, label=s.label, **st)
        axes[2].plot(s.t, s.q[:, 1], lw=1.2, label=s.label, **st)
    axes[0].set_xlabel("y [m]")
    axes[0].set_ylabel("x [m]")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[1].set_ylabel("x (surge) [m]")
    axes[2].set_ylabel("y (sway) [m]")
    for ax in axes[1:]:
        ax.set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    _finish(plt, fig, path, title or "Vehicle surge-sway motion")


#: file name -> description
PLOTS = MappingProxyType(
    {
        "path.png": "task-space path, desired vs actual",
        "joints.png": "joint-space trajectories",
        "thrust.png": "actuator forces against limits, fault times marked",
        "power_energy.png": "electrical power and energy over time",
        "surge_sway.png": "vehicle surge-sway motion",
    }
)


def plot_all(
    series: list[Series],
    out_dir: str | os.PathLike,
    *,
    dof_names: list[str],
    actuator_names: list[str],
    limits: np.ndarray,
    faults: list[tuple[int, float]],
    title: str = "",
) -> list[str]:
    """Write every plot of :data:`PLOTS` into ``out_dir``; returns the paths written."""
    if not series:
        return []
    out = []
    d = os.fspath(out_dir)
    pre = f"{title}: " if title else ""
    plot_path(series, os.path.join(d, "path.png"), pre + "end-effector path")
    plot_joints(series, dof_names, os.path.join(d, "joints.png"), pre + "joint trajectories")
    plot_thrust(
        series,
        actuator_names,
        np.asarray(limits),
        list(faults),
        os.path.join(d, "thrust.png"),
        pre + "actuator forces (limits dotted)",
    )
    out += [os.path.join(d, n) for n in ("path.png", "joints.png", "thrust.png")]
    if any(s.power is not None for s in series):
        plot_power_energy(series, os.path.join(d, "power_energy.png"), pre + "power and energy")
        out.append(os.path.join(d, "power_energy.png"))
    plot_surge_sway(series, os.path.join(d, "surge_sway.png"), pre + "vehicle surge-sway")
    out.append(os.path.join(d, "surge_sway.png"))
    return out

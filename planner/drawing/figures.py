"""Still figures of plans: the robot at chosen instants (a grid of 3D views, one file),
and the posture strip of a comparison (one row of instants per method).

Files are written by matplotlib (Agg): the format follows the suffix (``.png``, ``.pdf``,
``.svg``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from models.errors import InvalidRequestError
from models.geometry import CollisionModel
from models.robot import Robot
from planner.drawing.scene import Scene, contact_model, instants, legend_handles
from planner.plan_result import Plan
from planner.plots import pyplot
from planner.requests.environment import Environment

__all__ = ["STILL_FORMATS", "draw_instants", "posture_strip"]

#: File suffixes of still figures.
STILL_FORMATS = (".png", ".pdf", ".svg")


def _still_path(path: str | os.PathLike) -> Path:
    out = Path(path)
    if out.suffix.lower() not in STILL_FORMATS:
        raise InvalidRequestError(
            f"out: {str(out)!r} has suffix {out.suffix!r}; still figures are "
            f"{', '.join(STILL_FORMATS)} (animations .gif or .mp4)",
            field="out",
        )
    return out


def _save(plt, fig, out: Path, dpi: int) -> None:
    """Write ``fig`` to ``out`` (folders made) and release it."""
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi)
    plt.close(fig)


def draw_instants(
    robot: Robot,
    plan: Plan,
    path: str | os.PathLike,
    *,
    times: Sequence[float] | None = None,
    n: int = 6,
    columns: int = 3,
    contacts: bool = True,
    dpi: int = 110,
) -> list[dict]:
    """Draw the UVMS of ``plan`` at ``times`` [s] (or ``n`` evenly spaced instants) as a
    grid of 3D views in one file ``path`` (PNG, PDF or SVG).

    Returns one ``{"t", "failed", "contacts"}`` per panel (what the titles say).
    """
    out = _still_path(path)
    scene = Scene(robot, plan, contacts=contacts)
    ts = instants(plan, times, n)
    cols = max(1, min(columns, len(ts)))
    rows = math.ceil(len(ts) / cols)
    plt = pyplot()
    height = 3.8 * rows + 0.9  # [in]: the panels, the title and the legend
    fig = plt.figure(figsize=(4.0 * cols, height))
    panels = []
    for k, t in enumerate(ts):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        info = scene.draw(ax, t)
        panels.append({"t": info["t"], "failed": info["failed"], "contacts": info["contacts"]})
    any_contact = any(p["contacts"] for p in panels)
    fig.legend(
        handles=scene.legend(any_contact),
        loc="lower center",
        ncol=5,
        fontsize=7,
        frameon=False,
    )
    fig.suptitle(
        f"{plan.method} on {plan.robot_name} / {plan.task_name or 'task'}",
        fontsize=10,
        y=1 - 0.12 / height,
    )
    fig.subplots_adjust(
        left=0.02, right=0.95, top=1 - 0.8 / height, bottom=0.5 / height, wspace=0.12, hspace=0.3
    )
    _save(plt, fig, out, dpi)
    return panels


def posture_strip(
    robot: Robot,
    plans: Mapping[str, Plan],
    path: str | os.PathLike,
    *,
    n: int = 6,
    title: str = "",
    contacts: bool = True,
    dpi: int = 90,
) -> dict[str, list[dict]]:
    """One figure: a row per method (label -> plan), the robot at ``n`` evenly spaced
    instants of its plan, bodies in contact in magenta. Returns the panels per label."""
    out = _still_path(path)
    if not plans:
        raise InvalidRequestError("plans: no plan to draw", field="plans")
    plt = pyplot()
    rows = len(plans)
    height = 2.7 * rows + 0.9  # [in]
    fig = plt.figure(figsize=(2.6 * n, height))
    result: dict[str, list[dict]] = {}
    models: dict[tuple, CollisionModel] = {}  # one contact model per obstacle layout
    scenes = {}
    for label, plan in plans.items():
        check: bool | CollisionModel = False
        if contacts:
            env = Environment.parse(dict(plan.environment or {}))
            key = tuple(env.counts().values())
            if key not in models:
                models[key] = contact_model(robot, env)
            check = models[key]
        scenes[label] = Scene(robot, plan, contacts=check)
    any_contact = False
    for r, (label, scene) in enumerate(scenes.items()):
        panels = []
        for k, t in enumerate(instants(scene.plan, None, n)):
            ax = fig.add_subplot(rows, n, r * n + k + 1, projection="3d")
            info = scene.draw(ax, t, resolution=12, compact=True)
            panels.append({"t": info["t"], "failed": info["failed"], "contacts": info["contacts"]})
            any_contact |= bool(info["contacts"])
            if k == 0:
                ax.text2D(
                    -0.12,
                    0.5,
                    label,
                    transform=ax.transAxes,
                    rotation=90,
                    va="center",
                    ha="center",
                    fontsize=9,
                    weight="bold",
                )
        result[label] = panels
    envs = [scene.environment for scene in scenes.values()]
    handles = legend_handles(
        any_contact, any(e.obstacles for e in envs), any(e.seabed is not None for e in envs)
    )
    fig.legend(handles=handles, loc="lower center", ncol=9, fontsize=7, frameon=False)
    fig.suptitle(title or "Postures over each plan", fontsize=10)
    fig.subplots_adjust(
        left=0.03, right=0.99, top=1 - 0.5 / height, bottom=0.35 / height, wspace=0.02, hspace=0.25
    )
    _save(plt, fig, out, dpi)
    return result

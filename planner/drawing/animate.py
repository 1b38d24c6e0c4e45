"""The UVMS moving along its plan, as an animation file: ``.gif`` (matplotlib's
``PillowWriter``, always available with matplotlib) or ``.mp4`` (``FFMpegWriter``, when
``ffmpeg`` is on ``PATH``).

One frame per ``every``-th plan node (default: as many as play the plan in real time at
``fps`` frames per second), each drawn by :meth:`planner.drawing.scene.Scene.draw` on
the same fixed axes.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from models.errors import InvalidRequestError
from models.robot import Robot
from planner.drawing.scene import Scene
from planner.plan_result import Plan
from planner.plots import pyplot

__all__ = ["ANIMATION_FORMATS", "animate_plan", "frame_times"]

#: File suffixes of animations.
ANIMATION_FORMATS = (".gif", ".mp4")


def frame_times(plan: Plan, fps: float = 10.0, every: int | None = None) -> np.ndarray:
    """Times [s] of the frames: every ``every``-th node of the plan, the last node always
    included; ``every=None`` picks ``round(1 / (fps dt))`` (real-time playback, ``dt``
    the plan's mean step)."""
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidRequestError(f"fps: must be > 0 frames/s, got {fps!r}", field="fps")
    t = np.asarray(plan.t, dtype=float)
    if every is None:
        dt = (t[-1] - t[0]) / max(len(t) - 1, 1)
        every = max(1, round(1.0 / (fps * dt))) if dt > 0 else 1
    if isinstance(every, bool) or int(every) != every or every < 1:
        raise InvalidRequestError(
            f"every: must be an integer >= 1 (keep every n-th plan node), got {every!r}",
            field="every",
        )
    idx = np.arange(0, len(t), int(every))
    if idx[-1] != len(t) - 1:
        idx = np.append(idx, len(t) - 1)
    return t[idx]


def _writer(out: Path, fps: float):
    """The matplotlib writer for ``out``'s suffix."""
    from matplotlib import animation

    suffix = out.suffix.lower()
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise InvalidRequestError(
                f"out: writing {str(out)!r} needs ffmpeg on PATH, which is not there; "
                "write a .gif instead (matplotlib's PillowWriter, no extra program) or "
                "install ffmpeg",
                field="out",
            )
        return animation.FFMpegWriter(fps=fps)
    raise InvalidRequestError(
        f"out: {str(out)!r} has suffix {out.suffix!r}; animations are "
        f"{', '.join(ANIMATION_FORMATS)}",
        field="out",
    )


def animate_plan(
    robot: Robot,
    plan: Plan,
    path: str | os.PathLike,
    *,
    fps: float = 10.0,
    every: int | None = None,
    contacts: bool = True,
    dpi: int = 80,
) -> int:
    """Write the animation of ``plan`` to ``path`` (``.gif`` or ``.mp4``); returns the
    number of frames.

    Raises
    ------
    InvalidRequestError
        Another suffix, ``.mp4`` without ffmpeg (the message names ``.gif``), or a bad
        ``fps`` / ``every``.
    """
    out = Path(path)
    times = frame_times(plan, fps, every)
    plt = pyplot()  # the Agg backend before any figure exists
    writer = _writer(out, fps)
    scene = Scene(robot, plan, contacts=contacts)
    fig = plt.figure(figsize=(6.4, 5.4))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    fig.suptitle(
        f"{plan.method} on {plan.robot_name} / {plan.task_name or 'task'}", fontsize=9, y=0.985
    )
    fig.subplots_adjust(left=0.0, right=1.0, top=0.87, bottom=0.02)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with writer.saving(fig, str(out), dpi):
            for t in times:
                scene.draw(ax, float(t), resolution=12, legend=True)
                writer.grab_frame()
    finally:
        plt.close(fig)
    return len(times)

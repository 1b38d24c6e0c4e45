"""The :class:`Task`: an end-effector reference position trajectory (NED offsets from the start).

A task is the 3-D end-effector reference position ``p(t)`` [m] (world NED frame) with its
first three time derivatives, on ``0 <= t <= duration``. Named tasks and user tasks are
**offsets from the end-effector's start position**: ``task.position(0)`` is ``[0, 0, 0]``;
``task.anchored(p0)`` returns the task placed at ``p0`` (``position(t) = p0 + offset(t)``),
which is what a planner does with the actual start. Orientation is not part of a task
(planners keep the attitude they are given).

Every planner tracks the SMOOTH reference (``position/velocity/acceleration/jerk``); the
raw path (``raw_position``) is only for plots and error reports. Tracking the raw square
of eqs. 18-19 literally would turn its velocity jumps into acceleration impulses.

Outside ``[0, duration]`` a non-periodic task holds its end position with zero velocity,
acceleration and jerk; a periodic task continues periodically.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from models._arrays import readonly
from planner.tasks.blends import blend_json, corner_blend_path, parabolic_blend_path
from planner.tasks.checks import bad, check_derivative, numeric_array, positive
from planner.tasks.curves import Curve, polyline
from planner.tasks.fourier import FourierSeries
from planner.tasks.warp import TimeWarp

__all__ = ["Task"]


@dataclass(frozen=True, eq=False, repr=False, kw_only=True)
class Task(Curve):
    """An end-effector reference position trajectory (NED, 3-D) on ``[0, duration]``.

    ``position(t) = origin + reference(t)``, where ``reference`` is the smooth offset
    trajectory with ``reference(0) = 0``; ``origin`` is ``[0, 0, 0]`` until
    :meth:`anchored` places the task at the end-effector start. Build tasks with
    :func:`~planner.tasks.specs.load_task`.

    Attributes
    ----------
    name
        Task name (``"square"``, ..., ``"waypoints"``, ``"samples"``).
    duration
        [s].
    dt
        Suggested time step [s] for planners (``time_grid()``).
    period
        [s] for periodic tasks, else None.
    reference
        The smooth offset :class:`~planner.tasks.curves.Curve` every planner tracks.
    raw
        The raw (possibly non-smooth) offset path, for plots and error reports.
    origin
        ``(3,)`` [m], the NED position that offset 0 is placed at.
    fourier
        The :class:`~planner.tasks.fourier.FourierSeries` behind ``reference`` (square, circle),
        else None; ``reference(t) = fourier(s(t))`` with ``s`` the ``time_warp``
        (identity if None).
    time_warp
        The :class:`~planner.tasks.warp.TimeWarp` of a ramped task, else None.
    waypoints
        ``(t (n,), p (n, 3))`` natural waypoints (offsets) for conventional planning through
        straight segments with parabolic blends (square corners, line and ODIN ends, user
        waypoints), or None (circle, samples).
    description
        One line.
    """

    name: str
    duration: float
    dt: float
    reference: Curve
    raw: Curve
    period: float | None = None
    origin: np.ndarray = field(default_factory=lambda: readonly(np.zeros(3)))
    fourier: FourierSeries | None = None
    time_warp: TimeWarp | None = None
    waypoints: tuple[np.ndarray, np.ndarray] | None = None
    description: str = ""
    spec: dict = field(default_factory=dict)  # JSON form reproducing the task (load_task)
    param_values: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"Task(name={self.name!r}, duration={self.duration:g}, dt={self.dt:g}, "
            f"periodic={self.periodic})"
        )

    # -- attributes -------------------------------------------------------------------
    @property
    def params(self) -> dict:
        """The task's parameters (defaults merged with overrides), a fresh JSON-able dict."""
        return copy.deepcopy(self.param_values)

    @property
    def periodic(self) -> bool:
        """True when the task is one or more whole periods of a periodic motion."""
        return self.period is not None

    @property
    def start_velocity(self) -> np.ndarray:
        """``(3,)`` reference velocity at ``t = 0`` [m/s] (0 for ramped / rest-start tasks)."""
        return self.velocity(0.0)[0]

    def to_spec(self) -> dict:
        """A JSON-able spec with ``load_task(task.to_spec())`` equivalent (origin not included)."""
        return copy.deepcopy(self.spec)

    # -- evaluation -------------------------------------------------------------------
    def evaluate(self, t: Any, derivative: int = 0) -> np.ndarray:
        """``d^k p / dt^k`` of the smooth reference at ``t`` [m/s^k], ``(len(t), 3)``, k = 0..3."""
        d = check_derivative(derivative)
        out = self.reference.evaluate(t, d)
        if d == 0:
            out = out + self.origin
        return out

    def raw_position(self, t: Any) -> np.ndarray:
        """The raw path at ``t`` [m], ``(len(t), 3)`` (plots and error reports only)."""
        return self.raw.evaluate(t, 0) + self.origin

    def time_grid(self, dt: float | None = None) -> np.ndarray:
        """Uniform grid ``0 .. duration`` inclusive with ``n = ceil(duration / dt)`` intervals,
        spacing ``duration / n <= dt`` (``dt`` defaults to ``task.dt``) [s]."""
        step = self.dt if dt is None else positive(dt, "dt")
        n = max(1, math.ceil(self.duration / step - 1e-9))
        return np.linspace(0.0, self.duration, n + 1)

    # -- derived tasks ----------------------------------------------------------------
    def anchored(self, p0: Any) -> Task:
        """The same task placed at ``p0`` ``(3,)`` [m, NED]: ``position(t) = p0 + offset(t)``."""
        p = numeric_array(p0, "task.origin")
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise bad(
                "task.origin must be a finite [x, y, z] position [m], "
                f"got {np.asarray(p0).tolist()}",
                "task.origin",
            )
        return replace(self, origin=readonly(p))

    def with_parabolic_blends(self, blend_time: float | None = None) -> Task:
        """Conventional-planning version: straight segments through ``waypoints`` with
        parabolic blends (:func:`~planner.tasks.blends.parabolic_blend_path`), same duration
        and origin; its raw path is the polyline through the waypoints (for the square: the
        exact square with its first corner at 0)."""
        if self.waypoints is None:
            raise bad(
                f"task {self.name!r} has no waypoints for parabolic blends; plan it as given",
                "task",
            )
        t, p = self.waypoints
        path = parabolic_blend_path(t, p, blend_time, field="task.waypoints")
        tb = blend_json(t, blend_time)
        spec = {"waypoints": {"t": t.tolist(), "p": p.tolist(), "blend_time": tb, "dt": self.dt}}
        return replace(
            self,
            name=f"{self.name}/parabolic-blends",
            reference=path,
            raw=polyline(t, p),
            period=None,
            fourier=None,
            time_warp=None,
            description=f"{self.name} through its waypoints with parabolic blends",
            spec=spec,
            param_values={**self.param_values, "blend_time": tb},
        )

    def with_corner_blends(self, blend_time: float) -> Task:
        """Conventional-planning version on the task's own clock: the raw path's corners
        joined by straight segments with parabolic blends of ``blend_time`` [s] (in the
        periodic time) at the interior corners
        (:func:`~planner.tasks.blends.corner_blend_path`), time-warped like the task.

        Same geometry (the raw path), same time per side, same start and stop as the task:
        a ramped task's conventional path starts and stops at rest with the task's ramp, an
        unramped one starts and ends moving as the task does. For periodic (Fourier) tasks
        with waypoints only; others are returned unchanged. ``spec`` stays the task's
        (the path derives from it and ``blend_time``).
        """
        if self.fourier is None or self.waypoints is None:
            return self
        t_task = np.asarray(self.waypoints[0], dtype=np.float64)
        corners = self.raw.evaluate(t_task)  # the raw path's corners (offsets)
        warp = self.time_warp
        t_base = t_task if warp is None else warp.derivatives(t_task)[0]
        t_base = t_base - t_base[0]
        path = corner_blend_path(t_base, corners, blend_time)
        return replace(
            self,
            name=f"{self.name}/corner-blends",
            reference=path if warp is None else warp.apply(path),
            period=None,
            fourier=None,
            description=f"{self.name}: its corners with parabolic blends, on the task's clock",
            param_values={**self.param_values, "blend_time": float(blend_time)},
        )

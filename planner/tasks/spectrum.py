"""How fast a task is, and whether a plan's grid resolves it.

A plan on a grid of step ``h`` (the ``udmp-nlp`` transcription: trapezoidal or
Hermite-Simpson nodes) can only represent motion it samples often enough. The measure
here is the task's **acceleration bandwidth** ``f_a`` [Hz]: the smallest frequency below
which a share ``share`` (default 99 %) of the energy of the reference acceleration lies,

.. math::
    \\sum_{f_j \\le f_a} |\\hat a(f_j)|^2 \\ \\ge\\ \\text{share} \\sum_j |\\hat a(f_j)|^2 ,

``\\hat a`` the discrete Fourier transform of ``p''(t)`` sampled on the plan's time span
(Hann-windowed, so that a span that starts or ends in motion does not leak into high
frequencies). The grid puts ``1 / (f_a h)`` nodes in a period of it.

Why acceleration: the objective of the NLP is mostly acceleration (the frequency split)
and effort, and the trapezoidal rule turns a harmonic of angular frequency ``omega`` into
an acceleration ``(2 / h tan(omega h / 2))^2`` times its amplitude instead of
``omega^2``. Measured on the paper's ramped square (a Fourier series to 3 Hz whose
acceleration is spread evenly over its harmonics, ``f_a = 2.96`` Hz), full ``udmp-nlp``
plans: objective 72.8 at ``N = 50`` (1.4 nodes per period), 25.3 at 100 (2.7), 18.0 at
150 (4.1), 16.3 at 200 (5.4), 15.7 at 300 (8.1); below about 4 nodes the joint
accelerations alternate from node to node. The circle and the line (``f_a`` 0.05-0.5 Hz)
give the same objective to 1 % from ``N = 50`` up; the ODIN depth-sway-surge task
(``f_a = 0.058`` Hz over 400 s) 0.26, 0.23 and 0.22 at ``N = 50, 100, 200`` (2.2, 4.3
and 8.7 nodes). :data:`NODES_PER_PERIOD` = 5 is where both come within 5 % of their
finest grid's objective.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.tasks.curves import Curve

__all__ = [
    "NODES_PER_PERIOD",
    "REACH_HZ",
    "GridResolution",
    "acceleration_bandwidth",
    "describe_grid",
    "grid_resolution",
    "intervals_to_resolve",
]

#: Nodes per period of the task's acceleration bandwidth that resolve it (module doc).
NODES_PER_PERIOD = 5.0
#: Highest frequency the spectrum sees [Hz] (where the span allows, see ``samples``): ten
#: times what the finest default grid resolves (200 intervals over 12.5 s: 3.2 Hz).
REACH_HZ = 40.0
_MIN_SAMPLES, _MAX_SAMPLES = 1 << 10, 1 << 13


def _samples(span: float) -> int:
    """Power of two reaching :data:`REACH_HZ` over ``span`` [s], within 1024 .. 8192 (the
    ramped square: 1024 points, 4 ms, the same bandwidth as 8192 points, 45 ms)."""
    need = max(2.0 * REACH_HZ * span, 1.0)
    return int(min(max(1 << math.ceil(math.log2(need)), _MIN_SAMPLES), _MAX_SAMPLES))


def acceleration_bandwidth(
    task: Curve, t0: float, t1: float, share: float = 0.99, samples: int | None = None
) -> float:
    """The acceleration bandwidth ``f_a`` [Hz] of ``task`` over ``t0 .. t1`` [s] (module
    doc); 0 when the reference does not accelerate there.

    Parameters
    ----------
    task
        Any :class:`~planner.tasks.curves.Curve` (a :class:`~planner.tasks.Task`).
    t0, t1
        The span [s], ``t1 > t0``.
    share
        Energy share in ``(0, 1)``.
    samples
        Sampling points of the span (the spectrum's resolution is ``1 / (t1 - t0)`` Hz
        and its reach ``samples / (2 (t1 - t0))`` Hz); default the power of two that
        reaches :data:`REACH_HZ`, at least 1024 and at most 8192 (a 400 s task reaches
        10 Hz).
    """
    span = float(t1) - float(t0)
    if not span > 0.0 or not 0.0 < share < 1.0:
        raise ValueError(f"need t1 > t0 and 0 < share < 1, got {t0}, {t1}, {share}")
    samples = _samples(span) if samples is None else int(samples)
    t = np.linspace(float(t0), float(t1), samples, endpoint=False)
    a = np.asarray(task.evaluate(t, 2), dtype=float) * np.hanning(samples)[:, None]
    power = (np.abs(np.fft.rfft(a, axis=0)) ** 2).sum(axis=1)
    total = float(power.sum())
    if not total > 0.0:
        return 0.0
    f = np.fft.rfftfreq(samples, span / samples)
    return float(f[np.searchsorted(np.cumsum(power) / total, share)])


@dataclass(frozen=True)
class GridResolution:
    """How a plan's grid samples its task (module doc).

    Attributes
    ----------
    step
        Grid step ``h`` [s].
    bandwidth
        The task's acceleration bandwidth ``f_a`` over the plan's span [Hz].
    nodes_per_period
        ``1 / (f_a h)`` (``inf`` when ``f_a = 0``).
    intervals_to_resolve
        The fewest intervals over the span with :data:`NODES_PER_PERIOD` nodes per period.
    """

    step: float
    bandwidth: float
    nodes_per_period: float
    intervals_to_resolve: int

    @property
    def resolved(self) -> bool:
        """At least :data:`NODES_PER_PERIOD` nodes per period of the bandwidth."""
        return self.nodes_per_period >= NODES_PER_PERIOD - 1e-9

    def as_dict(self) -> dict[str, Any]:
        """JSON-able (``nodes_per_period`` None for a task without acceleration)."""
        finite = math.isfinite(self.nodes_per_period)
        return {
            "step": self.step,
            "task_bandwidth_hz": self.bandwidth,
            "nodes_per_period": self.nodes_per_period if finite else None,
            "intervals_to_resolve": self.intervals_to_resolve,
            "resolved": self.resolved,
        }


def intervals_to_resolve(bandwidth: float, span: float) -> int:
    """The fewest intervals over ``span`` [s] with :data:`NODES_PER_PERIOD` nodes per
    period of ``bandwidth`` [Hz] (at least 1)."""
    return max(1, math.ceil(NODES_PER_PERIOD * bandwidth * span - 1e-9))


def grid_resolution(task: Curve, t: np.ndarray, bandwidth: float | None = None) -> GridResolution:
    """The :class:`GridResolution` of the uniform grid ``t`` [s] for ``task``
    (``bandwidth`` [Hz]: :func:`acceleration_bandwidth` over ``t``'s span, computed when
    not given; the task's evaluation is the cost, 45 ms for the ramped square)."""
    t = np.asarray(t, dtype=float)
    t0, t1 = float(t[0]), float(t[-1])
    h = (t1 - t0) / (t.size - 1)
    f = acceleration_bandwidth(task, t0, t1) if bandwidth is None else float(bandwidth)
    nodes = 1.0 / (f * h) if f > 0.0 else math.inf
    return GridResolution(h, f, nodes, intervals_to_resolve(f, t1 - t0))


def describe_grid(grid: dict[str, Any]) -> str:
    """One line for ``stats["grid"]`` (:meth:`GridResolution.as_dict`)."""
    nodes = grid.get("nodes_per_period")
    if nodes is None:
        return f"{grid['step']:.3g} s step (the task does not accelerate)"
    line = (
        f"{grid['step']:.3g} s step, {nodes:.2g} nodes per period of the task's "
        f"{grid['task_bandwidth_hz']:.3g} Hz acceleration"
    )
    if grid.get("resolved"):
        return line
    return (
        f"{line}: UNDER-RESOLVED (< {NODES_PER_PERIOD:g}: expect alternating accelerations "
        f"and an inflated cost; intervals >= {grid['intervals_to_resolve']} resolve it)"
    )

"""``pseudoinverse``: the conventional baseline (paper eqs. 8-9).

A periodic (Fourier-defined) task becomes straight segments with parabolic blends
through its corners (conventional planning, Craig/Fu), by default on the task's own
clock (option ``timing``: the same time per side, start and stop as the task); other
tasks (already straight segments with trapezoidal velocity, or user samples) are tracked
as given. One level,
Moore-Penrose (``W = I``); ``drag_gain > 0`` adds the null-space drag gradient (the
paper's section-6 DM method).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from planner.methods._closed_form import ClosedFormMethod, closed_form_result
from planner.methods.base import MethodResult
from planner.methods.context import PlanningContext
from planner.requests.options import PseudoinverseOptions

__all__ = ["Pseudoinverse"]


class Pseudoinverse(ClosedFormMethod):
    """The conventional method: straight segments with parabolic blends, Moore-Penrose."""

    name = "pseudoinverse"
    description = "conventional: straight segments with parabolic blends, Moore-Penrose"
    options_type = PseudoinverseOptions
    #: Lower bound of the time per integration step [s] (half the fastest, 0.6 us measured).
    step_time: ClassVar[float] = 3.0e-7

    def plan(self, ctx: PlanningContext, options: PseudoinverseOptions) -> MethodResult:
        task = ctx.task
        reference = task
        if task.fourier is not None and task.waypoints is not None:
            if options.timing == "task":
                reference = task.with_corner_blends(options.blend_time)
            else:
                reference = task.with_parabolic_blends(options.blend_time)
        ones = np.ones(ctx.robot.n_dof)
        return closed_form_result(ctx, options, [reference], [ones], ones, reference, {})

"""``udmp-closed-form``: the paper's Unified Dynamics-based Motion Planning.

The task's Fourier series is split at harmonic ``r1`` (default 1; a zero-phase low-pass
split at ``cutoff_hz`` for non-periodic tasks): band 1 is mapped with ``W_1``, band 2 with
``W_2`` (option ``case``: 1 partial, 2 total decomposition), weights ``h_i = f(zeta_i)``
from the modal analysis, plus the null-space drag gradient (``drag_gain``, eqs. 40-42).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from planner.methods._closed_form import ClosedFormMethod, closed_form_result, udmp_weights
from planner.methods.base import MethodResult
from planner.methods.context import PlanningContext
from planner.requests.options import UDMPClosedFormOptions
from planner.tasks import frequency_split

__all__ = ["UDMPClosedForm"]


class UDMPClosedForm(ClosedFormMethod):
    """The paper's UDMP: Fourier split, weighted pseudoinverses, drag gradient."""

    name = "udmp-closed-form"
    description = "paper's UDMP: Fourier split, weighted pseudoinverses, drag gradient"
    options_type = UDMPClosedFormOptions
    #: Lower bound of the time per integration step [s] (half the fastest: 5.7 us on
    #: paper-uvms, its bands evaluated on the fine grid).
    step_time: ClassVar[float] = 2.8e-6

    def plan(self, ctx: PlanningContext, options: UDMPClosedFormOptions) -> MethodResult:
        w1, w2, winv_all, modal = udmp_weights(ctx.robot, ctx.dynamics, options, ctx.q0)
        # the vehicle frequency the weights used: the option's, else the modal one
        cutoff = options.cutoff_hz or modal.weight_frequencies_hz[0] / 3.0
        low, high = frequency_split(ctx.task, r1=options.r1, cutoff_hz=cutoff)
        modal_stats = {
            "vehicle_frequency_hz": modal.vehicle_frequency_hz,
            "arm_frequency_hz": modal.arm_frequency_hz,
            "weights": np.asarray(modal.weights_for(options.weights)).tolist(),
            "weights_basis": options.weights,
            "weight_frequencies_hz": list(modal.weight_frequencies_hz),
            "cutoff_hz": cutoff,
        }
        return closed_form_result(
            ctx, options, [low, high], [w1, w2], winv_all, ctx.task, modal_stats
        )

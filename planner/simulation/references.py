"""The plan's references at the control instants (linear interpolation, held at the end)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from models.interpolation import interp_columns
from planner.plan_result import Plan

__all__ = ["References", "interp_columns"]


@dataclass(frozen=True)
class References:
    """What the controller tracks, sampled at the control instants.

    Attributes
    ----------
    t : (K+1,) [s]
        Control instants, from 0 (the plan's ``t[0]``).
    q, w, w_dot : (K+1, 6+n)
        The plan's joint references.
    ee : (K+1, 3) [m]
        The plan's end-effector reference (NED).
    """

    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    ee: np.ndarray

    @classmethod
    def from_plan(cls, plan: Plan, t: np.ndarray) -> References:
        """Sample ``plan`` at ``t`` [s] (measured from the plan's start)."""
        t_plan = plan.t - plan.t[0]
        return cls(
            t=t,
            q=interp_columns(t_plan, plan.q, t),
            w=interp_columns(t_plan, plan.w, t),
            w_dot=interp_columns(t_plan, plan.w_dot, t),
            ee=interp_columns(t_plan, plan.ee_ref, t),
        )

"""Optimisation problems: the trajectory NLP and the allocation QP (build once, solve many)."""

from problems.allocation import (
    AllocationQP,
    AllocationResult,
    AllocationTrajectory,
    allocate_closed_form,
    available_backends,
    saturation_gradient,
    saturation_potential,
    saturation_weights,
    weighted_pseudoinverse,
)
from problems.trajectory import (
    NLPOptions,
    NLPResult,
    NLPSettings,
    NLPWeights,
    SolverCache,
    TrajectoryNLP,
    default_cache,
    interval_masks,
)

__all__ = [
    "AllocationQP",
    "AllocationResult",
    "AllocationTrajectory",
    "NLPOptions",
    "NLPResult",
    "NLPSettings",
    "NLPWeights",
    "SolverCache",
    "TrajectoryNLP",
    "allocate_closed_form",
    "available_backends",
    "default_cache",
    "interval_masks",
    "saturation_gradient",
    "saturation_potential",
    "saturation_weights",
    "weighted_pseudoinverse",
]

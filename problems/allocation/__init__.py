"""Thrust/torque allocation: the allocation QP (``AllocationQP``) and its closed form.

* :mod:`~problems.allocation.qp` -- :class:`AllocationQP`, built once per vehicle and
  warm-started step to step; its results in :mod:`~problems.allocation.result`.
* :mod:`~problems.allocation.closed_form` -- the paper's weighted pseudoinverse
  (eq. 29) and saturation weights (eqs. 33-35).
* :mod:`~problems.allocation.backends` -- one file per solver (``osqp_.py``,
  ``daqp_.py``, ``quadprog_.py``, ``proxsuite_.py``, ``closed_form_.py``), all
  implementing one :class:`~problems.allocation.backends.base.Backend`.
"""

from .backends import available_backends, bounded_backend
from .closed_form import (
    allocate_closed_form,
    saturation_gradient,
    saturation_potential,
    saturation_weights,
    weighted_pseudoinverse,
)
from .qp import AllocationQP, AllocationResult, AllocationTrajectory

__all__ = [
    "AllocationQP",
    "AllocationResult",
    "AllocationTrajectory",
    "allocate_closed_form",
    "available_backends",
    "bounded_backend",
    "saturation_gradient",
    "saturation_potential",
    "saturation_weights",
    "weighted_pseudoinverse",
]

"""The one interface every allocation backend implements.

Every backend solves the same QP in the variables ``x = [F (p), a (k), z (m)]``
(``k = 1`` in ``mode="scale"``, else 0) where the slack is ``s = sigma z``::

    slack mode:  min  1/2 F^T diag(w) F + r/2 |z|^2
                 s.t. E F + sigma z = tau,  lo <= F <= hi
    scale mode:  min  1/2 F^T diag(w) F + r/2 |z|^2 + eps_a/2 a^2 - c a
                 s.t. E F + sigma z - a u = 0,  lo <= F <= hi,  0 <= a <= a_max

Either ``sigma = 1, r = rho`` (plain slack) or, for backends with
``scaled_slack = True``, ``sigma = 1/sqrt(rho), r = 1`` (same problem, the Hessian
well conditioned instead of the constraint matrix: quadprog's Cholesky of the
Hessian fails with ``rho`` ~ 1e8 next to 1, while OSQP and proxsuite wrongly report
primal infeasibility with a 1e-4 column in the constraints).

In scale mode the caller passes the unit direction ``u = tau / |tau|`` and
``a_max = |tau|``; ``a`` is the part of ``|tau|`` aimed at (``alpha = a / a_max``).

``lo``/``hi`` already hold the actuator limits intersected with the rate window, and
``lo = hi = 0`` for failed actuators. A backend only turns this into its solver's
form, keeps its solver object between steps (warm start) and reports
:class:`RawSolution`; clipping, unmet part and diagnostics live in
:class:`problems.allocation.AllocationQP`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

#: Quadratic weight on ``a`` relative to ``min(w)`` (keeps the Hessian positive
#: definite for solvers that need it; the linear gain ``c`` dominates it).
ALPHA_REGULARISATION = 1e-8

#: ``hi - lo`` below this [N or N m] means the actuator is fixed (failed, or squeezed).
FIXED_TOL = 1e-9

#: What backends use for "no bound" on the slack variables.
INFINITY = 1e20


@dataclass(frozen=True)
class QPData:
    """Problem data fixed at build time, shared by all backends.

    Attributes
    ----------
    E
        (m, p) allocation matrix.
    weights
        (p,) positive diagonal of ``R`` [1 / (N^2) cost units].
    rho
        Absolute slack weight (``sigma = 1/sqrt(rho)`` scales the slack variable).
    scale_mode
        True for ``mode="scale"`` (the extra variable ``a``).
    eps
        Solver tolerance (absolute and relative where the solver has both).
    max_iter
        Iteration limit.
    options
        Extra solver-specific settings, passed through unchanged.
    """

    E: NDArray[np.float64]
    weights: NDArray[np.float64]
    rho: float
    scale_mode: bool
    eps: float
    max_iter: int
    options: dict[str, Any] = field(default_factory=dict)
    #: Smallest positive eigenvalue of ``E R^-1 E^T`` (``rho = slack_weight / g_min``).
    g_min: float = 1.0

    @property
    def m(self) -> int:
        return self.E.shape[0]

    @property
    def p(self) -> int:
        return self.E.shape[1]

    @property
    def n(self) -> int:
        """Number of QP variables ``p + k + m``."""
        return self.p + int(self.scale_mode) + self.m

    def sigma(self, scaled: bool, rho: float | None = None) -> float:
        """Slack scaling ``s = sigma z``: ``1/sqrt(rho)`` if ``scaled`` else 1."""
        return 1.0 / np.sqrt(self.rho if rho is None else rho) if scaled else 1.0

    def hessian_diagonal(self, scaled: bool, rho: float | None = None) -> NDArray[np.float64]:
        """Diagonal of the QP Hessian in the order ``[F, a, z]`` (``rho`` overrides)."""
        parts = [self.weights]
        if self.scale_mode:
            parts.append(np.array([ALPHA_REGULARISATION * float(self.weights.min())]))
        parts.append(np.full(self.m, 1.0 if scaled else (self.rho if rho is None else rho)))
        return np.concatenate(parts)

    def equality_matrix(
        self, scaled: bool, u: NDArray[np.float64] | None = None, rho: float | None = None
    ) -> NDArray[np.float64]:
        """Dense ``[E, -u, sigma I]`` (``[E, sigma I]`` in slack mode), shape (m, n).

        Without ``u`` the ``-u`` column holds placeholders (-1) so that sparse
        solvers keep it in their structure.
        """
        cols = [self.E]
        if self.scale_mode:
            t = np.ones(self.m) if u is None else u
            cols.append(-t[:, None])
        cols.append(self.sigma(scaled, rho) * np.eye(self.m))
        return np.hstack(cols)


class RawSolution(NamedTuple):
    """What a backend returns.

    Attributes
    ----------
    F
        (p,) actuator part of the primal solution (may violate bounds by the tolerance).
    a
        Scale-mode variable ``a`` in [0, a_max] (ignored in slack mode).
    status
        One of ``"optimal"``, ``"optimal_inaccurate"``, ``"max_iter"``, ``"failed"``.
    iterations
        Solver iterations.
    message
        The solver's own status text (for diagnostics).
    violation
        Largest bound violation of the solver's own point when the backend has
        already brought ``F`` inside the bounds itself (else 0).
    """

    F: NDArray[np.float64] | None
    a: float
    status: str
    iterations: int
    message: str
    violation: float = 0.0


class Backend(ABC):
    """Base type of the allocation backends (one file per solver)."""

    #: Name used in ``AllocationQP(backend=...)``.
    name: ClassVar[str]
    #: ``pip install`` name of the package it needs ("" for none).
    package: ClassVar[str]
    #: Whether ``E F + s = tau`` holds to the solver tolerance (False for closed form).
    exact: ClassVar[bool] = True
    #: Whether the slack variable is scaled by ``1/sqrt(rho)`` (see module docstring).
    scaled_slack: ClassVar[bool] = False
    #: ``slack_weight`` used when the caller gives none.
    default_slack_weight: ClassVar[float] = 1e8

    def __init__(self, data: QPData) -> None:
        self.data = data

    @abstractmethod
    def solve(
        self,
        tau: NDArray[np.float64],
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        gain: float = 0.0,
        a_max: float = 0.0,
    ) -> RawSolution:
        """Solve one step.

        Parameters
        ----------
        tau
            (m,) demanded generalised forces (slack mode) or the unit direction
            ``u`` of the demand (scale mode).
        lo, hi
            (p,) effective bounds, ``lo <= hi``.
        gain
            Linear gain ``c`` on ``a`` (scale mode only).
        a_max
            ``|tau|``, upper bound of ``a`` (scale mode only).
        """

    def reset(self) -> None:  # noqa: B027 -- optional hook, default does nothing
        """Forget the warm start."""

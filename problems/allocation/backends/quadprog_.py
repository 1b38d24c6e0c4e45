"""quadprog backend (Goldfarb-Idnani dual active set, dense, no warm start).

quadprog has no warm start and no state worth keeping between steps, so it goes through
qpsolvers (:class:`~problems.allocation.backends.qpsolvers_.QpsolversBackend`, which
builds quadprog's ``min 1/2 x^T G x - a^T x  s.t.  C^T x >= b`` with the equalities
first). quadprog reports "constraints are inconsistent" for ``lb = ub`` (e.g. a failed
actuator at 0); that backend removes every actuator with ``lo == hi``, its column of
``E`` times its fixed value moved to the right-hand side.
"""

from __future__ import annotations

from typing import ClassVar

from .qpsolvers_ import QpsolversBackend

__all__ = ["QuadprogBackend"]


class QuadprogBackend(QpsolversBackend):
    """quadprog through ``qpsolvers.solve_problem``, rebuilt every step."""

    name: ClassVar[str] = "quadprog"
    package: ClassVar[str] = "quadprog"
    solver: ClassVar[str] = "quadprog"

"""Allocation backends: one file per solver, one interface, and the name -> class registry.

Every backend implements :class:`~problems.allocation.backends.base.Backend` (the QP it
solves is written out there). Warm-started solvers keep their own solver object between
steps (``osqp_.py``, ``daqp_.py``, ``proxsuite_.py``); stateless ones go through
qpsolvers (``qpsolvers_.py``: ``"quadprog"``, and ``"qpsolvers:<name>"`` for any solver
qpsolvers lists). The solver packages are imported only when a backend is chosen, so
``import problems`` never pays for them.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import MappingProxyType

from models.errors import SolverError, UnknownNameError

from .base import Backend, QPData, RawSolution

__all__ = [
    "QPSOLVERS_PREFIX",
    "Backend",
    "QPData",
    "RawSolution",
    "available_backends",
    "backend_class",
    "bounded_backend",
]

#: ``backend="qpsolvers:<name>"`` reaches any solver of ``qpsolvers.available_solvers``
QPSOLVERS_PREFIX = "qpsolvers:"

#: name -> (module in this package, class, pip package or "" if none is needed)
_BACKENDS = MappingProxyType(
    {
        "osqp": ("osqp_", "OSQPBackend", "osqp"),
        "daqp": ("daqp_", "DAQPBackend", "daqp"),
        "quadprog": ("quadprog_", "QuadprogBackend", "quadprog"),
        "proxsuite": ("proxsuite_", "ProxsuiteBackend", "proxsuite"),
        "closed-form": ("closed_form_", "ClosedFormBackend", ""),
    }
)


def available_backends() -> tuple[str, ...]:
    """Names of the backends whose package is installed (``"closed-form"`` always is),
    then ``"qpsolvers:<name>"`` for every solver in ``qpsolvers.available_solvers``."""
    direct = tuple(
        name
        for name, (_mod, _cls, pkg) in _BACKENDS.items()
        if not pkg or importlib.util.find_spec(pkg) is not None
    )
    if importlib.util.find_spec("qpsolvers") is None:
        return direct
    import qpsolvers  # here, not at the top: it imports every solver it finds (~0.25 s)

    return direct + tuple(f"{QPSOLVERS_PREFIX}{s}" for s in qpsolvers.available_solvers)


def bounded_backend() -> str:
    """The backend for a one-off bounded allocation (a check, a re-plan's start): daqp,
    the fastest here, when installed, else OSQP (always installed). Looks up one package,
    without importing qpsolvers as :func:`available_backends` does."""
    return "daqp" if importlib.util.find_spec("daqp") is not None else "osqp"


def backend_class(name: str) -> type[Backend]:
    """The backend class registered as ``name``.

    Raises
    ------
    UnknownNameError
        ``name`` is not a backend, nor ``"qpsolvers:<name>"`` of an installed solver (the
        message lists the valid and the installed ones).
    SolverError
        The backend's package is not installed (the message says what to install).
    """
    if name.startswith(QPSOLVERS_PREFIX):
        _require("qpsolvers", name)
        from .qpsolvers_ import QpsolversBackend

        return QpsolversBackend.for_solver(name[len(QPSOLVERS_PREFIX) :])
    if name not in _BACKENDS:
        raise UnknownNameError(
            f"unknown allocation backend {name!r}; available: {list(_BACKENDS)} or "
            f"'{QPSOLVERS_PREFIX}<solver>' (installed: {list(available_backends())})",
            field="backend",
        )
    mod_name, cls_name, pkg = _BACKENDS[name]
    if pkg:
        _require(pkg, name)
    return getattr(importlib.import_module(f".{mod_name}", __name__), cls_name)


def _require(package: str, backend: str) -> None:
    if importlib.util.find_spec(package) is None:
        raise SolverError(
            f"allocation backend {backend!r} needs the {package} package: pip install {package}",
            field="backend",
        )

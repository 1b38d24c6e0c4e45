"""Allocation backends: one file per solver, one interface, and the name -> class registry.

Every backend implements :class:`~problems.allocation.backends.base.Backend` (the QP it
solves is written out there). The solver packages are optional and imported only when a
backend is chosen, so ``import problems`` never pays for them.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import MappingProxyType

from models.errors import SolverError, UnknownNameError

from .base import Backend, QPData, RawSolution

__all__ = ["Backend", "QPData", "RawSolution", "available_backends", "backend_class"]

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
    """Names of the backends whose package is installed (``"closed-form"`` always is)."""
    return tuple(
        name
        for name, (_mod, _cls, pkg) in _BACKENDS.items()
        if not pkg or importlib.util.find_spec(pkg) is not None
    )


def backend_class(name: str) -> type[Backend]:
    """The backend class registered as ``name``.

    Raises
    ------
    UnknownNameError
        ``name`` is not a backend (the message lists the valid and the installed ones).
    SolverError
        The backend's package is not installed (the message says what to install).
    """
    if name not in _BACKENDS:
        raise UnknownNameError(
            f"unknown allocation backend {name!r}; available: {list(_BACKENDS)}"
            f" (installed: {list(available_backends())})",
            field="backend",
        )
    mod_name, cls_name, pkg = _BACKENDS[name]
    if pkg and importlib.util.find_spec(pkg) is None:
        raise SolverError(
            f"allocation backend {name!r} needs the {pkg} package: pip install {pkg}",
            field="backend",
        )
    return getattr(importlib.import_module(f".{mod_name}", __name__), cls_name)

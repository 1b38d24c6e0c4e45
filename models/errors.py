"""The one exception hierarchy of uvms-planner.

Every error the package raises on purpose derives from :class:`UVMSPlannerError`.
Messages name the field (or actuator), the value and the allowed range, so that a
user (or the Zenoh service, which forwards ``code``/``field`` in its error replies)
can act on them.

    UVMSPlannerError
    ├── RobotDescriptionError   bad robot file / robot parameters
    ├── InvalidRequestError     bad task, plan request, options, faults, limits
    │   └── UnknownNameError    unknown robot / task / method / scenario name
    ├── InfeasibleProblemError  the request cannot be met (authority, bounds)
    ├── SolverError             a numerical backend failed
    │   └── PlanningTimeout     the time budget ran out
    └── PlanFileError           a plan file of another version, or corrupt

One warning, for a robot description that loads but is doubtful:
:class:`WeakAuthorityWarning` (a thruster set with little authority in some direction).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "InfeasibleProblemError",
    "InvalidRequestError",
    "PlanFileError",
    "PlanningTimeout",
    "RobotDescriptionError",
    "SolverError",
    "UVMSPlannerError",
    "UnknownNameError",
    "WeakAuthorityWarning",
]


class UVMSPlannerError(Exception):
    """Root of all uvms-planner errors.

    Parameters
    ----------
    message
        Human-readable, actionable message.
    field
        Dotted name of the offending field (``"thrusters[2].direction"``), if any.
    result
        What the failed computation got as far as (e.g. the NLP's last iterate when its
        budget ran out), for callers who want to inspect it; None otherwise.
    """

    code = "internal"

    def __init__(self, message: str, *, field: str | None = None, result: Any = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.result = result

    def to_dict(self) -> dict:
        """Wire form ``{"code", "message", "field"}`` used by the service."""
        return {"code": self.code, "message": self.message, "field": self.field}


class RobotDescriptionError(UVMSPlannerError):
    """A robot description (TOML file or dict) is invalid."""

    code = "invalid_robot"


class InvalidRequestError(UVMSPlannerError):
    """A task, plan request, option, fault or limit is invalid."""

    code = "invalid_request"


class UnknownNameError(InvalidRequestError):
    """A robot, task, method or scenario name is unknown (the message lists the valid ones)."""

    code = "unknown_name"


class InfeasibleProblemError(UVMSPlannerError):
    """The request cannot be satisfied (e.g. faults leave a direction without authority)."""

    code = "infeasible"


class SolverError(UVMSPlannerError):
    """A numerical backend (IPOPT, OSQP, ...) failed."""

    code = "solver_failed"


class PlanningTimeout(SolverError):
    """The planning time budget ran out before a solution was found."""

    code = "timed_out"


class PlanFileError(UVMSPlannerError):
    """A plan file is corrupt or of another format version."""

    code = "invalid_plan_file"


class WeakAuthorityWarning(UserWarning):
    """A robot's thrusters reach every body-frame direction, but some only weakly (the
    smallest singular value of the thruster matrix is below ``models.ranges.MIN_AUTHORITY``;
    the message gives it and the weak direction)."""

"""The check request (``uvms-planner/check-request/1``): a joint reference to check.

The payload of ``<prefix>/check``: a reference ``(t, q, w, w_dot)`` of K samples (e.g.
from another planner), checked for the thrust it needs against the limits, its
collisions, joint limits, the free surface and its own consistency
(:mod:`service.check`).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field

from models.declared import Declared, DeclaredRoot, Name

from .common import MAX_FAULTS, RequestId
from .environment import Environment
from .limits import ActuatorLimits
from .plan import Fault, schema_required
from .schema_ids import CHECK_REQUEST
from .state import Reference

__all__ = ["CheckRequest"]


class CheckRequest(DeclaredRoot):
    """A check request (``uvms-planner/check-request/1``): a reference to check."""

    model_config = Declared.model_config | {
        "title": "uvms-planner check request (query payload of <prefix>/check)",
        "json_schema_extra": schema_required,
    }

    schema_: Literal[CHECK_REQUEST] = Field(CHECK_REQUEST, alias="schema")
    id: RequestId | None = None
    robot: Name
    reference: Reference
    faults: Annotated[tuple[Fault, ...], Field(max_length=MAX_FAULTS)] = ()
    actuator_limits: ActuatorLimits | None = None
    environment: Environment = Field(
        None, description="Seabed, obstacles and clearance the reference is checked against."
    )

    def fault_pairs(self) -> list[tuple[int | str, float]]:
        """``[(actuator, time), ...]``."""
        return [f.pair() for f in self.faults]

    def to_wire(self) -> dict[str, Any]:
        """The request as a JSON-able dict (arrays in the compact base64 form)."""
        return self.model_dump(mode="json", by_alias=True, exclude_none=True)

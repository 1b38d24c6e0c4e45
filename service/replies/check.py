"""The check reply (``uvms-planner/check-reply/1``): what a joint reference needs and hits.

:meth:`CheckReply.of` is the reply of :func:`service.check.check_context`'s result, every
key of which is a field here (a key the check adds and the model lacks is an error when
the reply is made, not a reply the schema rejects).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field

from planner.requests.schema_ids import CHECK_REPLY

from .base import Reply, Seconds, Timing, XFloat, array, schema_const

__all__ = [
    "ActuatorCheck",
    "CheckReply",
    "JointLimitHit",
    "Kinematics",
    "PairClearance",
    "SurfaceHit",
]


class ActuatorCheck(Reply):
    """The thrust one actuator needs against its limits."""

    name: str
    index: Annotated[int, Field(ge=0)]
    min: float
    max: float
    failed_at: float | None
    peak: float = Field(description="signed force of largest magnitude [N or N m]")
    peak_time: float
    ratio: XFloat = Field(
        description='largest F/max (F/min for F<0); > 1 is over the limit; "Infinity" when '
        "a zero limit is asked for force"
    )
    time_over_limit: Seconds


class PairClearance(Reply):
    """The smallest clearance of one pair of bodies."""

    pair: str = Field(description='e.g. "J1 link / hull", "hull / sphere 0"')
    min_clearance: float = Field(description="smallest distance minus the clearance [m]")
    time: float = Field(description="when [s]")


class JointLimitHit(Reply):
    """A joint outside its limits, at its worst."""

    kind: Literal["joint_limit"]
    joint: str
    excess: float = Field(description="how far past the limit [rad]")
    time: float = Field(description="when [s]")


class SurfaceHit(Reply):
    """A body above the free surface, at its highest."""

    kind: Literal["surface"]
    body: str
    height: float = Field(description="how far above the surface [m]")
    time: float = Field(description="when [s]")
    from_: float = Field(alias="from", description="out of the water from [s]")
    until: float = Field(description="until [s]")


class WorstDefect(Reply):
    """Where the kinematic defect is largest."""

    of: Literal["q", "w"]
    coordinate: str
    time: float = Field(description="start of the interval [s]")


class Kinematics(Reply):
    """Whether the samples belong together: relative defects of ``q' = B(q) w`` and
    ``w' = w_dot`` (trapezoidal, relative to the reference's peak rates)."""

    q: float
    w: float
    worst: WorstDefect
    consistent: bool


class CheckReply(Reply):
    """Required thrust per actuator against its limits, and what the reference hits."""

    model_config = Reply.model_config | {
        "title": "uvms-planner check reply: required thrust per actuator against limits"
    }
    what: ClassVar[str] = "check reply"

    schema_: schema_const(CHECK_REPLY)
    id: str | None
    robot: str
    feasible: bool = Field(
        description="within the thrust limits, collision-free, inside the joint limits, "
        "under water and kinematically consistent"
    )
    collision_free: bool
    collisions: list[PairClearance] = Field(description="per checked pair, worst first")
    under_water: bool
    surface: list[SurfaceHit]
    within_joint_limits: bool
    joint_limits: list[JointLimitHit]
    kinematics: Kinematics
    min_norm_within_limits: bool
    bounded_check: Literal["qp", "none", "not-needed"]
    allocation: str
    n_samples: int
    duration: float
    actuators: list[ActuatorCheck]
    unmet_peak: float
    unmet_time: float
    steps_over_limit: int
    tau: array(2, "(K, 6+n) inverse-dynamics forces [N, N m]")
    F: array(2, "(K, p) required actuator forces [N, N m]")
    unmet: array(2, "(K, 6+n) tau - E F [N, N m]")
    timing: Timing

    @classmethod
    def of(
        cls,
        result: Mapping[str, Any],
        *,
        robot: str,
        request_id: str | None = None,
        timing: Mapping[str, float] | None = None,
    ) -> CheckReply:
        """The reply of a check result (the dict of :func:`service.check.check_context`)."""
        return cls(
            schema=CHECK_REPLY, id=request_id, robot=robot, timing=dict(timing or {}), **result
        )

    def result(self) -> dict[str, Any]:
        """The reply as a dict: the check result of :func:`service.check.check_context`
        (arrays as numpy arrays) with ``schema``, ``id``, ``robot`` and ``timing``."""
        return self.model_dump(by_alias=True)

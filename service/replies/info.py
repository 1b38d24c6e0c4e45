"""The information replies: robots served, named tasks and methods, the service's status.

``<prefix>/robots`` (``uvms-planner/robots-reply/1``), ``<prefix>/tasks``
(``uvms-planner/tasks-reply/1``) and ``<prefix>/status``
(``uvms-planner/status-reply/1``), each made with its ``of`` and decoded with
:meth:`~service.replies.base.Reply.decode`.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field

from models.robot import Robot
from planner.requests.schema_ids import ROBOTS_REPLY, STATUS_REPLY, TASKS_REPLY

from .base import Reply, Seconds, schema_const

__all__ = ["RobotInfo", "RobotsReply", "StatusReply", "TasksReply"]


def _methods_enum(schema: dict[str, Any]) -> None:
    from planner.methods.registry import method_names

    schema["items"] = {"enum": list(method_names())}


class RobotInfo(Reply):
    """One robot: its sizes, coordinate and actuator names, limits and home pose."""

    name: str
    n_dof: int
    n_actuators: int
    dof_names: list[str]
    actuator_names: list[str]
    actuator_limits: list[
        Annotated[list[float], Field(min_length=2, max_length=2, description="[min, max]")]
    ] = Field(description="[min, max] per actuator [N or N m]")
    home_q: list[float]

    @classmethod
    def of(cls, robot: Robot) -> RobotInfo:
        """The entry of ``robot``."""
        return cls(
            name=robot.name,
            n_dof=int(robot.n_dof),
            n_actuators=int(robot.n_actuators),
            dof_names=list(robot.dof_names),
            actuator_names=list(robot.actuator_names),
            actuator_limits=[[float(lo), float(hi)] for lo, hi in robot.actuator_limits],
            home_q=[float(x) for x in robot.home_q],
        )


class RobotsReply(Reply):
    """The robots the service plans for."""

    model_config = Reply.model_config | {"title": "uvms-planner robots reply"}
    what: ClassVar[str] = "robots reply"

    schema_: schema_const(ROBOTS_REPLY)
    robots: list[RobotInfo]

    @classmethod
    def of(cls, robots: Iterable[Robot]) -> RobotsReply:
        """The reply listing ``robots``."""
        return cls(schema=ROBOTS_REPLY, robots=[RobotInfo.of(r) for r in robots])


class TasksReply(Reply):
    """The named tasks and the planning methods."""

    model_config = Reply.model_config | {"title": "uvms-planner tasks reply"}
    what: ClassVar[str] = "tasks reply"

    schema_: schema_const(TASKS_REPLY)
    tasks: list[str]
    methods: Annotated[list[str], Field(json_schema_extra=_methods_enum)]

    @classmethod
    def of(cls, tasks: Iterable[str], methods: Iterable[str]) -> TasksReply:
        """The reply listing ``tasks`` and ``methods``."""
        return cls(schema=TASKS_REPLY, tasks=list(tasks), methods=list(methods))


class StatusReply(Reply):
    """Version, uptime, queue and counts of a running service."""

    model_config = Reply.model_config | {"title": "uvms-planner status reply"}
    what: ClassVar[str] = "status reply"

    schema_: schema_const(STATUS_REPLY)
    version: str
    prefix: str
    zenoh_id: str | None
    uptime: Seconds = Field(description="[s]")
    executor: Literal["thread", "process"]
    workers: int
    queue_size: int
    running: int
    queued: int
    counts: dict[str, int] = Field(description="Replies so far by outcome: ok or the error code.")
    robots: list[str]
    methods: list[str]

    @classmethod
    def of(cls, **fields: Any) -> StatusReply:
        """The reply of the status ``fields`` (the attributes above but ``schema``)."""
        return cls(schema=STATUS_REPLY, **fields)

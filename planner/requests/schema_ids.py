"""The schema ids of the wire bodies, declared once: ``uvms-planner/<kind>/<version>``.

Every body on the wire carries its id under ``"schema"``; a decoder refuses any other.
The request models (:mod:`planner.requests`), the reply models (:mod:`service.replies`),
the codec (:mod:`service.wire`) and batch manifests import these constants; the JSON
Schema files are named after the kind (``service/schemas/plan-request.json``).
A new body kind, or a new version of one, is one line here.
"""

from __future__ import annotations

__all__ = [
    "CHECK_REPLY",
    "CHECK_REQUEST",
    "ERROR",
    "PLAN_REPLY",
    "PLAN_REQUEST",
    "ROBOTS_REPLY",
    "STATUS_REPLY",
    "TASKS_REPLY",
    "kind_of",
]

PLAN_REQUEST = "uvms-planner/plan-request/1"
PLAN_REPLY = "uvms-planner/plan-reply/1"
CHECK_REQUEST = "uvms-planner/check-request/1"
CHECK_REPLY = "uvms-planner/check-reply/1"
ERROR = "uvms-planner/error/1"
ROBOTS_REPLY = "uvms-planner/robots-reply/1"
TASKS_REPLY = "uvms-planner/tasks-reply/1"
STATUS_REPLY = "uvms-planner/status-reply/1"


def kind_of(schema_id: str) -> str:
    """The kind of a schema id (``"plan-request"`` of ``"uvms-planner/plan-request/1"``):
    the stem of its JSON Schema file."""
    return schema_id.split("/")[1]

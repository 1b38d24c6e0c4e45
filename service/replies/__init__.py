"""The replies of the planning service, declared once: encoded and decoded from their models.

=============  ===================================  ============================
module         declares                             schema id
=============  ===================================  ============================
``plan``       :class:`PlanReplyBody`               ``uvms-planner/plan-reply/1``
``check``      :class:`CheckReply`                  ``uvms-planner/check-reply/1``
``error``      :class:`ErrorReply`, error codes     ``uvms-planner/error/1``
``info``       robots, tasks and status replies     ``uvms-planner/<kind>-reply/1``
``base``       the :class:`Reply` base, field types
=============  ===================================  ============================

Every reply a service sends is a model's :meth:`~base.Reply.encode`; every reply a client
reads is a model's :meth:`~base.Reply.decode`; ``service/schemas/*.json`` are generated
from the same models (``python -m service.schema_files``), so the three cannot drift. A
new reply kind is a model in a module here, an entry in :data:`REPLIES` and its schema
id in :mod:`planner.requests.schema_ids`.
"""

from service.replies.base import XNUMBER, JSONObject, Reply, XFloat, array
from service.replies.check import ActuatorCheck, CheckReply, PairClearance
from service.replies.error import ERROR_CODES, ErrorReply, wire_code
from service.replies.info import RobotInfo, RobotsReply, StatusReply, TasksReply
from service.replies.plan import PLAN_ARRAYS, FaultEntry, PlanReply, PlanReplyBody

__all__ = [
    "ERROR_CODES",
    "PLAN_ARRAYS",
    "REPLIES",
    "XNUMBER",
    "ActuatorCheck",
    "CheckReply",
    "ErrorReply",
    "FaultEntry",
    "JSONObject",
    "PairClearance",
    "PlanReply",
    "PlanReplyBody",
    "Reply",
    "RobotInfo",
    "RobotsReply",
    "StatusReply",
    "TasksReply",
    "XFloat",
    "array",
    "wire_code",
]

#: The reply model of each kind (the stem of its schema file).
REPLIES: dict[str, type[Reply]] = {
    "plan-reply": PlanReplyBody,
    "check-reply": CheckReply,
    "error": ErrorReply,
    "robots-reply": RobotsReply,
    "tasks-reply": TasksReply,
    "status-reply": StatusReply,
}

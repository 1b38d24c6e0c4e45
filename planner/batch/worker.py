"""The job function of ``uvms-plan batch``: one plan request in, one outcome dict out.

It runs in a worker process (local pool or Dask worker). The robot's
:class:`models.Dynamics` comes from the process's one Dynamics cache
(:func:`models.dynamics_cache.shared_dynamics`: workers are processes, so nothing is
shared between them), so the CasADi functions are built once per worker and robot
description and reused by every job it runs.
"""

from __future__ import annotations

import os
import socket
import time
from typing import Any

from models.errors import UVMSPlannerError
from planner.requests import PlanRequest

__all__ = ["decode_job_request", "plan_job"]

_PLACEHOLDER_ROBOT = "robot-file"


def _robot_and_dynamics(robot: str) -> tuple[Any, Any]:
    """``(Robot, Dynamics)`` for a preset name or robot file path (the robot read each
    time, its Dynamics built once per description)."""
    import models
    from models.dynamics_cache import shared_dynamics

    rob = models.load_robot(robot)
    return rob, shared_dynamics(rob)


def _is_robot_path(robot: Any) -> bool:
    return isinstance(robot, str) and robot.endswith(".toml")


def decode_job_request(request: dict) -> PlanRequest:
    """Validate a plan request (:class:`planner.requests.PlanRequest`).

    Offline batches may also name a robot file (a path ending in ``.toml``), which the
    service refuses: the path is set aside during validation and restored after.

    Raises
    ------
    InvalidRequestError
        The request is malformed (unknown keys, wrong types, bad values).
    """
    body = dict(request)
    path = body.get("robot") if _is_robot_path(body.get("robot")) else None
    if path is not None:
        body["robot"] = _PLACEHOLDER_ROBOT
    decoded = PlanRequest.parse(body, "")
    if path is not None:
        decoded = decoded.model_copy(update={"robot": path})
    return decoded


def plan_job(job_id: str, request: dict) -> dict[str, Any]:
    """Run one plan request; never raises for a planning error.

    Parameters
    ----------
    job_id
        The job's id (echoed).
    request
        A ``uvms-planner/plan-request/1`` object (JSON-able dict).

    Returns
    -------
    dict
        ``{"id", "status": "ok" | "failed", "plan": planner.Plan | None,
        "error": {"code", "message", "field"} | None, "plan_time": s, "worker": host:pid}``.
        ``plan_time`` [s] is the wall time of decoding + planning inside the worker.
    """
    import planner

    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        req = decode_job_request(request)
        robot, dyn = _robot_and_dynamics(req.robot)
        plan = planner.plan_request(req, robot=robot, dynamics=dyn)
    except UVMSPlannerError as exc:
        error = exc.to_dict()
    except Exception as exc:
        error = {"code": "internal", "message": f"{type(exc).__name__}: {exc}", "field": None}
    else:
        return {
            "id": job_id,
            "status": "ok",
            "plan": plan,
            "error": None,
            "plan_time": time.perf_counter() - t0,
            "worker": worker,
        }
    return {
        "id": job_id,
        "status": "failed",
        "plan": None,
        "error": error,
        "plan_time": time.perf_counter() - t0,
        "worker": worker,
    }

"""The job function of ``uvms-plan batch``: one plan request in, one outcome dict out.

It runs in a worker process (local pool or Dask worker): the job's request is decoded
once (:func:`decode_job_request`) and solved (:func:`planner.solve`). Robot files and
the robots' :class:`models.Dynamics` are cached per process
(:class:`~models.build_cache.BuildCache`, :func:`models.dynamics_cache.shared_dynamics`:
workers are processes, so nothing is shared between them), so the CasADi functions are
built once per worker and reused by every job it runs.
"""

from __future__ import annotations

import os
import socket
import time
from typing import Any

from models.build_cache import BuildCache
from models.errors import UVMSPlannerError
from models.robot import Robot
from models.robot_file import load_robot
from planner.catalogue import LocalCatalogue
from planner.requests import PlanRequest
from planner.solve import solve

__all__ = ["decode_job_request", "plan_job"]

#: Where a job's robot and task come from: presets by name (the robots of a worker
#: process's jobs and their dynamics are built once per description).
_CATALOGUE = LocalCatalogue()


#: Robots (by preset name or file path) of the jobs this worker process ran lately.
_ROBOTS: BuildCache[Robot] = BuildCache(8)


def _is_robot_path(robot: Any) -> bool:
    return isinstance(robot, str) and robot.endswith(".toml")


def decode_job_request(request: dict) -> PlanRequest:
    """Validate a plan request (:class:`planner.requests.PlanRequest`), as the service does.

    Offline batches may also name a robot file (a path ending in ``.toml``), which the
    service refuses: it is loaded here (once per worker process) and the request holds
    the robot itself.

    Raises
    ------
    InvalidRequestError
        The request is malformed (unknown keys, wrong types, bad values).
    RobotDescriptionError
        The robot file is not a valid robot description.
    """
    body = dict(request)
    path = body.get("robot")
    if _is_robot_path(path):
        body["robot"] = _ROBOTS.get(path, lambda: load_robot(path))
    return PlanRequest.parse(body, "")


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
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        plan = solve(decode_job_request(request), catalogue=_CATALOGUE)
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

"""The ``"nearest"`` start of the ``fault-pairs`` sweep: a fault set planned from the
nearest solved plan (:mod:`planner.batch.fault_pairs`).

:func:`nearest_plan_job` is the sweep's job function (it runs in the batch workers). A
job whose request carries :data:`START_FROM` (the plan file of the nearest solved fault
set, set by :func:`~planner.batch.fault_pairs.run_fault_pairs`) is re-planned from that
plan's first instant and state with the job's faults (:func:`planner.replan`: the plan's
trajectory as a primal start, its thrust re-allocated to the thrusters the faults leave,
:mod:`planner.methods._nlp_replan`), on the plan's grid and to the tolerance of a cold
plan (``options.intervals``, ``options.tol``), so that its objective compares with the
cold starts'. Every other job is a plain :func:`~planner.batch.worker.plan_job`.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import replace
from typing import Any

from models.errors import UVMSPlannerError
from planner.batch.worker import decode_job_request, plan_job

__all__ = ["NEAREST", "START_FROM", "nearest_plan_job"]

#: The start label of a job planned from the nearest solved plan.
NEAREST = "nearest"
#: Request key (the sweep's own, removed before decoding) of the plan file to start from.
START_FROM = "_start_from"


def nearest_plan_job(job_id: str, request: dict) -> dict[str, Any]:
    """Run one job of the sweep; never raises for a planning error (as
    :func:`~planner.batch.worker.plan_job`, whose outcome dict it returns)."""
    body = dict(request)
    source = body.pop(START_FROM, None)
    if source is None:
        return plan_job(job_id, body)
    t0 = time.perf_counter()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    try:
        plan = _from_nearest(body, str(source))
    except UVMSPlannerError as exc:
        return _outcome(job_id, None, exc.to_dict(), t0, worker)
    except Exception as exc:  # the worker reports, never dies
        error = {"code": "internal", "message": f"{type(exc).__name__}: {exc}", "field": None}
        return _outcome(job_id, None, error, t0, worker)
    return _outcome(job_id, plan, None, t0, worker)


def _from_nearest(body: dict, source: str) -> Any:
    import models
    import planner
    from models.dynamics_cache import shared_dynamics
    from planner.requests.options import NLPMethodOptions

    req = decode_job_request(body)
    previous = planner.Plan.load(source)
    robot = models.load_robot(req.robot)
    if req.actuator_limits is not None:
        robot = robot.with_actuator_limits(req.actuator_limits)
    given = dict(req.options or {})
    options = {
        **given,
        "intervals": len(previous.t) - 1,
        "tol": given.get("tol", NLPMethodOptions.model_fields["tol"].default),
    }
    plan = planner.replan(
        previous,
        float(previous.t[0]),
        {"q": previous.q[0], "w": previous.w[0]},
        faults=req.fault_pairs(),
        method=req.method,
        options=options,
        time_budget=req.allowed_planning_time,
        robot=robot,
        dynamics=shared_dynamics(robot),
        environment=req.environment,
    )
    start = {"guess": NEAREST, "from": os.path.basename(source)}
    return replace(plan, stats={**plan.stats, "start": start})


def _outcome(job_id: str, plan: Any, error: dict | None, t0: float, worker: str) -> dict:
    return {
        "id": job_id,
        "status": "ok" if plan is not None else "failed",
        "plan": plan,
        "error": error,
        "plan_time": time.perf_counter() - t0,
        "worker": worker,
    }

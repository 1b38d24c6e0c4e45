"""``solve``: a request in, a :class:`~planner.Plan` out (qpsolvers' ``solve_problem``).

::

    PlanRequest --prepare--> PlanningContext --solve_context--> Plan
      (decoded once)           (the problem)       (method.plan, finish)

:func:`solve` is what every front end calls (``planner.plan`` and ``planner.replan``
build the request from their arguments; the service and batch decode it);
:func:`solve_context` plans a context already prepared (a service prepares first, then
decides whether it can afford the plan).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from models.errors import InfeasibleProblemError, PlanningTimeout, SolverError
from planner.catalogue import Catalogue
from planner.finish import finish
from planner.methods.context import Deadline, PlanningContext
from planner.plan_result import Plan
from planner.prepare import prepare
from planner.requests import PlanRequest

__all__ = ["FAR_START", "solve", "solve_context"]

#: A measured end-effector further than this from the task [m] is named in a re-plan's
#: solver or infeasibility error (a wrong task origin is the likelier cause).
FAR_START = 1.0


def solve(
    request: PlanRequest,
    *,
    catalogue: Catalogue | None = None,
    previous: Plan | None = None,
    deadline: Deadline | None = None,
) -> Plan:
    """Plan a decoded request: :func:`planner.prepare` it, then :func:`solve_context`.

    Parameters
    ----------
    request
        The request.
    catalogue
        Where its robot and task come from (default
        :class:`~planner.catalogue.LocalCatalogue`).
    previous
        The plan a re-plan request replaces (None: a cold re-plan).
    deadline
        The planning budget (default the request's ``allowed_planning_time`` from now).

    Returns
    -------
    Plan
        See :func:`planner.plan` and :func:`planner.replan`.
    """
    ctx = prepare(request, catalogue=catalogue, previous=previous, deadline=deadline)
    return solve_context(ctx)


def solve_context(ctx: PlanningContext) -> Plan:
    """Plan a prepared problem with its method and finish it into a :class:`Plan`
    (metrics, violations; a re-plan's ``stats["replan"]``).

    Raises
    ------
    PlanningTimeout
        The deadline ran out.
    SolverError, InfeasibleProblemError
        From the method; for a re-plan whose measured end-effector is over
        :data:`FAR_START` from the task, the message says so (a wrong task origin?).
    """
    method = ctx.method
    try:
        result = method.plan(ctx, ctx.options)
    except (SolverError, InfeasibleProblemError) as exc:
        start = ctx.replan
        if start is None or isinstance(exc, PlanningTimeout) or start.start_error <= FAR_START:
            raise
        raise type(exc)(  # a start far off the task is the likelier cause: say so
            f"{exc.message} (the measured end-effector is {start.start_error:.4g} m from the "
            f"task at t = {start.t:g} s, whose origin is "
            f"{np.round(np.asarray(start.origin, dtype=float), 3).tolist()} m: is the "
            "origin right?)",
            field=exc.field,
            result=exc.result,
        ) from exc
    ctx.deadline.check(f"by method {method.name!r}")
    if ctx.replan is not None:
        info = ctx.replan.record(result.stats.get("warm_start", "n/a"), len(result.t) - 1)
        result = replace(result, stats={**result.stats, "replan": info})
    return finish(ctx, method.name, result)

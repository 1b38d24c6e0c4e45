"""Trajectory planning for UVMS: tasks, planners, plans, simulation, reports, CLI.

One request, one pass: :func:`plan` and :func:`replan` build a :class:`PlanRequest` (the
service and batch decode one), :func:`prepare` resolves it into a
:class:`PlanningContext` (the problem), :func:`solve_context` plans it into a
:class:`Plan`; :func:`solve` is the two.

>>> import planner
>>> plan = planner.plan("paper-uvms", "square", method="udmp-closed-form")
>>> plan.q.shape[1]
9
"""

from planner.api import plan
from planner.catalogue import Catalogue, LocalCatalogue
from planner.comparison import Scenario, list_scenarios, load_scenario, run_comparison
from planner.methods import METHODS, get_method, method_names
from planner.methods.context import PlanningContext
from planner.metrics import plan_metrics
from planner.plan_result import Plan
from planner.prepare import prepare
from planner.replan import TaskAnchor, replan
from planner.requests import PlanRequest
from planner.simulation import ClosedLoop, ReplanPolicy, Rollout, simulate
from planner.solve import solve, solve_context
from planner.tasks import (
    FourierSeries,
    Task,
    fourier_series,
    frequency_split,
    list_tasks,
    load_task,
    parabolic_blend_path,
)

__all__ = [
    "METHODS",
    "Catalogue",
    "ClosedLoop",
    "FourierSeries",
    "LocalCatalogue",
    "Plan",
    "PlanRequest",
    "PlanningContext",
    "ReplanPolicy",
    "Rollout",
    "Scenario",
    "Task",
    "TaskAnchor",
    "fourier_series",
    "frequency_split",
    "get_method",
    "list_scenarios",
    "list_tasks",
    "load_scenario",
    "load_task",
    "method_names",
    "parabolic_blend_path",
    "plan",
    "plan_metrics",
    "prepare",
    "replan",
    "run_comparison",
    "simulate",
    "solve",
    "solve_context",
]

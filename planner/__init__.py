"""Trajectory planning for UVMS: tasks, planners, plans, simulation, reports, CLI.

>>> import planner
>>> plan = planner.plan("paper-uvms", "square", method="udmp-closed-form")
>>> plan.q.shape[1]
9
"""

from planner.api import plan, plan_request
from planner.comparison import Scenario, list_scenarios, load_scenario, run_comparison
from planner.methods import METHODS, get_method, method_names
from planner.metrics import plan_metrics
from planner.plan_result import Plan
from planner.replan import TaskAnchor, replan
from planner.simulation import ClosedLoop, ReplanPolicy, Rollout, simulate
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
    "ClosedLoop",
    "FourierSeries",
    "Plan",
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
    "plan_request",
    "replan",
    "run_comparison",
    "simulate",
]

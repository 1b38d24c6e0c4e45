"""The NLP's own limits in a request (``options.max_wall_time``, ``options.max_iter``) hold
beside a time budget, and their errors name the request's field."""

from __future__ import annotations

import pytest

import planner
from models.errors import PlanningTimeout, SolverError

LINE = {"name": "line"}


@pytest.mark.parametrize("budget", [None, 60.0])
def test_options_max_wall_time_holds_with_or_without_a_budget(budget):
    """It used to be replaced by what was left of the budget (a 60 s budget let a 0.05 s
    limit run 1.3 s and return a plan)."""
    options = {"intervals": 100, "max_wall_time": 0.05}
    with pytest.raises(PlanningTimeout) as err:
        planner.plan("paper-uvms", LINE, method="udmp-nlp", options=options, time_budget=budget)
    assert err.value.field == "options.max_wall_time"


def test_a_budget_shorter_than_the_option_is_named_as_the_budget():
    options = {"intervals": 100, "max_wall_time": 100.0}
    with pytest.raises(PlanningTimeout) as err:
        planner.plan("paper-uvms", LINE, method="udmp-nlp", options=options, time_budget=0.3)
    assert err.value.field == "allowed_planning_time"


def test_an_iteration_limit_names_the_option():
    with pytest.raises(SolverError) as err:
        planner.plan(
            "paper-uvms", LINE, method="udmp-nlp", options={"intervals": 60, "max_iter": 2}
        )
    assert err.value.field == "options.max_iter" and "iteration limit (2)" in str(err.value)

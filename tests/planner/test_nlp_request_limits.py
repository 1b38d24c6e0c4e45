"""The NLP's own limits in a request (``options.max_wall_time``, ``options.max_iter``) hold
beside a time budget, and their errors name the request's field."""

from __future__ import annotations

import pytest

import planner
from models.errors import PlanningTimeout, SolverError

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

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


@pytest.mark.parametrize(
    "option, budget, field",
    [
        (0.05, None, "options.max_wall_time"),
        (0.05, 60.0, "options.max_wall_time"),
        (100.0, 0.5, "allowed_planning_time"),
    ],
)
def test_an_ipopt_time_limit_names_the_limit_that_was_shorter(monkeypatch, option, budget, field):
    """The relabelling itself, whatever the machine's speed: the solve raises IPOPT's
    wall-time timeout as the problem layer does (field ``max_wall_time``)."""
    from problems.trajectory import TrajectoryNLP

    seen = {}

    def timed_out(self, *args, **kwargs):
        seen["limit"] = kwargs.get("max_wall_time")
        raise PlanningTimeout(
            "max_wall_time: IPOPT stopped after 3 iterations", field="max_wall_time"
        )

    monkeypatch.setattr(TrajectoryNLP, "solve", timed_out)
    options = {"intervals": 60, "max_wall_time": option}
    with pytest.raises(PlanningTimeout) as err:
        planner.plan("paper-uvms", LINE, method="udmp-nlp", options=options, time_budget=budget)
    assert err.value.field == field
    assert str(err.value).startswith(field.split(".")[-1] + ":")
    if field == "allowed_planning_time":
        assert 0.0 < seen["limit"] < 0.5  # the rest of the budget went to IPOPT
    else:
        assert seen["limit"] is None  # the option, in the settings, holds

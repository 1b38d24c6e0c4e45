"""The compiled closed forms: cache entries, the interpreted fallback, and the checks kept
inside the integration loop (deadline, divergence)."""

from __future__ import annotations

import numpy as np
import pytest

import planner
import planner.compiled as compiled
from models.errors import PlanningTimeout, SolverError
from problems.trajectory.cache import default_cache
from problems.trajectory.compile import compiler_available

TASK = {"name": "square", "params": {"harmonics": 8, "dt": 0.1}}


@pytest.mark.skipif(not compiler_available(compiled.COMPILER), reason="no C compiler")
def test_plans_use_compiled_libraries_published_in_the_solver_cache(paper_robot, paper_dyn):
    planner.plan(paper_robot, TASK, method="udmp-closed-form", dynamics=paper_dyn)
    assert default_cache().wait_compiles(600)  # a miss compiles in the background
    entries = default_cache().entries()
    ours = [e for e in entries if e.get("kind") == "closed-form/functions" and e["compiled"]]
    files = {name for e in ours for name in e["files"].values()}
    assert any(f.startswith("closed_form_step_2_drag_ne_block") for f in files)
    assert "feedforward_block64.so" in files


def test_loaded_functions_stay_with_their_dynamics_not_in_the_solver_cache(paper_dyn, tmp_path):
    """The solver cache's in-memory places are the NLP's: loading closed-form Functions
    (twice: the second from memory) leaves an object already there in place."""
    import casadi as ca

    from problems.trajectory.cache import SolverCache

    cache = SolverCache(tmp_path / "c", max_memory_entries=1)
    sentinel = object()
    cache.put("an assembled NLP", sentinel)
    x = ca.SX.sym("x")
    calls = []

    def build():
        calls.append(1)
        return [ca.Function("uvms_test_double", [x], [2 * x])]

    args = (paper_dyn, {"test": "memory"}, build, ("planner.compiled",))
    first = compiled.closed_form_functions(*args, cache=cache)
    second = compiled.closed_form_functions(*args, cache=cache)
    assert second is first and len(calls) == 1
    assert float(first["uvms_test_double"](3.0)) == 6.0
    assert cache.get("an assembled NLP") is sentinel


def test_the_compiled_code_key_leaves_the_actuator_limits_out(paper_robot):
    import models

    lim = np.asarray(paper_robot.actuator_limits, dtype=float)
    other = paper_robot.with_actuator_limits(np.column_stack([-0.5 * lim[:, 1], lim[:, 1]]))
    key = compiled.dynamics_key(models.Dynamics(paper_robot))
    assert compiled.dynamics_key(models.Dynamics(other)) == key  # limits are inputs
    assert compiled.dynamics_key(models.Dynamics(paper_robot, drag=False)) != key


def test_without_a_compiler_the_interpreted_functions_give_the_same_plan(
    paper_robot, paper_dyn, monkeypatch
):
    """Same expressions, run by CasADi's virtual machine: same plan to rounding."""
    ref = planner.plan(paper_robot, TASK, method="pseudoinverse", dynamics=paper_dyn)
    monkeypatch.setattr(compiled, "COMPILER", "no-such-compiler-uvms")
    with pytest.warns(RuntimeWarning, match="C compiler 'no-such-compiler-uvms' not found"):
        p = planner.plan(paper_robot, TASK, method="pseudoinverse", dynamics=paper_dyn)
    for key in ("q", "w", "w_dot", "F"):
        a, b = getattr(p, key), getattr(ref, key)
        assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max()), key


def test_divergence_is_a_solver_error_naming_the_time(paper_robot, paper_dyn):
    """An explicit Euler step of 0.1 s against a 1e4 1/s feedback gain blows up."""
    # the interpreted implementation (benchmarks/closed_form.py) stopped at the same step
    with pytest.raises(SolverError, match=r"closed-form resolution diverged at t = 1\.000 s"):
        planner.plan(
            paper_robot,
            TASK,
            method="pseudoinverse",
            options={"kd": 9999.0, "substeps": 1, "timing": "waypoints"},
            dynamics=paper_dyn,
        )


def test_the_deadline_is_checked_inside_the_resolution(paper_robot, paper_dyn):
    with pytest.raises(PlanningTimeout, match=r"in the closed-form resolution at t = 0\.000 s"):
        planner.plan(
            paper_robot, TASK, method="pseudoinverse", dynamics=paper_dyn, time_budget=1e-9
        )


def test_the_deadline_is_checked_before_every_feedforward_block(paper_robot, paper_dyn):
    """``between_blocks`` runs before each block of FEEDFORWARD_BLOCK steps, so a deadline
    stops the feedforward within one block; the forces do not depend on it."""
    from planner.feedforward import FEEDFORWARD_BLOCK, feedforward_forces

    plan = planner.plan(paper_robot, TASK, method="pseudoinverse", dynamics=paper_dyn)
    args = (paper_robot, paper_dyn, plan.t, plan.q, plan.w, plan.w_dot)
    calls = []
    ff = feedforward_forces(*args, between_blocks=lambda: calls.append(1))
    N = len(plan.t) - 1
    assert len(calls) == -(-N // FEEDFORWARD_BLOCK) >= 2
    np.testing.assert_array_equal(ff.F, feedforward_forces(*args).F)

    def stop() -> None:
        if len(calls) >= 1:
            raise PlanningTimeout("stop")
        calls.append(1)

    calls.clear()
    with pytest.raises(PlanningTimeout):
        feedforward_forces(*args, between_blocks=stop)
    assert len(calls) == 1  # stopped before the second block


def test_compile_jobs_come_from_the_environment_or_the_cpu_count(monkeypatch):
    from models.errors import InvalidRequestError
    from problems.trajectory.compile import COMPILE_JOBS_ENV, compile_jobs

    monkeypatch.setenv(COMPILE_JOBS_ENV, "3")
    assert compile_jobs() == 3
    monkeypatch.delenv(COMPILE_JOBS_ENV)
    assert compile_jobs() >= 1
    for bad in ("0", "-2", "two"):
        monkeypatch.setenv(COMPILE_JOBS_ENV, bad)
        with pytest.raises(InvalidRequestError) as e:
            compile_jobs()
        assert e.value.field == COMPILE_JOBS_ENV

"""Tests of problems.TrajectoryNLP (multiple-shooting NLP) and its SolverCache.

Sizes: N = 40 intervals on the ramped square (12.5 s, h = 0.3125 s), paper-uvms, the
section 7.3 limits (the robot's), thrusters T1 and T5 (indices 0 and 4) failed at 6 s.
One build (compiled stage functions) is shared by the whole file through a session
cache in a temporary folder.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from models.errors import (
    InfeasibleProblemError,
    InvalidRequestError,
    PlanningTimeout,
    SolverError,
)
from problems.trajectory import NLPResult, NLPSettings, SolverCache, TrajectoryNLP, interval_masks

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

N = 40
FAULTS = [(0, 6.0), (4, 6.0)]
TOL = {
    "ee": 1e-3 + 1e-6,  # band half-width (default 1 mm) + solver tolerance [m]
    "bounds": 1e-6,  # actuator bounds [N, N m]
    "dynamics": 1e-2,  # |ID(q, w, a) - E F| at the nodes [N, N m] (rows scaled by ~1e3)
    "defect": 1e-6,  # trapezoidal defects [m, rad, m/s]
    "cache_hit": 1.0,  # seconds for a fresh build from the disk cache
}


@pytest.fixture(scope="module")
def nlp_cache(tmp_path_factory):
    return SolverCache(tmp_path_factory.mktemp("nlp-cache"))


@pytest.fixture(scope="module")
def nlp(paper_robot, nlp_cache):
    built = TrajectoryNLP.build(paper_robot, N, cache=nlp_cache)
    assert nlp_cache.wait_compiles(900)  # a miss compiles in the background: wait for it
    return built


@pytest.fixture(scope="module")
def request_data(paper_robot, nlp):
    from planner.tasks import load_task

    task = load_task("square", ramp=True)
    t = np.linspace(0.0, task.duration, N + 1)
    q0 = np.array(paper_robot.home_q)
    ee_ref = nlp.dynamics.ee_position(q0) + task.position(t)
    masks = interval_masks(paper_robot, FAULTS, t)
    return {"t": t, "ee_ref": ee_ref, "q0": q0, "masks": masks}


@pytest.fixture(scope="module")
def solved(nlp, request_data):
    d = request_data
    return nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"])


# ----------------------------------------------------------------------------- masks


def test_interval_masks_zero_on_every_interval_ending_after_the_fault(paper_robot):
    t = np.linspace(0.0, 10.0, 11)  # intervals [k, k+1)
    m = interval_masks(paper_robot, [(0, 6.0), ("T5", 6.5)], t)
    assert m.shape == (10, paper_robot.n_actuators)
    np.testing.assert_array_equal(m[:, 0], [1, 1, 1, 1, 1, 1, 0, 0, 0, 0])  # [6,7) onwards
    np.testing.assert_array_equal(m[:, 4], [1, 1, 1, 1, 1, 1, 0, 0, 0, 0])  # 6.5 in [6,7)
    assert m[:, [1, 2, 3, 5, 6, 7, 8, 9, 10]].min() == 1.0


# ----------------------------------------------------------------------------- the solve


def test_converges_with_faults_and_meets_every_constraint(paper_robot, nlp, request_data, solved):
    res, d, dyn = solved, request_data, nlp.dynamics
    assert res.success, res.status
    assert isinstance(res, NLPResult)
    assert res.t.shape == (N + 1,) and res.q.shape == (N + 1, 9) and res.F.shape == (N, 11)
    # end-effector band at every node
    assert np.max(np.abs(res.ee - d["ee_ref"])) <= TOL["ee"]
    # actuator bounds (node values and interval means)
    lim = paper_robot.actuator_limits
    for F in (res.F, res.F_nodes):
        assert np.all(F >= lim[:, 0] - TOL["bounds"])
        assert np.all(F <= lim[:, 1] + TOL["bounds"])
    # failed thrusters exactly zero from 6 s on (nodes at or after 6 s, intervals ending
    # after 6 s), and not zero before (they were useful)
    after = res.t >= 6.0
    assert np.all(res.F_nodes[after][:, [0, 4]] == 0.0)
    assert np.all(res.F[res.t[1:] > 6.0][:, [0, 4]] == 0.0)
    assert np.max(np.abs(res.F_nodes[res.t < 5.0][:, [0, 4]])) > 1.0
    # equations of motion at the nodes, checked independently with numpy
    E = paper_robot.allocation_matrix
    tau = dyn.inverse_dynamics(res.q, res.w, res.w_dot)
    assert np.max(np.abs(tau - res.F_nodes @ E.T)) < TOL["dynamics"]
    # trapezoidal integration defects
    h = res.t[1] - res.t[0]
    qd = dyn.qdot(res.q, res.w)
    dq = res.q[1:] - res.q[:-1] - 0.5 * h * (qd[1:] + qd[:-1])
    dw = res.w[1:] - res.w[:-1] - 0.5 * h * (res.w_dot[1:] + res.w_dot[:-1])
    assert max(np.max(np.abs(dq)), np.max(np.abs(dw))) < TOL["defect"]
    # start state, joint limits, roll/pitch bound
    np.testing.assert_allclose(res.q[0], d["q0"], atol=1e-12)
    np.testing.assert_allclose(res.w[0], 0.0, atol=1e-12)
    jl = paper_robot.joint_limits
    assert np.all(res.q[:, 6:] >= jl[:, 0]) and np.all(res.q[:, 6:] <= jl[:, 1])
    assert np.max(np.abs(res.q[:, 3:5])) <= np.radians(30.0) + 1e-9
    # objective terms reported separately, summing to the objective
    assert set(res.objective_terms) == {
        "acceleration",
        "jerk",
        "drag",
        "effort",
        "smoothness",
        "velocity",
    }
    assert all(v >= 0.0 for v in res.objective_terms.values())
    assert sum(res.objective_terms.values()) == pytest.approx(res.objective, rel=1e-9)
    assert res.constraint_violation < 1e-5
    assert res.diagnosis == ()


def test_uses_less_energy_and_vehicle_acceleration_than_pseudoinverse(
    paper_robot, request_data, solved
):
    """Same task, faults and limits. Measured (N = 40): effort 9.3e5 vs 5.9e6 N^2 s,
    vehicle acceleration integral 1.6 vs 2.9 m^2/s^3; the pseudoinverse plan also needs
    up to 6.6x the thrust limits, the NLP stays within them."""
    import planner
    from planner.metrics import plan_metrics

    task = planner.load_task("square", ramp=True)
    pinv = planner.plan(paper_robot, task, method="pseudoinverse", faults=FAULTS)
    res = solved
    m = plan_metrics(
        res.t,
        res.q,
        res.w,
        res.w_dot,
        res.F,
        res.ee,
        request_data["ee_ref"],
        paper_robot.actuator_limits,
        paper_robot.actuator_names,
    )
    assert m["effort_integral"] < 0.5 * pinv.metrics["effort_integral"]
    assert m["vehicle_acceleration_integral"] < 0.8 * pinv.metrics["vehicle_acceleration_integral"]
    assert m["thrust_peak_ratio_max"] <= 1.0 + 1e-9 < pinv.metrics["thrust_peak_ratio_max"]


def test_effort_weight_trades_effort_for_other_terms(nlp, request_data, solved):
    d = request_data
    heavy = nlp.solve(
        d["t"],
        d["ee_ref"],
        d["q0"],
        masks=d["masks"],
        warm_start=solved,
        settings=NLPSettings(weights={"effort": 10.0}),
    )
    assert heavy.success
    # more weight on effort -> less (unweighted) effort
    assert heavy.objective_terms["effort"] / 10.0 < solved.objective_terms["effort"]


def test_warm_start_takes_fewer_iterations_than_cold(nlp, request_data, solved):
    d = request_data
    dq = np.zeros(9)
    dq[[0, 1, 6]] = [0.005, -0.003, 0.004]
    q0 = d["q0"] + dq
    ee_ref = d["ee_ref"] + (nlp.dynamics.ee_position(q0) - d["ee_ref"][0])
    w0 = np.zeros(9)
    w0[0] = 0.01
    cold = nlp.solve(d["t"], ee_ref, q0, w0, masks=d["masks"])
    warm = nlp.solve(d["t"], ee_ref, q0, w0, masks=d["masks"], warm_start=solved)
    assert cold.success and warm.success
    assert warm.warm_start == "primal-dual" and cold.warm_start == "none"
    assert warm.iterations < cold.iterations
    # the problem is not convex: the two may end in different local optima, but the warm
    # start must not end in a worse one (measured: both 70.6, or warm 67.0 against cold
    # 70.6 after a change of rounding in the clearance rows)
    assert warm.objective <= 1.05 * cold.objective


def test_a_short_mumps_workspace_is_regrown_and_changes_nothing(
    nlp, request_data, solved, monkeypatch
):
    """``MUMPS_MEM_PERCENT`` trades IPOPT's default 1000 % of extra MUMPS workspace for
    fewer page faults; it is safe because a factorisation that runs short is redone with
    twice the percentage. At 1 % this request runs short several times (IPOPT ends at
    128 %): it must still end at the same optimum (the redone factorisations may differ in
    their last digits, so the iterations may differ by a few)."""
    import problems.trajectory.ipopt as ipopt_module

    monkeypatch.setattr(ipopt_module, "MUMPS_MEM_PERCENT", 1)
    assert ipopt_module.ipopt_options(NLPSettings())["mumps_mem_percent"] == 1
    d = request_data
    res = nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"])
    assert res.success
    assert res.objective == pytest.approx(solved.objective, rel=1e-6)
    assert np.max(np.abs(res.q - solved.q)) < 1e-4


def test_primal_warm_start_from_any_trajectory(nlp, request_data, solved):
    d = request_data
    src = {"t": solved.t, "q": solved.q, "w": solved.w, "w_dot": solved.w_dot, "F": solved.F}
    res = nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"], warm_start=src)
    assert res.success and res.warm_start == "primal"


def _rates(res):
    """|dF/dt| per interval [N/s], zero at the fault transition of T1 and T5."""
    h = res.t[1] - res.t[0]
    r = np.abs(np.diff(res.F_nodes, axis=0)) / h
    jump = np.diff(res.F_nodes[:, [0, 4]] == 0.0, axis=0)
    r[:, [0, 4]] = np.where(jump, 0.0, r[:, [0, 4]])
    return r


def test_rate_limits_are_respected_except_at_the_fault(paper_robot, nlp, request_data, solved):
    d = request_data
    # unconstrained peaks are 500-1300 N/s on the thrusters, 150-1300 N m/s on the joints
    rate = np.array([600.0] * 8 + [800.0, 300.0, 100.0])
    assert np.any(_rates(solved).max(axis=0) > rate * 1.2)  # the limits will bind
    res = nlp.solve(
        d["t"], d["ee_ref"], d["q0"], masks=d["masks"], rate_limits=rate, warm_start=solved
    )
    assert res.success
    assert np.all(_rates(res).max(axis=0) <= rate * (1 + 1e-6) + 1e-6)


def test_terminal_rest(nlp, request_data, solved):
    d = request_data
    res = nlp.solve(
        d["t"],
        d["ee_ref"],
        d["q0"],
        masks=d["masks"],
        warm_start=solved,
        settings=NLPSettings(terminal_rest=True),
    )
    assert res.success
    assert np.max(np.abs(res.w[-1])) < 1e-9 and np.max(np.abs(res.w_dot[-1])) < 1e-9


def test_initial_thrust_is_fixed_by_f_prev(paper_robot, nlp, request_data, solved):
    d = request_data
    F_prev = solved.F_nodes[0] + 5.0  # 5 N / N m off the optimum, inside the bounds
    res = nlp.solve(
        d["t"], d["ee_ref"], d["q0"], masks=d["masks"], warm_start=solved, F_prev=F_prev
    )
    assert res.success
    np.testing.assert_allclose(res.F_nodes[0], F_prev, atol=1e-9)


def _replay_error(robot, dyn, res, until: float, substeps: int = 20) -> float:
    """Max end-effector distance [m] between the plan and the continuous dynamics driven
    open loop by the plan's piecewise-linear thrust (RK4, ``substeps`` per interval)."""
    E = robot.allocation_matrix
    t, Fn = res.t, res.F_nodes
    h = t[1] - t[0]

    def F_at(s):
        k = min(int(s / h), len(t) - 2)
        th = s / h - k
        return (1 - th) * Fn[k] + th * Fn[k + 1]

    def f(x, F):
        return np.r_[dyn.qdot(x[:9], x[9:]), dyn.forward_dynamics(x[:9], x[9:], E @ F)]

    x, s, dt, err = np.r_[res.q[0], res.w[0]], 0.0, h / substeps, 0.0
    for k in range(round(until / h)):
        for _ in range(substeps):
            k1 = f(x, F_at(s))
            k2 = f(x + dt / 2 * k1, F_at(s + dt / 2))
            k3 = f(x + dt / 2 * k2, F_at(s + dt / 2))
            k4 = f(x + dt * k3, F_at(s + dt))
            x, s = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), s + dt
        err = max(err, float(np.max(np.abs(dyn.ee_position(x[:9]) - res.ee[k + 1]))))
    return err


def test_hermite_simpson_is_consistent_with_the_continuous_dynamics(
    paper_robot, nlp, nlp_cache, request_data, solved
):
    """Open-loop replay over the first 2.5 s (N = 40, h = 0.31 s). Measured: 0.1 mm for
    Hermite-Simpson, 9 mm for the trapezoidal scheme (second order)."""
    d = request_data
    hs = TrajectoryNLP.build(paper_robot, N, {"integrator": "hermite-simpson"}, cache=nlp_cache)
    res = hs.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"])
    assert res.success
    assert np.max(np.abs(res.ee - d["ee_ref"])) <= TOL["ee"]
    lim = paper_robot.actuator_limits
    assert np.all(res.F_nodes >= lim[:, 0] - TOL["bounds"])
    assert np.all(res.F_nodes <= lim[:, 1] + TOL["bounds"])
    assert np.all(res.F_nodes[res.t >= 6.0][:, [0, 4]] == 0.0)
    e_hs = _replay_error(paper_robot, nlp.dynamics, res, until=2.5)
    e_trap = _replay_error(paper_robot, nlp.dynamics, solved, until=2.5)
    assert e_hs < 1e-3
    assert e_hs < 0.1 * e_trap


# ----------------------------------------------------------------------------- failures


@pytest.mark.timing
def test_faults_without_authority_are_diagnosed_before_solving(paper_robot, nlp, request_data):
    d = request_data
    masks = interval_masks(paper_robot, [("T1", 3.0), ("T2", 3.0)], d["t"])  # both surge
    t0 = time.perf_counter()
    with pytest.raises(InfeasibleProblemError) as exc:
        nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=masks)
    assert time.perf_counter() - t0 < 1.0
    msg = str(exc.value)
    # the first interval that ends after 3 s starts at 2.8125 s
    assert "surge" in msg and "T1" in msg and "T2" in msg and "t = 2.812 s" in msg
    assert exc.value.field == "faults"


@pytest.mark.timing
def test_bounds_too_tight_give_a_diagnosis_not_a_hang(paper_robot, nlp, request_data):
    # IPOPT proves local infeasibility after ~160 iterations (the clearance rows lengthen
    # its restoration phase); 400 leaves room without letting a hang pass
    d = request_data
    lim = paper_robot.actuator_limits * 0.02  # 8 N horizontal, 4 N vertical, 1-4 N m joints
    t0 = time.perf_counter()
    with pytest.raises(InfeasibleProblemError) as exc:
        nlp.solve(
            d["t"],
            d["ee_ref"],
            d["q0"],
            masks=d["masks"],
            limits=lim,  # these are the limits themselves: no reserve below them
            settings=NLPSettings(max_iter=400, thrust_reserve=0.0, heading_band=math.inf),
        )
    assert time.perf_counter() - t0 < 30.0
    msg = str(exc.value)
    assert "t = " in msg and "request cannot be met" in msg and "Infeasible" in msg
    res = exc.value.result
    assert res.diagnosis and res.constraint_violation > 1e-4
    worst = res.diagnosis[0]
    assert worst.group in ("id", "ee", "defect_q", "defect_w")
    # the actuators at their bounds at that time are named (some thruster saturates)
    assert worst.saturated and any(s.startswith("T") for s in worst.saturated)
    assert exc.value.field == "actuator_limits"


def test_wall_time_limit_raises_planning_timeout(nlp, request_data):
    d = request_data
    with pytest.raises(PlanningTimeout) as exc:
        nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"], max_wall_time=0.02)
    assert exc.value.field == "max_wall_time"


def test_iteration_limit_gives_an_unsuccessful_result_or_a_solver_error(nlp, request_data, solved):
    d = request_data
    kw = {"masks": d["masks"], "settings": NLPSettings(weights={"effort": 3.0})}
    # feasible start (warm): an unsuccessful result
    res = nlp.solve(d["t"], d["ee_ref"], d["q0"], warm_start=solved, max_iter=0, **kw)
    assert res.iterations == 0 and not res.success
    assert res.status == "Maximum_Iterations_Exceeded" and res.constraint_violation < 1e-5
    # infeasible start (cold, 1 iteration): a SolverError naming the limit, not "infeasible"
    with pytest.raises(SolverError) as exc:
        nlp.solve(d["t"], d["ee_ref"], d["q0"], max_iter=1, **kw)
    assert exc.value.field == "max_iter" and not isinstance(exc.value, InfeasibleProblemError)


def test_a_solver_set_up_failure_is_a_solver_error_not_an_infeasible_request(
    nlp, request_data, monkeypatch
):
    """IPOPT refusing its options when it is made is not an infeasible request."""
    d = request_data
    base = nlp._ipopt_options
    bad = {"mu_strategy": "no-such-strategy"}
    monkeypatch.setattr(nlp, "_ipopt_options", lambda *a, **k: {**base(*a, **k), **bad})
    with pytest.raises(SolverError) as exc:
        nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"])
    assert not isinstance(exc.value, InfeasibleProblemError)
    assert exc.value.field == "solver" and "could not be set up" in str(exc.value)


def test_a_missing_hsl_library_names_the_linear_solver_setting(
    nlp, request_data, solved, monkeypatch
):
    """IPOPT loads the HSL library before its first iteration (its iteration count is
    then unset): a SolverError naming ``settings.linear_solver``, and the NLP keeps
    serving."""
    d = request_data
    monkeypatch.setenv("UVMS_PLANNER_HSLLIB", "/nonexistent/libhsl.so")
    with pytest.raises(SolverError) as exc:
        hsl = {"linear_solver": "ma27"}
        nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"], settings=hsl)
    assert not isinstance(exc.value, InfeasibleProblemError)
    assert exc.value.field == "settings.linear_solver"
    assert "/nonexistent/libhsl.so" in str(exc.value) and "'mumps'" in str(exc.value)
    with pytest.raises(InvalidRequestError) as bad:
        NLPSettings(linear_solver="pardiso")
    assert bad.value.field == "settings.linear_solver" and "ma57" in str(bad.value)
    # and the NLP keeps serving afterwards; evaluation time is part of IPOPT's time
    res = nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"], warm_start=solved)
    assert res.success and 0.0 < res.eval_time < res.ipopt_time


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"t": np.r_[0.0, np.cumsum(np.full(N, 0.3))] ** 1.01}, "t"),
        ({"ee_ref": np.zeros((N, 3))}, "ee_ref"),
        ({"ee_shift": 0.01}, "ee_ref"),
        ({"q0_joint": 3.1}, "q0[6]"),
        ({"masks": 0.5}, "masks"),
        ({"limits": np.zeros((11, 3))}, "limits"),
    ],
)
def test_invalid_requests_name_the_field(nlp, request_data, change, field):
    d = dict(request_data)
    if "ee_shift" in change:
        d["ee_ref"] = d["ee_ref"] + change.pop("ee_shift")
    if "q0_joint" in change:
        d["q0"] = d["q0"].copy()
        d["q0"][6] = change.pop("q0_joint")
    if "masks" in change:
        d["masks"] = d["masks"] * change.pop("masks")
    limits = change.pop("limits", None)
    d.update(change)
    with pytest.raises(InvalidRequestError) as exc:
        nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"], limits=limits)
    assert exc.value.field == field


def test_unknown_settings_and_options_are_rejected(paper_robot, nlp_cache):
    with pytest.raises(InvalidRequestError) as exc:
        NLPSettings.from_mapping({"tolerance": 1e-3})
    assert exc.value.field == "settings.tolerance"
    with pytest.raises(InvalidRequestError):
        TrajectoryNLP.build(paper_robot, N, {"integrator": "euler"}, cache=nlp_cache)
    with pytest.raises(InvalidRequestError):
        TrajectoryNLP.build(paper_robot, 1, cache=nlp_cache)


# ----------------------------------------------------------------------------- caching


def test_without_a_compiler_it_warns_once_and_runs_interpreted(
    paper_robot, nlp, request_data, tmp_path
):
    d = request_data
    with pytest.warns(RuntimeWarning, match="not found"):
        slow = TrajectoryNLP.build(
            paper_robot, N, {"compiler": "no-such-cc-uvms"}, cache=SolverCache(tmp_path)
        )
    assert not slow.compiled and nlp.compiled
    res = slow.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"])
    assert res.success
    ref = nlp.solve(d["t"], d["ee_ref"], d["q0"], masks=d["masks"])
    assert res.objective == pytest.approx(ref.objective, rel=1e-6)


@pytest.mark.timing
def test_second_build_in_process_is_a_memory_hit(paper_robot, nlp, nlp_cache):
    again = TrajectoryNLP.build(paper_robot, N, cache=nlp_cache)
    assert again.cache_hit == "memory" and again.build_time < 0.05


@pytest.mark.timing
def test_fresh_cache_object_loads_compiled_code_from_disk_fast(paper_robot, nlp, nlp_cache):
    fresh = SolverCache(nlp_cache.directory)  # same folder, empty memory
    other_n = TrajectoryNLP.build(paper_robot, N + 10, cache=fresh)  # other N: no recompile
    assert other_n.cache_hit == "disk"
    assert other_n.build_time < TOL["cache_hit"]
    assert other_n.compiled == nlp.compiled


@pytest.mark.timing
def test_second_process_does_not_pay_the_build(paper_robot, nlp, nlp_cache):
    code = (
        "import json, time, models\n"
        "from problems.trajectory import SolverCache, TrajectoryNLP\n"
        "r = models.load_robot('paper-uvms')\n"
        "t0 = time.perf_counter()\n"
        f"nlp = TrajectoryNLP.build(r, {N}, cache=SolverCache({str(nlp_cache.directory)!r}))\n"
        "print(json.dumps({'hit': nlp.cache_hit, 'time': time.perf_counter() - t0}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )
    info = json.loads(out.stdout.strip().splitlines()[-1])
    assert info["hit"] == "disk"
    assert info["time"] < TOL["cache_hit"]


def test_cache_key_covers_every_source_of_the_compiled_functions():
    """A change to any of these files alters the compiled stage functions, so it must
    change the cache key (a stale entry would silently solve the old dynamics)."""
    from problems.trajectory.build import code_sources

    names = {m.__name__ for m in code_sources()}
    assert {
        "problems.trajectory.transcription",
        "problems.trajectory.layout",
        "problems.trajectory.compile",
        "models.dynamics",
    } <= names
    # and the models modules the dynamics takes names from, transitively (the chain, the
    # Newton-Euler pass and what it takes from drag and hydrodynamics)
    assert {"models.kinematics", "models.newton_euler", "models.drag", "models.geometry"} <= names
    # every obstacle shape (their distances are rows of the NLP), not the declarations
    from models.environment import SHAPES

    assert {shape.__module__ for shape in SHAPES.values()} <= names
    assert "models.declared" not in names


def test_cache_keys_and_atomic_publication(tmp_path, monkeypatch):
    k1 = SolverCache.make_key({"robot": "a", "N": 1})
    assert k1 == SolverCache.make_key({"N": 1, "robot": "a"})  # order-independent
    assert k1 != SolverCache.make_key({"robot": "a", "N": 2})
    cache = SolverCache(tmp_path / "c")
    assert cache.entry(k1) is None

    def build(folder):
        (folder / "x.bin").write_bytes(b"123")
        return {"files": {"x": "x.bin"}}

    folder, meta = cache.publish(k1, build)
    assert (folder / "x.bin").read_bytes() == b"123" and meta["files"] == {"x": "x.bin"}
    # a second publisher of the same key keeps the first entry
    folder2, _ = cache.publish(k1, lambda f: {"files": {}})
    assert folder2 == folder and cache.entry(k1)[1]["files"] == {"x": "x.bin"}
    assert not [p for p in (tmp_path / "c").iterdir() if p.name.startswith(".")]
    # environment variable sets the default folder
    monkeypatch.setenv("UVMS_PLANNER_CACHE", str(tmp_path / "env"))
    assert SolverCache().directory == tmp_path / "env"
    # in-memory LRU
    small = SolverCache(tmp_path / "s", max_memory_entries=2)
    for i in range(3):
        small.put(str(i), i)
    assert small.get("0") is None and small.get("2") == 2


@pytest.mark.timing
def test_time_budget_honoured_under_concurrency():
    """Two plans of one cached NLP at once: the second's budget still holds (no lock wait)."""
    import threading

    import models
    import planner
    from models.errors import PlanningTimeout

    robot = models.load_robot("paper-uvms")
    dyn = models.Dynamics(robot)
    task = {"name": "square", "params": {"ramp": True}}
    kw = dict(
        method="udmp-nlp", faults=[(0, 6.0), (4, 6.0)], options={"intervals": 40}, dynamics=dyn
    )
    ref = planner.plan(robot, task, **kw)  # builds / loads the NLP
    out: dict = {}

    def run(i, budget):
        t0 = time.perf_counter()
        try:
            out[i] = planner.plan(robot, task, time_budget=budget, **kw)
        except PlanningTimeout as exc:
            out[i] = exc
        out[f"t{i}"] = time.perf_counter() - t0

    budget = 0.5 * ref.stats["ipopt_time"] + 0.05
    th = [
        threading.Thread(target=run, args=(0, None)),
        threading.Thread(target=run, args=(1, budget)),
    ]
    for x in th:
        x.start()
    for x in th:
        x.join()
    np.testing.assert_allclose(out[0].q, ref.q)  # an unhurried concurrent solve is unchanged
    assert out["t1"] < budget + 1.0  # s: the budgeted one stops near its budget

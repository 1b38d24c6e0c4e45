"""Closed-form planners: pseudoinverse identities, the UDMP split, drag gradient, feedforward."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from models.errors import InvalidRequestError, PlanFileError, UnknownNameError
from problems.allocation.closed_form import allocate_closed_form, weighted_pseudoinverse

FAULTS = [(0, 6.0), (4, 6.0)]  # T1 and T5 (same bracket) fail at 6 s, paper section 7.3


@pytest.fixture(scope="module")
def square_plans(paper_robot, paper_dyn):
    return {
        m: planner.plan(paper_robot, "square", method=m, faults=FAULTS, dynamics=paper_dyn)
        for m in ("pseudoinverse", "udmp-closed-form")
    }


def test_pseudoinverse_identities(paper_robot, paper_dyn):
    J = paper_dyn.ee_jacobian(paper_robot.home_q)
    Jp = weighted_pseudoinverse(J)
    np.testing.assert_allclose(J @ Jp, np.eye(3), atol=1e-10)
    np.testing.assert_allclose(Jp, np.linalg.pinv(J), atol=1e-10)
    np.testing.assert_allclose(weighted_pseudoinverse(J, np.ones(9)), np.linalg.pinv(J), atol=1e-10)
    # arm-only weights: the planar arm cannot move the end-effector sideways (rank 2)
    winv = np.r_[np.zeros(6), np.ones(3)]
    Jw = weighted_pseudoinverse(J, winv)
    assert np.all(Jw[:6] == 0.0)
    assert np.linalg.matrix_rank(J @ Jw, tol=1e-8) == 2
    assert np.all(np.isfinite(Jw))


@pytest.mark.slow
def test_plans_track_the_square(square_plans):
    pi, udmp = square_plans["pseudoinverse"], square_plans["udmp-closed-form"]
    # The pseudoinverse follows its own path, the raw square's corners with parabolic
    # blends on the task's clock: it starts at the raw square's corner, 1.9 cm from the
    # truncated series' start where the robot is (measured 2.5 cm at most in the first
    # second), then to 5 mm (measured 4.8 mm); that path is within 5.2 cm of the Fourier
    # square (error against the task reference).
    task = planner.load_task("square").anchored(pi.ee_ref[0])
    own = np.linalg.norm(pi.ee - task.with_corner_blends(0.5).position(pi.t), axis=1)
    assert own[0] == pytest.approx(0.0135 * np.sqrt(2), abs=1e-3)
    assert own[pi.t >= 1.0].max() < 0.005
    assert pi.metrics["reference_error_max"] == pytest.approx(own.max(), rel=1e-9)
    assert pi.metrics["ee_error_max"] < 0.06
    # UDMP tracks the truncated Fourier series itself to 4 cm (corner transients of the
    # task-space feedback where the arm cannot follow the high band sideways).
    assert udmp.metrics["ee_error_max"] < 0.05
    assert udmp.metrics["ee_error_rms"] < 0.02
    for p in square_plans.values():
        assert np.all(np.isfinite(p.q)) and np.all(np.isfinite(p.F))
        np.testing.assert_allclose(p.ee_ref[0], p.ee[0], atol=1e-9)  # anchored at the start


@pytest.mark.slow
def test_line_tracked_and_drag_gradient_reduces_drag(paper_robot, paper_dyn):
    pi = planner.plan(paper_robot, "line", method="pseudoinverse", dynamics=paper_dyn)
    dm = planner.plan(
        paper_robot, "line", method="pseudoinverse", options={"drag_gain": 10.0}, dynamics=paper_dyn
    )
    udmp = planner.plan(paper_robot, "line", method="udmp-closed-form", dynamics=paper_dyn)
    for p in (pi, dm):
        assert p.metrics["ee_error_max"] < 0.005  # m, over a 10 m line
    # UDMP restricts the vehicle, the arm takes more of the line: measured 5.7 mm
    assert udmp.metrics["ee_error_max"] < 0.01
    # Paper section 6: drag minimisation lowers the total drag. Measured: 1274 -> 1155 N s
    # (PI + null-space gradient), 1262 N s for UDMP with its default gain.
    assert dm.metrics["drag_norm_integral"] < 0.95 * pi.metrics["drag_norm_integral"]
    assert udmp.metrics["drag_norm_integral"] < pi.metrics["drag_norm_integral"]
    # the null-space term changes the joint motion, not the end-effector path
    assert np.abs(dm.q[:, 6:] - pi.q[:, 6:]).max() > 0.02
    assert np.abs(dm.ee - pi.ee).max() < 0.005


def _vehicle_high_band(p) -> float:
    """Share of the vehicle's x-y motion above the first harmonic (one period)."""
    x = p.q[:-1, 0:2] - p.q[:-1, 0:2].mean(axis=0)
    spectrum = np.abs(np.fft.rfft(x, axis=0)) ** 2  # bin r = harmonic r
    return float(spectrum[2:].sum() / spectrum.sum())


def test_case2_keeps_high_band_out_of_the_vehicle(paper_robot, paper_dyn, square_plans):
    """Case II gives the high band to the arm. The paper's planar arm cannot move the
    end-effector sideways, so that part is routed to the vehicle (documented); still the
    vehicle's high-band share must be well below the pseudoinverse's. Measured: 4.2 %
    (Case II) vs 11.5 % (pseudoinverse)."""
    p = planner.plan(
        paper_robot, "square", method="udmp-closed-form", options={"case": 2}, dynamics=paper_dyn
    )
    pi = square_plans["pseudoinverse"]
    assert _vehicle_high_band(p) < 0.5 * _vehicle_high_band(pi)
    assert p.metrics["ee_error_max"] < 0.05


def test_feedforward_faults_exactly_zero(square_plans):
    for p in square_plans.values():
        after = p.t[:-1] >= 6.0
        assert np.all(p.F[after][:, [0, 4]] == 0.0)
        assert np.abs(p.F[~after][:, 0]).max() > 1.0  # it was used before the fault


def test_allocation_reproduces_tau_when_possible(paper_robot):
    E = paper_robot.allocation_matrix
    rng = np.random.default_rng(0)
    tau = rng.normal(size=9) * 100
    mask = np.ones(11)
    mask[[0, 4]] = 0
    F, unmet = allocate_closed_form(E, tau, mask)
    assert np.all(F[[0, 4]] == 0.0)
    np.testing.assert_allclose(E @ F, tau, atol=1e-8)
    assert np.abs(unmet).max() < 1e-8


def test_baseline_reports_limit_violations(square_plans):
    pi = square_plans["pseudoinverse"]
    assert pi.metrics["thrust_peak_ratio_max"] > 1.0
    assert pi.metrics["time_over_limits"] > 0.0
    assert pi.metrics["actuators_over_limits"]


def test_plan_save_load_roundtrip(square_plans, tmp_path):
    p = square_plans["udmp-closed-form"]
    path = tmp_path / "plan.npz"
    p.save(path)
    back = planner.Plan.load(path)
    np.testing.assert_array_equal(back.q, p.q)
    np.testing.assert_array_equal(back.F, p.F)
    assert back.metrics == p.metrics and back.method == p.method
    assert back.faults == ((0, 6.0), (4, 6.0))


def test_plan_file_errors(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(PlanFileError, match="not a readable plan file"):
        planner.Plan.load(bad)
    other = tmp_path / "other.npz"
    np.savez(other, meta=np.array('{"format": "uvms-planner/plan/99"}'), t=np.zeros(2))
    with pytest.raises(PlanFileError, match="not supported"):
        planner.Plan.load(other)
    with pytest.raises(PlanFileError, match="no such plan file"):
        planner.Plan.load(tmp_path / "missing.npz")


def test_bad_requests(paper_robot):
    with pytest.raises(UnknownNameError, match="pseudoinverse"):
        planner.plan(paper_robot, "square", method="magic")
    with pytest.raises(InvalidRequestError, match=r"options\.gain"):
        planner.plan(paper_robot, "square", options={"gain": 1})
    with pytest.raises(InvalidRequestError, match=r"options\.case"):
        planner.plan(paper_robot, "square", options={"case": 3})
    with pytest.raises(InvalidRequestError, match=r"start_state\.q"):
        planner.plan(paper_robot, "square", start_state={"q": [0.0] * 4})


def test_cli_plan(tmp_path, capsys):
    from planner.cli import main

    out = tmp_path / "p.npz"
    assert main(["plan", "--method", "pseudoinverse", "--task", "line", "--out", str(out)]) == 0
    assert "task error max" in capsys.readouterr().out
    assert planner.Plan.load(out).method == "pseudoinverse"
    assert main(["plan", "--method", "pseudoinverse", "--fault", "T9@1"]) == 2
    assert "T9" in capsys.readouterr().err


@pytest.mark.slow
def test_udmp_nlp_through_plan(paper_robot, paper_dyn, tmp_path):
    """``planner.plan(method="udmp-nlp")`` returns a feasible Plan (small N for CI)."""
    task = {"name": "square", "params": {"ramp": True}}
    p = planner.plan(
        paper_robot,
        task,
        method="udmp-nlp",
        faults=FAULTS,
        options={"intervals": 40},
        dynamics=paper_dyn,
    )
    assert p.method == "udmp-nlp" and p.stats["success"]
    lim = paper_robot.actuator_limits
    assert np.all(p.F >= lim[:, 0] - 1e-6) and np.all(p.F <= lim[:, 1] + 1e-6)
    after = p.t[1:] > 6.0
    assert np.all(p.F[after][:, [0, 4]] == 0.0)
    assert p.metrics["time_over_limits"] == 0.0
    assert p.metrics["ee_error_max"] < 2e-3  # 1 mm box per axis
    pi = planner.plan(paper_robot, task, method="pseudoinverse", faults=FAULTS, dynamics=paper_dyn)
    # measured: effort 0.93e6 vs 5.9e6 N^2 s; peak vehicle acceleration 0.83 vs 2.9 m/s^2
    assert p.metrics["effort_integral"] < 0.5 * pi.metrics["effort_integral"]
    assert p.metrics["vehicle_peak_acceleration"] < pi.metrics["vehicle_peak_acceleration"]
    p.save(tmp_path / "nlp.npz")
    assert planner.Plan.load(tmp_path / "nlp.npz").stats["iterations"] == p.stats["iterations"]
    with pytest.raises(InvalidRequestError, match=r"options\.intervals"):
        planner.plan(paper_robot, task, method="udmp-nlp", options={"intervals": 1})


def test_off_grid_fault_zero_from_fault_time(paper_robot, paper_dyn):
    """A fault between grid nodes: no force on the interval that contains it, nor after."""
    p = planner.plan(
        paper_robot, "line", method="pseudoinverse", faults=[("T2", 6.01)], dynamics=paper_dyn
    )
    ends_after = p.t[1:] > 6.01
    assert np.all(p.F[ends_after, 1] == 0.0)
    assert np.abs(p.F[~ends_after, 1]).max() > 1.0


@pytest.mark.timing
def test_nlp_refuses_a_velocity_jump_quickly(paper_robot, paper_dyn):
    import time

    from models.errors import InfeasibleProblemError

    t0 = time.perf_counter()
    with pytest.raises(InfeasibleProblemError, match="ramp"):
        planner.plan(
            paper_robot,
            "square",
            method="udmp-nlp",
            dynamics=paper_dyn,
            options={"catch_up_window": 0.0},  # no start transient allowed
        )
    assert time.perf_counter() - t0 < 5.0  # refused before any IPOPT run


def test_too_short_task_is_a_request_error(paper_robot):
    task = {"waypoints": {"t": [0.0, 1e-9], "p": [[0, 0, 0], [0, 0, 1e-9]]}}
    with pytest.raises(InvalidRequestError, match=r"task"):
        planner.plan(paper_robot, task, method="pseudoinverse")

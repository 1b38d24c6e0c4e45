"""Modal analysis (models.modal): the decoupling, and weights that restrict the vehicle."""

from __future__ import annotations

import numpy as np
import pytest

import models
import planner
from problems.allocation.closed_form import weighted_pseudoinverse

#: The paper's stated natural frequencies (section 3.3): vehicle 0.15 Hz, arm 10x faster.
PAPER_HZ = {"vehicle_frequency_hz": 0.15, "arm_frequency_hz": 1.5}
TOL = {"decoupling": 1e-9}  # relative, P^T M P = I and P^T K P = diag(omega^2)


@pytest.fixture(scope="module")
def analyses(paper_robot, paper_dyn):
    return {
        "computed": models.modal_analysis(paper_robot, dynamics=paper_dyn),
        "paper": models.modal_analysis(paper_robot, dynamics=paper_dyn, **PAPER_HZ),
    }


def test_modes_decouple_mass_and_stiffness(analyses):
    m = analyses["computed"]
    P, M, K = m.mode_shapes, m.mass, m.stiffness
    np.testing.assert_allclose(P.T @ M @ P, np.eye(len(M)), atol=TOL["decoupling"])
    scale = np.abs(K).max()
    np.testing.assert_allclose(P.T @ K @ P / scale, np.diag(m.frequencies**2) / scale, atol=1e-9)


@pytest.mark.parametrize("which", ["computed", "paper"])
def test_weights_restrict_the_vehicle_relative_to_the_arm(which, analyses, paper_robot, paper_dyn):
    """Paper section 3.3: the dynamics-based method "restricts the motion of the heavy
    subsystem and allows greater motion of the lighter subsystem". Every weight of the
    vehicle's coordinates the low band uses (translations, yaw) exceeds every joint's, and
    the low band's weighted pseudoinverse moves the vehicle less than Moore-Penrose for an
    end-effector motion in the arm's plane (x, z); with the paper's frequencies the arm
    takes most of it. Vehicle shares along x, measured: Moore-Penrose 0.81, computed
    frequencies 0.62, the paper's 0.35; the former damping-ratio weights 0.85."""
    m = analyses[which]
    h = m.weights
    assert h[[0, 1, 2, 5]].min() > h[6:].max()
    J = paper_dyn.ee_jacobian(paper_robot.home_q)
    usable = np.ones(paper_robot.n_dof, bool)
    usable[3:5] = False  # udmp-closed-form's lock_roll_pitch (default)

    def vehicle_share(weights: np.ndarray, axis: int) -> float:
        qd = weighted_pseudoinverse(J, np.where(usable, 1.0 / weights, 0.0))[:, axis]
        return float(J[axis, :6] @ qd[:6])  # of a unit end-effector velocity

    for axis in (0, 2):
        ours = vehicle_share(h, axis)
        assert ours < vehicle_share(np.ones_like(h), axis)
        assert which == "computed" or ours < 0.5
    # the former weights moved the vehicle more than Moore-Penrose along x
    assert vehicle_share(m.damping_weights, 0) > vehicle_share(np.ones_like(h), 0)


def test_bandwidth_ratio_scales_the_subsystems(analyses):
    """Inside a subsystem the weights are the damping ratios over the subsystem's geometric
    mean; the vehicle's are scaled by the arm-to-vehicle frequency ratio (10 with the
    paper's)."""
    for m in analyses.values():
        zeta = m.coordinate_damping_ratio
        f_vehicle, f_arm = m.weight_frequencies_hz
        arm, vehicle = zeta[6:], zeta[:6]
        np.testing.assert_allclose(m.weights[6:], arm / np.prod(arm) ** (1 / 3), rtol=1e-12)
        expected = (f_arm / f_vehicle) * vehicle / np.prod(vehicle) ** (1 / 6)
        np.testing.assert_allclose(m.weights[:6], expected, rtol=1e-12)
    assert analyses["paper"].weight_frequencies_hz == (0.15, 1.5)
    assert np.prod(analyses["paper"].weights[:6]) ** (1 / 6) == pytest.approx(10.0)


@pytest.mark.slow
def test_udmp_reports_its_weights_and_keeps_the_former_ones_as_an_option(paper_robot, paper_dyn):
    task = {"name": "square", "params": {"ramp": True}}
    new = planner.plan(
        paper_robot, task, method="udmp-closed-form", options=PAPER_HZ, dynamics=paper_dyn
    )
    old = planner.plan(
        paper_robot,
        task,
        method="udmp-closed-form",
        options={"weights": "damping-ratio"},
        dynamics=paper_dyn,
    )
    assert new.stats["weights_basis"] == "bandwidth"
    assert new.stats["weight_frequencies_hz"] == [0.15, 1.5]
    weights = np.array(new.stats["weights"])
    assert weights[[0, 1, 2, 5]].min() > weights[6:].max()
    assert old.stats["weights"][6] > old.stats["weights"][0]  # J1 above surge
    # with the vehicle restricted, the vehicle travels less in x-y over the lap
    travel = [np.abs(np.diff(p.q[:, :2], axis=0)).sum() for p in (new, old)]
    assert travel[0] < travel[1]

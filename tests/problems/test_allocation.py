"""Tests of the allocation QP and the closed-form allocation (paper eqs. 28-29, 33-35)."""

from __future__ import annotations

import dataclasses
import importlib.util

import numpy as np
import pytest

from models.errors import InvalidRequestError, SolverError, UnknownNameError
from problems.allocation import AllocationQP, AllocationResult, available_backends
from problems.allocation.closed_form import (
    allocate_closed_form,
    saturation_gradient,
    saturation_potential,
    saturation_weights,
    weighted_pseudoinverse,
)

# Tolerances, in one place.
TOL = {
    "pinv": 1e-10,  # pseudoinverse identities (exact arithmetic up to rounding)
    "qp_vs_closed_form_rel": 1e-6,  # |F_qp - F_cf| / |F_cf| with no bound active
    "backend_vs_osqp": 5e-3,  # [N] max force difference, OSQP at eps = 1e-5
    "balance": 1e-9,  # E F + unmet = tau, relative to |tau|
    "fd_rel": 1e-6,  # saturation gradient vs central differences
    "kkt_rel": 1e-3,  # KKT stationarity, relative to |R F|
}

SLACK_BACKENDS = [b for b in ("osqp", "daqp", "quadprog", "proxsuite") if b in available_backends()]
ALL_BACKENDS = [*SLACK_BACKENDS, "closed-form"]
# through qpsolvers.solve_problem: the exact (active-set) solvers, and every one installed
QPSOLVERS_EXACT = [b for b in ("qpsolvers:quadprog", "qpsolvers:daqp") if b in available_backends()]
QPSOLVERS_ALL = [b for b in available_backends() if b.startswith("qpsolvers:")]


def make_vehicle(n_joints: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Allocation matrix and limits of an 8-thruster vehicle with ``n_joints`` motors.

    Sizes: ``E`` is (6 + n_joints) x (8 + n_joints) -- 9 x 11 by default; limits are
    (8 + n_joints, 2). Thrusters (position r [m], direction d):
    0-1 side horizontal at y = +-1.25 along x, 2-3 front/rear lateral at x = +-1.75
    along y, 4-5 side vertical at y = +-0.75 along z, 6-7 front/rear vertical at
    x = +-1.25 along z. Force rows ``d``, moment rows ``r x d``, identity for the
    joints. Limits of the paper's section 7.3: +-400 N horizontal, +-200 N vertical,
    +-200, +-100, +-50 N m for the joints.
    """
    r = np.array(
        [
            [0.0, 1.25, 0.0],
            [0.0, -1.25, 0.0],
            [1.75, 0.0, 0.0],
            [-1.75, 0.0, 0.0],
            [0.0, 0.75, 0.0],
            [0.0, -0.75, 0.0],
            [1.25, 0.0, 0.0],
            [-1.25, 0.0, 0.0],
        ]
    )
    d = np.array([[1.0, 0, 0]] * 2 + [[0, 1.0, 0]] * 2 + [[0, 0, 1.0]] * 4)
    m, p = 6 + n_joints, 8 + n_joints
    E = np.zeros((m, p))
    E[:3, :8] = d.T
    E[3:6, :8] = np.cross(r, d).T
    E[6:, 8:] = np.eye(n_joints)
    joint_lim = [200.0, 100.0, 50.0, 50.0, 50.0, 50.0][:n_joints]
    limits = np.array([[-400.0, 400.0]] * 4 + [[-200.0, 200.0]] * 4 + [[-j, j] for j in joint_lim])
    return E, limits


@pytest.fixture
def vehicle() -> tuple[np.ndarray, np.ndarray]:
    return make_vehicle()


def assert_inside(F: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """Bounds hold exactly (no tolerance)."""
    assert np.all(F >= lo), (F - lo).min()
    assert np.all(F <= hi), (F - hi).max()


# --------------------------------------------------------------------------- closed form


def test_allocation_matrix_fixture_has_full_row_rank(vehicle):
    E, _ = vehicle
    assert E.shape == (9, 11)
    assert np.linalg.matrix_rank(E) == 9
    # Yaw from the side thrusters: r x d = (0, y, 0) x (1, 0, 0) = (0, 0, -y).
    np.testing.assert_allclose(E[3:6, 0], [0.0, 0.0, -1.25])


def test_weighted_pseudoinverse_identity_weights_is_moore_penrose():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(6, 9))
    np.testing.assert_allclose(weighted_pseudoinverse(A), np.linalg.pinv(A), atol=TOL["pinv"])
    np.testing.assert_allclose(
        weighted_pseudoinverse(A, np.ones(9)), np.linalg.pinv(A), atol=TOL["pinv"]
    )


def test_weighted_pseudoinverse_matches_formula_and_full_matrix_form():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(5, 8))
    w_inv = rng.uniform(0.2, 3.0, size=8)
    W_inv = np.diag(w_inv)
    expected = W_inv @ A.T @ np.linalg.inv(A @ W_inv @ A.T)
    np.testing.assert_allclose(weighted_pseudoinverse(A, w_inv), expected, atol=TOL["pinv"])
    np.testing.assert_allclose(weighted_pseudoinverse(A, W_inv), expected, atol=TOL["pinv"])


def test_weighted_pseudoinverse_rank_deficient_is_finite_and_a_generalised_inverse():
    rng = np.random.default_rng(2)
    A = rng.normal(size=(4, 7))
    A[3] = 2.0 * A[1]  # rank 3: A W^-1 A^T is singular
    w_inv = rng.uniform(0.5, 2.0, size=7)
    X = weighted_pseudoinverse(A, w_inv)
    assert np.all(np.isfinite(X))
    np.testing.assert_allclose(A @ X @ A, A, atol=TOL["pinv"])  # Penrose condition 1
    np.testing.assert_allclose(weighted_pseudoinverse(A), np.linalg.pinv(A), atol=TOL["pinv"])


def test_weighted_pseudoinverse_zero_weight_rows_are_exactly_zero(vehicle):
    E, _ = vehicle
    w_inv = np.ones(11)
    w_inv[[0, 4]] = 0.0
    X = weighted_pseudoinverse(E, w_inv)
    assert np.all(X[[0, 4]] == 0.0)


def test_allocate_closed_form_faults_and_unmet(vehicle):
    E, _ = vehicle
    tau = np.array([50.0, -30.0, 20.0, 5.0, -8.0, 12.0, 10.0, 5.0, 2.0])
    mask = np.ones(11)
    mask[[0, 4]] = 0.0
    F, unmet = allocate_closed_form(E, tau, mask)
    assert F[0] == 0.0 and F[4] == 0.0
    np.testing.assert_allclose(unmet, 0.0, atol=1e-10)  # still reachable with 6 thrusters
    # Both surge thrusters failed: surge has no authority; the rest is met.
    mask2 = np.ones(11)
    mask2[[0, 1]] = 0.0
    F2, unmet2 = allocate_closed_form(E, tau, mask2)
    np.testing.assert_allclose(unmet2, [50.0, 0, 0, 0, 0, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(E @ F2 + unmet2, tau, atol=1e-9)
    # Batch form and weights: a heavier actuator carries less.
    Fb, _ = allocate_closed_form(E, np.stack([tau, 2 * tau]), weights=np.r_[4.0, np.ones(10)])
    np.testing.assert_allclose(Fb[1], 2 * Fb[0], rtol=1e-12)
    F_eq, _ = allocate_closed_form(E, tau)
    assert abs(Fb[0, 0]) < abs(F_eq[0])


def test_allocate_closed_form_rejects_fractional_mask(vehicle):
    E, _ = vehicle
    with pytest.raises(InvalidRequestError) as e:
        allocate_closed_form(E, np.zeros(9), mask=np.full(11, 0.5))
    assert e.value.field == "mask"


# --------------------------------------------------------------------------- saturation


def test_saturation_gradient_matches_finite_differences_of_H():
    rng = np.random.default_rng(3)
    limits = np.array([[-400.0, 400.0], [-50.0, 150.0], [0.0, 10.0]])
    C = np.array([1.0, 2.5, 0.3])
    for _ in range(20):
        F = rng.uniform(limits[:, 0], limits[:, 1]) * 0.98 + 0.01 * limits.sum(axis=1)
        g = saturation_gradient(F, limits, C)
        for i in range(3):
            h = 1e-6 * (limits[i, 1] - limits[i, 0])
            e = np.zeros(3)
            e[i] = h
            fd = (
                saturation_potential(F + e, limits, C).sum()
                - saturation_potential(F - e, limits, C).sum()
            ) / (2 * h)
            assert abs(g[i] - fd) <= TOL["fd_rel"] * max(abs(fd), 1e-12) + 1e-12


def test_saturation_gradient_is_not_the_ocr_eq34_with_squared_range():
    # Eq. (34) as printed has (b - a)^2; the derivative of eq. (33) has (b - a).
    limits = np.array([[-400.0, 400.0]])
    F = np.array([250.0])
    a, b = limits[0]
    printed = (b - a) ** 2 * (2 * F - a - b) / ((b - F) ** 2 * (F - a) ** 2)
    g = saturation_gradient(F, limits)
    np.testing.assert_allclose(g * (b - a), printed, rtol=1e-12)


def test_saturation_weights_one_at_mid_range_and_infinite_at_limits():
    limits = np.array([[-400.0, 400.0], [-50.0, 150.0]])
    assert np.all(saturation_weights(limits.mean(axis=1), limits) == 1.0)
    prev = 1.0
    for frac in (0.6, 0.9, 0.99, 0.999, 0.99999, 0.999999999):
        F = limits[:, 0] + frac * (limits[:, 1] - limits[:, 0])
        h = saturation_weights(F, limits)
        assert np.all(h > prev)  # grows monotonically towards the limit
        prev = h.min()
    assert prev > 1e9  # ~ 1 / distance^2 near a limit
    assert np.all(np.isinf(saturation_weights(limits[:, 1], limits)))
    assert np.all(np.isinf(saturation_weights(limits[:, 0], limits)))
    # W_F^-1 = 1/hbar is 0 at a limit: a valid W_inv for the pseudoinverse.
    assert np.all(1.0 / saturation_weights(limits[:, 1], limits) == 0.0)


def test_saturation_weights_departing_is_one():
    limits = np.array([[-100.0, 100.0], [-100.0, 100.0]])
    F_prev = np.array([80.0, 80.0])
    g_prev = saturation_gradient(F_prev, limits)
    F = np.array([70.0, 90.0])  # the first departs, the second approaches
    h = saturation_weights(F, limits, previous_grad=g_prev)
    assert h[0] == 1.0
    assert h[1] == pytest.approx(1.0 + abs(saturation_gradient(F, limits)[1]))


# --------------------------------------------------------------------------- the QP


def small_taus(E: np.ndarray, limits: np.ndarray, n: int, seed: int) -> np.ndarray:
    """Random demands whose closed-form forces stay below 30 % of every limit."""
    rng = np.random.default_rng(seed)
    X = np.linalg.pinv(E)
    out = []
    while len(out) < n:
        tau = rng.normal(size=E.shape[0]) * 60.0
        if np.all(np.abs(X @ tau) < 0.3 * limits[:, 1]):
            out.append(tau)
    return np.array(out)


@pytest.mark.parametrize("backend", SLACK_BACKENDS)
def test_qp_agrees_with_closed_form_when_no_bound_active(vehicle, backend):
    E, limits = vehicle
    rng = np.random.default_rng(4)
    w = rng.uniform(0.5, 2.0, size=11)  # R = W
    opts = {"polishing": True} if backend == "osqp" else None
    sw = 1e10 if backend == "proxsuite" else None  # proxsuite: closer to the equality
    qp = AllocationQP(E, limits, weights=w, backend=backend, backend_options=opts, slack_weight=sw)
    mask = np.ones(11)
    mask[[1, 6]] = 0.0
    for k, tau in enumerate(small_taus(E, limits, 10, seed=5)):
        mk = mask if k % 2 else None
        F_cf, _ = allocate_closed_form(E, tau, mk, w)
        r = qp.solve(tau, mask=mk)
        assert r.active_bounds.size == 0
        assert not r.saturated
        rel = np.abs(r.F - F_cf).max() / np.abs(F_cf).max()
        assert rel < TOL["qp_vs_closed_form_rel"], (backend, rel)


# qpsolvers:osqp (ADMM, rebuilt every step) warns when it stops unsolved; the QP falls
# back to the clipped closed form then, which is what this test checks
@pytest.mark.filterwarnings("ignore:OSQP exited with status:UserWarning")
@pytest.mark.filterwarnings("ignore:The default value of raise_error:PendingDeprecationWarning")
@pytest.mark.parametrize("mode", ["slack", "scale"])
@pytest.mark.parametrize("backend", [*ALL_BACKENDS, *QPSOLVERS_ALL])
def test_never_outside_a_bound_on_infeasible_demands(vehicle, backend, mode):
    E, limits = vehicle
    rng = np.random.default_rng(6)
    qp = AllocationQP(E, limits, backend=backend, mode=mode)
    for _ in range(25):
        tau = rng.normal(size=9) * np.r_[900, 900, 900, 600, 600, 600, 300, 150, 80]
        mask = (rng.uniform(size=11) > 0.2).astype(float)
        r = qp.solve(tau, mask=mask)
        lo = np.where(mask == 1, limits[:, 0], 0.0)
        hi = np.where(mask == 1, limits[:, 1], 0.0)
        assert_inside(r.F, lo, hi)
        assert np.all(r.F[mask == 0] == 0.0)  # failed actuators exactly zero
        np.testing.assert_allclose(
            r.tau_achieved + r.unmet, tau, atol=TOL["balance"] * np.abs(tau).max()
        )
        np.testing.assert_array_equal(r.tau_achieved, E @ r.F)
        assert 0.0 <= r.scale <= 1.0


@pytest.mark.parametrize("backend", SLACK_BACKENDS)
def test_slack_reports_unreachable_surge(vehicle, backend):
    """Surge 1500 N with two +-400 N surge thrusters: 700 N unmet, the rest met."""
    E, limits = vehicle
    tau = np.array([1500.0, -30.0, 20.0, 5.0, -8.0, 12.0, 10.0, 5.0, 2.0])
    r = AllocationQP(E, limits, backend=backend).solve(tau)
    expected = np.zeros(9)
    expected[0] = 700.0
    np.testing.assert_allclose(r.unmet, expected, atol=1e-2)
    np.testing.assert_allclose(r.F[:2], [400.0, 400.0], atol=1e-3)
    assert r.saturated and set(r.active_bounds) == {0, 1}
    assert r.is_optimal()


@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_scale_mode_keeps_direction(vehicle, backend):
    """Scale mode: alpha = 800/1500 for the same demand, E F parallel to tau."""
    E, limits = vehicle
    tau = np.array([1500.0, -30.0, 20.0, 5.0, -8.0, 12.0, 10.0, 5.0, 2.0])
    qp = AllocationQP(E, limits, backend=backend, mode="scale")
    r = qp.solve(tau)
    ach = r.tau_achieved
    cos = ach @ tau / (np.linalg.norm(ach) * np.linalg.norm(tau))
    if backend == "closed-form":
        # Scaling the unbounded pseudoinverse keeps the direction exactly, but its
        # limiting actuator differs from the QP's optimum.
        assert cos > 1 - 1e-12
        return
    assert cos > 1 - 1e-9
    # proxsuite works with slack weight 1e4, so alpha overshoots by ~1e-3 (the
    # excess is in ``unmet``); the others use 1e8 or its limit.
    tol = 1e-3 if backend == "proxsuite" else 1e-5
    assert r.scale == pytest.approx(800.0 / 1500.0, abs=tol)
    # A reachable demand is met in full (alpha = 1).
    small = tau / 10.0
    r2 = qp.solve(small)
    assert r2.scale == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(r2.unmet, 0.0, atol=1e-2 if backend == "proxsuite" else 1e-5)


def test_scale_mode_sheds_only_the_part_without_authority(vehicle):
    """Both surge thrusters failed: surge is unmet, the other components are met."""
    E, limits = vehicle
    tau = np.array([100.0, -30.0, 20.0, 5.0, -8.0, 12.0, 10.0, 5.0, 2.0])
    mask = np.ones(11)
    mask[[0, 1]] = 0.0
    r = AllocationQP(E, limits, backend="daqp", mode="scale").solve(tau, mask=mask)
    np.testing.assert_allclose(r.unmet, np.r_[100.0, np.zeros(8)], atol=1e-4)


@pytest.mark.parametrize("mode", ["slack", "scale"])
@pytest.mark.parametrize("backend", [*(b for b in SLACK_BACKENDS if b != "osqp"), *QPSOLVERS_EXACT])
def test_each_backend_agrees_with_osqp(vehicle, backend, mode):
    E, limits = vehicle
    rng = np.random.default_rng(7)
    if backend == "proxsuite":  # compare like with like: both at slack weight 1e4, no limit step
        sw, opts = 1e4, {"refine": False}
    else:
        sw, opts = 1e8, None
    ref = AllocationQP(E, limits, backend="osqp", slack_weight=sw, mode=mode, backend_options=opts)
    qp = AllocationQP(E, limits, backend=backend, slack_weight=sw, mode=mode)
    for k in range(20):
        scale = 100.0 if k < 10 else 700.0  # half reachable, half saturating
        tau = rng.normal(size=9) * scale
        mask = np.ones(11)
        if k % 3 == 0:
            mask[[0, 4]] = 0.0
        a, b = ref.solve(tau, mask=mask), qp.solve(tau, mask=mask)
        assert np.abs(a.F - b.F).max() < TOL["backend_vs_osqp"], (k, np.abs(a.F - b.F).max())


@pytest.mark.parametrize("backend", QPSOLVERS_EXACT)
def test_qpsolvers_backend_agrees_with_direct_and_closed_form_when_no_bound_active(
    vehicle, backend
):
    """``qpsolvers:<name>`` = the closed form = every direct backend, no bound active."""
    E, limits = vehicle
    rng = np.random.default_rng(11)
    w = rng.uniform(0.5, 2.0, size=11)
    qp = AllocationQP(E, limits, weights=w, backend=backend)
    direct = {b: AllocationQP(E, limits, weights=w, backend=b) for b in SLACK_BACKENDS}
    mask = np.ones(11)
    mask[[2, 7]] = 0.0
    for k, tau in enumerate(small_taus(E, limits, 10, seed=12)):
        mk = mask if k % 2 else None
        F_cf, _ = allocate_closed_form(E, tau, mk, w)
        r = qp.solve(tau, mask=mk)
        assert r.is_optimal() and r.backend == backend
        assert r.active_bounds.size == 0 and not r.saturated
        scale = np.abs(F_cf).max()
        assert np.abs(r.F - F_cf).max() / scale < TOL["qp_vs_closed_form_rel"], backend
        for name, ref in direct.items():
            F_ref = ref.solve(tau, mask=mk).F
            # proxsuite sits at slack weight 1e4 by default: its own 1e-4 equality error
            tol = 1e-3 if name == "proxsuite" else 2 * TOL["qp_vs_closed_form_rel"]
            assert np.abs(r.F - F_ref).max() / scale < tol, (backend, name)


def test_qpsolvers_backends_are_listed_and_unknown_ones_named(vehicle):
    import qpsolvers

    E, limits = vehicle
    listed = available_backends()
    for solver in qpsolvers.available_solvers:
        assert f"qpsolvers:{solver}" in listed
    with pytest.raises(UnknownNameError) as e:
        AllocationQP(E, limits, backend="qpsolvers:no-such-solver")
    assert e.value.field == "backend" and "no-such-solver" in e.value.message
    for solver in qpsolvers.available_solvers:
        assert f"qpsolvers:{solver}" in e.value.message


def test_closed_form_backend_flags_clipping(vehicle):
    E, limits = vehicle
    qp = AllocationQP(E, limits, backend="closed-form")
    r = qp.solve(np.r_[1500.0, np.zeros(8)])
    assert r.status == "clipped" and not r.is_optimal()
    assert r.clipped == pytest.approx(350.0)  # the pseudoinverse asks 750 N of each
    assert_inside(r.F, limits[:, 0], limits[:, 1])
    assert qp.solve(np.r_[100.0, np.zeros(8)]).status == "optimal"


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_rate_limits_respected(vehicle, backend):
    E, limits = vehicle
    rate = np.r_[np.full(8, 500.0), np.full(3, 300.0)]  # [N/s], [N m/s]
    dt = 0.02
    qp = AllocationQP(E, limits, backend=backend, rate_limits=rate, dt=dt)
    t = np.arange(200) * dt
    tau = np.zeros((200, 9))
    tau[:, 0] = np.where(t > 1.0, 600.0, 0.0)  # a step in surge
    tau[:, 5] = 300.0 * np.sin(2 * np.pi * 0.5 * t)
    traj = qp.solve_trajectory(tau, F0=np.zeros(11))
    dF = np.diff(np.vstack([np.zeros(11), traj.F]), axis=0)
    assert np.all(np.abs(dF) <= rate * dt * (1 + 1e-12) + 1e-12)
    # Right after the step the surge thrusters ramp at exactly the rate limit.
    k = int(np.argmax(t > 1.0))
    np.testing.assert_allclose(dF[k, :2], rate[:2] * dt, rtol=1e-6)
    assert np.abs(traj.unmet[k, 0]) > 500.0  # the step cannot be met at once
    np.testing.assert_allclose(traj.unmet[-1], 0.0, atol=1e-2)  # met once ramped up


def test_limits_win_over_rate_window(vehicle):
    E, limits = vehicle
    qp = AllocationQP(E, limits, backend="daqp", rate_limits=10.0, dt=0.1)
    F_prev = np.zeros(11)
    F_prev[0] = 380.0
    tight = limits.copy()
    tight[0] = [-300.0, 300.0]  # the rate window [379, 381] lies above the new limit
    r = qp.solve(np.zeros(9), F_prev=F_prev, limits=tight)
    assert r.F[0] == 300.0


def test_rate_limits_need_dt(vehicle):
    E, limits = vehicle
    qp = AllocationQP(E, limits, rate_limits=100.0)
    with pytest.raises(InvalidRequestError) as e:
        qp.solve(np.zeros(9), F_prev=np.zeros(11))
    assert e.value.field == "dt"


@pytest.mark.parametrize("backend", ["osqp", "daqp"])
def test_warm_start_reduces_iterations(vehicle, backend):
    E, limits = vehicle
    t = np.arange(300) * 0.02
    amp = np.array([500.0, 300.0, 250.0, 60.0, 80.0, 150.0, 120.0, 60.0, 30.0])
    tau = amp * np.sin(2 * np.pi * np.linspace(0.07, 0.37, 9) * t[:, None] + 0.3)
    masks = np.ones((300, 11))
    masks[150:, [0, 4]] = 0.0
    warm = AllocationQP(E, limits, backend=backend).solve_trajectory(tau, masks)
    cold_qp = AllocationQP(E, limits, backend=backend)
    cold = 0
    for k in range(300):
        cold_qp.reset()
        cold += cold_qp.solve(tau[k], mask=masks[k]).iterations
    assert warm.iterations.sum() < 0.95 * cold, (warm.iterations.sum(), cold)
    assert warm.all_optimal()


@pytest.mark.parametrize("backend", ["daqp", "quadprog"])
def test_kkt_conditions(vehicle, backend):
    """Box-QP KKT of f(F) = 1/2 F'RF + rho/2 |tau - E F|^2 (the slack eliminated).

    The gradient ``g = R F - rho E^T unmet`` must vanish on free actuators, be <= 0 at
    an upper bound and >= 0 at a lower bound. (OSQP returns the rho -> inf limit on its
    active set, checked against daqp in ``test_each_backend_agrees_with_osqp``.)
    """
    E, limits = vehicle
    rng = np.random.default_rng(8)
    w = rng.uniform(0.5, 2.0, size=11)
    qp = AllocationQP(E, limits, weights=w, backend=backend)
    n_active = 0
    for _ in range(10):
        tau = rng.normal(size=9) * 600.0
        r = qp.solve(tau)
        g = w * r.F - qp.rho * E.T @ r.unmet
        scale = np.abs(w * r.F).max() + 1.0
        at_hi = r.F >= limits[:, 1] - 1e-6
        at_lo = r.F <= limits[:, 0] + 1e-6
        free = ~(at_hi | at_lo)
        assert np.all(np.abs(g[free]) <= TOL["kkt_rel"] * scale)
        assert np.all(g[at_hi] <= TOL["kkt_rel"] * scale)
        assert np.all(g[at_lo] >= -TOL["kkt_rel"] * scale)
        n_active += int(at_hi.sum() + at_lo.sum())
    assert n_active > 5  # the demands do hit bounds


def test_solve_trajectory_matches_step_by_step(vehicle):
    E, limits = vehicle
    rng = np.random.default_rng(9)
    tau = np.cumsum(rng.normal(size=(50, 9)) * 40.0, axis=0)
    masks = np.ones((50, 11))
    masks[25:, 3] = 0.0
    traj = AllocationQP(E, limits, backend="daqp").solve_trajectory(tau, masks)
    qp = AllocationQP(E, limits, backend="daqp")
    F = np.array([qp.solve(tau[k], mask=masks[k]).F for k in range(50)])
    assert traj.F.shape == (50, 11) and traj.unmet.shape == (50, 9)
    np.testing.assert_allclose(traj.F, F, atol=1e-9)
    np.testing.assert_allclose(traj.tau_achieved + traj.unmet, tau, atol=1e-9)
    assert np.all(traj.F[25:, 3] == 0.0)
    assert traj.stats["steps"] == 50 and traj.stats["median_us"] > 0.0


def test_result_is_frozen_and_read_only(vehicle):
    E, limits = vehicle
    r = AllocationQP(E, limits).solve(np.ones(9))
    assert isinstance(r, AllocationResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.status = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        r.F[0] = 1.0
    assert r.solve_time > 0.0 and r.backend == "osqp"


def test_unknown_backend_lists_available(vehicle):
    E, limits = vehicle
    with pytest.raises(UnknownNameError) as e:
        AllocationQP(E, limits, backend="gurobi")
    assert e.value.field == "backend"
    for name in ("osqp", "daqp", "quadprog", "closed-form"):
        assert name in e.value.message
    with pytest.raises(UnknownNameError):
        AllocationQP(E, limits, mode="lexicographic")


def test_missing_backend_package_says_pip_install(vehicle, monkeypatch):
    E, limits = vehicle
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "daqp" else real(n, *a)
    )
    with pytest.raises(SolverError) as e:
        AllocationQP(E, limits, backend="daqp")
    assert "pip install daqp" in e.value.message
    assert "daqp" not in available_backends()


def test_input_validation(vehicle):
    E, limits = vehicle
    bad = limits.copy()
    bad[3] = [10.0, -10.0]
    with pytest.raises(InvalidRequestError) as e:
        AllocationQP(E, bad)
    assert e.value.field == "limits[3]"
    with pytest.raises(InvalidRequestError) as e:
        AllocationQP(E, limits, weights=-np.ones(11))
    assert e.value.field == "weights"
    qp = AllocationQP(E, limits)
    with pytest.raises(InvalidRequestError) as e:
        qp.solve(np.ones(8))
    assert e.value.field == "tau"
    with pytest.raises(InvalidRequestError) as e:
        qp.solve(np.r_[np.nan, np.ones(8)])
    assert e.value.field == "tau"
    with pytest.raises(InvalidRequestError) as e:
        qp.solve(np.ones(9), mask=np.full(11, 0.5))
    assert e.value.field == "mask"


@pytest.mark.skipif("proxsuite" in available_backends(), reason="proxsuite is installed")
def test_proxsuite_missing_is_a_solver_error(vehicle):
    E, limits = vehicle
    with pytest.raises(SolverError, match="pip install proxsuite"):
        AllocationQP(E, limits, backend="proxsuite")


def test_osqp_direct_and_public_wrapper_paths_agree(vehicle):
    """The backend calls OSQP's compiled solver directly when it can; the public
    ``update``/``solve`` path must give the same forces."""
    E, limits = vehicle
    rng = np.random.default_rng(10)
    fast = AllocationQP(E, limits, backend="osqp")
    slow = AllocationQP(E, limits, backend="osqp")
    assert fast._backend._ext is not None  # osqp 1.x exposes the compiled solver
    slow._backend._ext = None
    for k in range(10):
        tau = rng.normal(size=9) * (100.0 if k < 5 else 700.0)
        a, b = fast.solve(tau), slow.solve(tau)
        np.testing.assert_array_equal(a.F, b.F)
        assert a.iterations == b.iterations


def test_bounded_backend_is_an_installed_bounded_solver():
    import importlib.util

    from problems.allocation import available_backends, bounded_backend

    name = bounded_backend()
    assert name in available_backends()
    assert name == ("daqp" if importlib.util.find_spec("daqp") else "osqp")

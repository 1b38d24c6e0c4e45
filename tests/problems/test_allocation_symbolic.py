"""The SX closed forms (``problems.allocation.symbolic``) against the numpy ones and numpy's SVD."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from problems.allocation.closed_form import (
    saturation_gradient,
    saturation_weights,
    weighted_pseudoinverse,
)
from problems.allocation.symbolic import (
    damped_pseudoinverse_sx,
    saturation_weights_sx,
    weighted_pseudoinverse_sx,
)

TOL = {
    "pinv_rel": 1e-12,  # vs numpy's SVD, relative to the largest entry
    "normal_equations_rel": 1e-11,  # damping 0.01 .. 1 against singular values up to ~5
}


def _pinv_function(m: int, p: int, damped_by_normal_equations: bool = False) -> ca.Function:
    A = ca.SX.sym("A", m, p)
    w = ca.SX.sym("w_inv", p)
    lam = ca.SX.sym("damping")
    build = damped_pseudoinverse_sx if damped_by_normal_equations else weighted_pseudoinverse_sx
    return ca.Function("pinv", [A, w, lam], [build(A, w, lam)])


def _matrices(rng: np.random.Generator, m: int, p: int, count: int):
    """Dense random, rank-deficient, clustered singular values, and zero weights."""
    for k in range(count):
        A = rng.normal(size=(m, p))
        if k % 4 == 1:
            A = rng.normal(size=(m, m - 2)) @ rng.normal(size=(m - 2, p))
        elif k % 4 == 2:
            U, _, Vt = np.linalg.svd(A, full_matrices=False)
            A = (U * (2.0 + 1e-9 * rng.normal(size=m))) @ Vt
        w = rng.uniform(0.05, 1.0, p)
        if k % 4 == 3:
            w[rng.choice(p, 2, replace=False)] = 0.0
        yield A, w


@pytest.mark.parametrize("shape", [(3, 9), (6, 8), (9, 11)])
@pytest.mark.slow
def test_jacobi_pseudoinverse_matches_numpy_svd(shape):
    """Truncated (damping 0) and damped, with numpy's rank cut-off, to rounding."""
    rng = np.random.default_rng(1)
    fn = _pinv_function(*shape)
    worst = 0.0
    for A, w in _matrices(rng, *shape, 80):
        for damping in (0.0, 0.1):
            ref = weighted_pseudoinverse(A, w, damping=damping)
            got = np.asarray(fn(A, w, damping))
            worst = max(worst, np.abs(got - ref).max() / max(1.0, np.abs(ref).max()))
    assert worst < TOL["pinv_rel"]


def test_rank_deficient_truncation_gives_no_force_along_missing_directions():
    """Two thrusters of one axis failed: the x-force has no actuator, and the truncated
    pseudoinverse must give zero there instead of 1 / sigma ~ 1e16."""
    E = np.zeros((3, 4))
    E[0, :2] = 1.0
    E[1, 2] = E[2, 3] = 1.0
    w = np.array([0.0, 0.0, 1.0, 0.5])  # both x thrusters failed
    X = np.asarray(ca.Function("f", [], [weighted_pseudoinverse_sx(E, ca.DM(w))])()["o0"])
    np.testing.assert_allclose(X, weighted_pseudoinverse(E, w), atol=1e-15)
    assert np.all(X[:, 0] == 0.0)


@pytest.mark.slow
def test_structural_zeros_skip_rotations_but_not_accuracy():
    """A block-diagonal allocation matrix (thrusters, joint motors) rotates within blocks."""
    rng = np.random.default_rng(2)
    E = np.zeros((9, 11))
    E[:6, :8] = rng.normal(size=(6, 8))
    E[6:, 8:] = np.eye(3)
    w, A = ca.SX.sym("w", 11), ca.SX.sym("A", 9, 11)
    dense = ca.Function("d", [A, w], [weighted_pseudoinverse_sx(A, w)])
    sparse = ca.Function("s", [w], [weighted_pseudoinverse_sx(E, w)])
    assert sparse.n_instructions() < 0.5 * dense.n_instructions()
    wi = rng.uniform(0.1, 1.0, 11)
    np.testing.assert_allclose(np.asarray(sparse(wi)), weighted_pseudoinverse(E, wi), atol=1e-13)


@pytest.mark.parametrize("damping", [0.01, 0.1, 1.0])
def test_normal_equations_match_the_damped_svd(damping):
    rng = np.random.default_rng(3)
    fn = _pinv_function(3, 9, damped_by_normal_equations=True)
    worst = 0.0
    for A, w in _matrices(rng, 3, 9, 80):
        ref = weighted_pseudoinverse(A, w, damping=damping)
        got = np.asarray(fn(A, w, damping))
        worst = max(worst, np.abs(got - ref).max() / max(1.0, np.abs(ref).max()))
    assert worst < TOL["normal_equations_rel"]


def test_saturation_weights_match_eqs_33_to_35():
    """First interval (no previous gradient: every actuator approaching) and later ones."""
    rng = np.random.default_rng(4)
    p = 6
    limits = np.column_stack([-rng.uniform(50, 400, p), rng.uniform(50, 400, p)])
    span = limits[:, 1] - limits[:, 0]
    F_s, lim_s, prev_s = ca.SX.sym("F", p), ca.SX.sym("lim", p, 2), ca.SX.sym("prev", p)
    fn = ca.Function("sat", [F_s, lim_s, prev_s], list(saturation_weights_sx(F_s, lim_s, prev_s)))
    prev = None
    for _ in range(50):
        F = rng.uniform(-1.5, 1.5, p) * limits[:, 1]  # also beyond the limits
        Fc = np.clip(F, limits[:, 0] + 0.005 * span, limits[:, 1] - 0.005 * span)
        ref = saturation_weights(Fc, limits, previous_grad=prev)
        got, g = fn(F, limits, np.zeros(p) if prev is None else np.abs(prev))
        np.testing.assert_array_equal(np.asarray(got).ravel(), ref)
        g_ref = np.abs(saturation_gradient(Fc, limits))
        np.testing.assert_array_equal(np.asarray(g).ravel(), g_ref)
        prev = saturation_gradient(Fc, limits)

"""The shifted primal-dual start (problems/trajectory/warm_start.py): a previous
result's multipliers moved onto another grid in time."""

from __future__ import annotations

import numpy as np


def test_shifted_multipliers_are_the_previous_ones_where_the_grids_agree():
    """On its own grid a result's multipliers come back unchanged; on the second half of
    it (same step) they are its second half."""
    from types import SimpleNamespace

    from problems.trajectory.layout import NLPLayout
    from problems.trajectory.warm_start import shift_duals

    old = NLPLayout(9, 11, 8, False, True, n_clear=3)
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 2.0, old.N + 1)
    prev = SimpleNamespace(t=t, lam_x=rng.normal(size=old.n_z), lam_g=rng.normal(size=old.n_g))
    lam_x, lam_g = shift_duals(old, prev, old, t)
    for name in ("q", "w", "a", "f"):
        np.testing.assert_allclose(lam_x[old.node_index(name)], prev.lam_x[old.node_index(name)])
    for name in ("id", "ee", "clear"):
        np.testing.assert_allclose(lam_g[old.node_rows(name)], prev.lam_g[old.node_rows(name)])
    for name in ("defect_q", "defect_w", "rate"):
        rows = old.interval_rows(name)
        np.testing.assert_allclose(lam_g[rows], prev.lam_g[rows])
    half = NLPLayout(9, 11, 4, False, True, n_clear=3)
    lam_x, lam_g = shift_duals(old, prev, half, t[4:])
    np.testing.assert_allclose(lam_g[half.node_rows("id")], prev.lam_g[old.node_rows("id")][4:])
    np.testing.assert_allclose(
        lam_g[half.interval_rows("defect_q")], prev.lam_g[old.interval_rows("defect_q")][4:]
    )

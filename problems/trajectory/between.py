"""The clearance rows between the nodes, and the repair of a plan that dips below them.

The NLP imposes its clearance rows at the nodes. The path an executive flies between two
nodes, the cubic Hermite interpolant of ``q`` with the rates ``q' = B(q) w`` (what the
plan check samples, ``planner/between_nodes.py``), can dip below a row where a body moves
fast along a surface it touches at both nodes. Measured: on the helix with T3 failed and
a seabed 0.3 m below the task (``tests/planner/test_safety.py``), link 2 went 2.1 mm into
the seabed's 5 cm clearance between the nodes at 11.25 and 11.4 s, with the row active at
both; the plan check allows 1 mm.

After a successful solve, :func:`between_lift` evaluates the rows of the bodies against
the environment (the seabed and the obstacles, :func:`models.geometry.is_environment_pair`)
at :data:`FRACTIONS` of the intervals where such a row is within :data:`NEAR` of its
bound at both nodes; where one dips more than :data:`DIP_TOL` below the lower of its two
node bounds, both node bounds are raised by the dip plus :data:`DIP_TOL` (node 0 is the
fixed start: only the other; a later round adds what still dips below the request's
bounds), and the solve is warm-started from its own result,
primal-dual, at most :data:`MAX_ROUNDS` times (:meth:`problems.TrajectoryNLP.solve`;
``NLPResult.between_rounds`` counts them, its iterations include theirs). Those rows are
exact at their sample points (a plane's or a sphere's distance); the rows of a link
against the hull or another link are a conservative bound instead (models.geometry:
below the exact clearance by the largest dip between two samples), which already keeps
a margin between the nodes (13 mm on the same helix from the kinematic guess), so they
are not measured, and a request without a seabed or obstacles costs nothing here.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from models.geometry import is_environment_pair

if TYPE_CHECKING:
    from models.dynamics import Dynamics
    from problems.trajectory.bounds import Bounds
    from problems.trajectory.built import BuiltNLP
    from problems.trajectory.inputs import Request

__all__ = [
    "DIP_TOL",
    "FRACTIONS",
    "MAX_ROUNDS",
    "NEAR",
    "between_lift",
    "hermite_interior",
]

#: Where inside every interval the rows are evaluated (shares of the step).
FRACTIONS = (0.25, 0.5, 0.75)
#: A dip [m] below a row's bound between two nodes that is left as it is (the plan check
#: allows 1 mm).
DIP_TOL = 5e-4
#: Largest number of repair solves after the first.
MAX_ROUNDS = 3
#: Intervals where a row is further [m] from its bound at either node are not measured
#: (the bodies move a few centimetres per interval on the named tasks).
NEAR = 0.05


def hermite_interior(
    dyn: Dynamics, t: np.ndarray, q: np.ndarray, w: np.ndarray, fractions=FRACTIONS
) -> np.ndarray:
    """(N, len(fractions), n): the cubic Hermite interpolant of ``q`` (N+1, n) with rates
    ``B(q) w`` at ``t_k + s h_k`` for every interval ``k`` and share ``s``."""
    B = np.asarray(dyn.velocity_transform(q))  # (N+1, n, n)
    qd = np.einsum("kij,kj->ki", B, w)  # (N+1, n)
    h = np.diff(t)[:, None, None]  # (N, 1, 1)
    s = np.asarray(fractions, dtype=float)[None, :, None]  # (1, S, 1)
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    q0, q1 = q[:-1, None, :], q[1:, None, :]
    d0, d1 = qd[:-1, None, :], qd[1:, None, :]
    return h00 * q0 + h10 * h * d0 + h01 * q1 + h11 * h * d1


def between_lift(core: BuiltNLP, req: Request, bounds: Bounds, z: np.ndarray) -> np.ndarray | None:
    """(N+1, n_clear) how much further [m] to raise each node's clearance rows (above
    what ``z`` was solved with) so that the path between the nodes keeps ``bounds`` (the
    request's; module docstring), or None when no row of a body against the environment
    dips more than :data:`DIP_TOL` below them."""
    lay, collision = core.layout, core.collision
    if collision is None or not lay.n_clear:
        return None
    cols = np.flatnonzero([is_environment_pair(name) for name in collision.names])
    if cols.size == 0:
        return None
    q, w = z[lay.node_index("q")], z[lay.node_index("w")]
    lb = bounds.lbg[lay.node_rows("clear")][:, cols]  # (N+1, m)
    rows = np.asarray(collision.clearance(q, req.env, fine=False))[:, cols]
    near = (rows - lb < NEAR).any(axis=1)
    k = np.flatnonzero(near[:-1] & near[1:])  # intervals (nodes k, k+1) to measure
    if k.size == 0:
        return None
    inner = hermite_interior(core.dyn, req.t, q, w)[k]  # (K, S, n)
    K, S, n = inner.shape
    c = np.asarray(collision.clearance(inner.reshape(K * S, n), req.env, fine=False))
    lowest = c[:, cols].reshape(K, S, cols.size).min(axis=1)  # (K, m)
    dip = np.minimum(lb[k], lb[k + 1]) - lowest
    amount = np.where(dip > DIP_TOL, dip + DIP_TOL, 0.0)
    if not amount.any():
        return None
    lift = np.zeros((lay.N + 1, lay.n_clear))
    for node in (k, k + 1):
        lift[node[:, None], cols[None, :]] = np.maximum(lift[node[:, None], cols[None, :]], amount)
    lift[0] = 0.0  # the start is fixed
    return lift

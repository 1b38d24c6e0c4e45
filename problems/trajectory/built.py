"""What a build of the trajectory NLP produces, kept in the solver cache per (robot, N,
options): the assembled NLP, its layout and scalings, and a pool of idle IPOPT
instances."""

from __future__ import annotations

import threading
from collections import OrderedDict

import casadi as ca
import numpy as np

from models.dynamics import Dynamics
from models.geometry import CollisionModel
from models.modal import modal_analysis
from models.robot import Robot
from problems.trajectory.assembly import AssembledNLP, Block, assemble, make_ipopt
from problems.trajectory.layout import NLPLayout
from problems.trajectory.options import NLPOptions

__all__ = ["BuiltNLP"]

_MAX_SOLVERS = 6  # distinct IPOPT settings whose idle instances are kept per built NLP


class BuiltNLP:
    """The assembled NLP of one robot and horizon, ready to solve.

    Attributes
    ----------
    robot, dyn, layout, options
        What it was built for.
    nlp
        The :class:`~problems.trajectory.assembly.AssembledNLP`.
    compiled
        True if the stage functions run as compiled C code.
    meta
        The cache entry's metadata (build times, instruction counts, ...).
    collision
        The :class:`models.geometry.CollisionModel` of the clearance rows, or None.
    D_ref
        (n,) drag of each coordinate moving alone at 0.5 m/s or rad/s, home pose [N, N m].
    omega
        (n,) bandwidth per coordinate [rad/s] (vehicle, then arm, from the modal analysis).
    layout_key
        Identifies the layout (a warm start must come from the same one).
    """

    def __init__(
        self,
        robot: Robot,
        dyn: Dynamics,
        layout: NLPLayout,
        options: NLPOptions,
        functions: dict[str, ca.Function],
        compiled: bool,
        meta: dict,
        collision: CollisionModel | None = None,
    ) -> None:
        self.robot = robot
        self.dyn = dyn
        self.layout = layout
        self.options = options
        self.compiled = compiled
        self.meta = meta
        self.collision = collision
        blocks = [
            Block(
                functions["node_value"],
                functions["node_jac"],
                functions["node_hess"],
                layout.node_block_index(),
                layout.node_row0(),
                layout.node_weights(),
            ),
            Block(
                functions["interval_value"],
                functions["interval_jac"],
                functions["interval_hess"],
                layout.interval_block_index(),
                layout.interval_row0(),
            ),
        ]
        self.nlp: AssembledNLP = assemble(layout.n_z, layout.n_p, layout.n_g, blocks)
        # drag normalisation: |D_i| of a motion of coordinate i alone at 0.5 m/s or rad/s
        q_home = np.asarray(robot.home_q, dtype=float)
        self.D_ref = np.array(
            [
                max(abs(float(dyn.drag_vector(q_home, 0.5 * np.eye(robot.n_dof)[i])[i])), 1e-6)
                for i in range(robot.n_dof)
            ]
        )
        modal = modal_analysis(robot)
        self.omega = np.full(robot.n_dof, modal.arm_frequency)
        self.omega[:6] = modal.vehicle_frequency
        self.lock = threading.Lock()
        self._solvers: OrderedDict[tuple, list[ca.Function]] = OrderedDict()  # idle
        self.layout_key = f"{meta.get('key', '')}:{layout.N}"

    def checkout(self, ipopt_options: dict) -> tuple[tuple, ca.Function]:
        """An idle IPOPT instance for these options (made in milliseconds if none is idle).

        Instances are not shared between concurrent solves: each solve checks one out and
        :meth:`checkin` returns it, so requests to one built NLP solve in parallel (IPOPT
        releases the GIL) and the lock is held only for this bookkeeping.
        """
        key = tuple(sorted(ipopt_options.items()))
        with self.lock:
            idle = self._solvers.get(key)
            if idle:
                self._solvers.move_to_end(key)
                return key, idle.pop()
        return key, make_ipopt(self.nlp, ipopt_options)

    def checkin(self, key: tuple, solver: ca.Function) -> None:
        """Return an instance from :meth:`checkout` to the idle pool."""
        with self.lock:
            self._solvers.setdefault(key, []).append(solver)
            self._solvers.move_to_end(key)
            while len(self._solvers) > _MAX_SOLVERS:
                self._solvers.popitem(last=False)

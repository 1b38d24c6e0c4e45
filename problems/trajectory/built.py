"""What a build of the trajectory NLP produces, kept in the solver cache per (robot, N,
options): the assembled NLP, its layout and scalings, and a pool of idle IPOPT
instances.

The assembled NLP and its pool form an *engine*. A build served by interpreted Functions
while they compile in the background (:mod:`problems.trajectory.stage_functions`) gets a
new engine from the compiled ones when they arrive; a solve in flight finishes on the
engine it started with, whose instances are then dropped.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from models.build_cache import BuildCache
from models.dynamics import Dynamics
from models.geometry import CollisionModel
from models.modal import modal_analysis
from models.robot import Robot
from problems.trajectory.assembly import AssembledNLP, Block, assemble, make_ipopt
from problems.trajectory.layout import NLPLayout
from problems.trajectory.options import NLPOptions

if TYPE_CHECKING:
    from problems.trajectory.stage_functions import StageFunctions

__all__ = ["BuiltNLP", "Engine"]

_MAX_SOLVERS = 6  # distinct IPOPT settings whose idle instances are kept per engine


@dataclass(eq=False)
class Engine:
    """An assembled NLP and its idle IPOPT instances per option set (an LRU of pools:
    a ``deque``'s ``append`` and ``pop`` are atomic, so checking out takes no lock)."""

    nlp: AssembledNLP
    compiled: bool
    pools: BuildCache[deque] = field(default_factory=lambda: BuildCache(_MAX_SOLVERS))


class BuiltNLP:
    """The assembled NLP of one robot and horizon, ready to solve.

    Attributes
    ----------
    robot, dyn, layout, options
        What it was built for.
    nlp
        The :class:`~problems.trajectory.assembly.AssembledNLP` of the current engine.
    compiled
        True if the stage functions run as compiled C code (False while they compile in
        the background).
    stage
        The :class:`~problems.trajectory.stage_functions.StageFunctions` it runs.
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
        stage: StageFunctions,
        collision: CollisionModel | None = None,
    ) -> None:
        self.robot = robot
        self.dyn = dyn
        self.layout = layout
        self.options = options
        self.stage = stage
        self.collision = collision
        functions, compiled, generation = stage.snapshot()
        self._engine = self._assemble(functions, compiled)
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
        self.layout_key = f"{stage.key}:{layout.N}"
        if not compiled:
            stage.subscribe(self._compiled_arrived, generation)

    @property
    def nlp(self) -> AssembledNLP:
        return self._engine.nlp

    @property
    def compiled(self) -> bool:
        return self._engine.compiled

    @property
    def meta(self) -> dict:
        return self.stage.meta

    def _assemble(self, functions: dict[str, ca.Function], compiled: bool) -> Engine:
        layout = self.layout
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
        return Engine(assemble(layout.n_z, layout.n_p, layout.n_g, blocks), compiled)

    def _compiled_arrived(self, stage: StageFunctions) -> None:
        """The background compile finished: a new engine from the compiled Functions."""
        functions, compiled, _ = stage.snapshot()
        self._engine = self._assemble(functions, compiled)

    def checkout(self, ipopt_options: dict) -> tuple[Engine, tuple, ca.Function]:
        """``(engine, key, instance)``: an idle IPOPT instance for these options of the
        current engine (made in milliseconds if none is idle).

        Instances are not shared between concurrent solves: each solve checks one out and
        :meth:`checkin` returns it, so requests to one built NLP solve in parallel (IPOPT
        releases the GIL).
        """
        engine = self._engine
        key = tuple(sorted(ipopt_options.items()))
        try:
            return engine, key, engine.pools.get(key, deque).pop()
        except IndexError:
            return engine, key, make_ipopt(engine.nlp, ipopt_options)

    def checkin(self, engine: Engine, key: tuple, solver: ca.Function) -> None:
        """Return an instance from :meth:`checkout` to its engine's idle pool (dropped with
        that engine once a newer one serves)."""
        if engine is self._engine:
            engine.pools.get(key, deque).append(solver)

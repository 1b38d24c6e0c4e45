"""``TrajectoryNLP``: build the multiple-shooting NLP once (cached), solve it many times.

A solve, step by step: check the inputs (:mod:`~problems.trajectory.inputs`), check
that the faults leave authority in every direction
(:func:`~problems.trajectory.diagnosis.check_authority`), turn the request into bounds
and parameters (:mod:`~problems.trajectory.bounds`), pick the initial point
(:mod:`~problems.trajectory.warm_start`), call IPOPT (:mod:`~problems.trajectory.ipopt`),
repair a path that dips below a clearance row between the nodes
(:mod:`~problems.trajectory.between`), read the result off its point
(:mod:`~problems.trajectory.result`) and decide what it amounts to
(:mod:`~problems.trajectory.outcome`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.environment import EnvironmentLayout
from models.errors import InvalidRequestError, PlanningTimeout
from models.robot import Robot
from problems.allocation.holding import HoldingLoad
from problems.trajectory.between import MAX_ROUNDS, between_lift
from problems.trajectory.bounds import Bounds, make_bounds
from problems.trajectory.build import build_nlp
from problems.trajectory.built import BuiltNLP
from problems.trajectory.cache import SolverCache, default_cache
from problems.trajectory.diagnosis import check_request_authority
from problems.trajectory.inputs import check_request
from problems.trajectory.ipopt import SUCCESS, IpoptRun, ipopt_options, run_ipopt
from problems.trajectory.layout import NLPLayout
from problems.trajectory.options import NLPOptions, NLPSettings
from problems.trajectory.outcome import outcome
from problems.trajectory.result import NLPResult, make_result
from problems.trajectory.warm_start import initial_point

__all__ = ["TrajectoryNLP"]


class TrajectoryNLP:
    """A built multiple-shooting trajectory NLP for one robot and horizon ``N``.

    Use :meth:`build` (cached), then :meth:`solve` as often as needed. Concurrent solves
    on one instance each check out their own IPOPT instance (IPOPT releases the GIL; the
    MUMPS calls inside are serialised, so use processes for parallel speed).
    """

    def __init__(
        self, core: BuiltNLP, build_time: float, cache_hit: str, robot: Robot | None = None
    ) -> None:
        self._core = core
        self.build_time = float(build_time)
        self.cache_hit = cache_hit
        self._robot = robot if robot is not None else core.robot

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(
        cls,
        robot: Robot,
        N: int,
        options: NLPOptions | Mapping[str, Any] | None = None,
        *,
        cache: SolverCache | None = None,
    ) -> TrajectoryNLP:
        """Build (or fetch from the cache) the NLP for ``robot`` with ``N`` intervals.

        Parameters
        ----------
        robot
            The robot description (its fingerprint is part of the cache key).
        N
            Number of intervals (nodes ``0..N``), ``2 <= N <= 20000``.
        options
            :class:`NLPOptions` or a mapping of them (build-time options only).
        cache
            Where to look for and store the build; default :func:`default_cache`.

        The returned object's ``cache_hit`` is ``"memory"``, ``"disk"`` or ``"miss"`` and
        ``build_time`` the seconds this call took.
        """
        t0 = time.perf_counter()
        if isinstance(N, bool) or not isinstance(N, int | np.integer) or not 2 <= N <= 20000:
            raise InvalidRequestError(f"N: must be an integer in [2, 20000], got {N!r}", field="N")
        options = NLPOptions.from_mapping(options)
        cache = cache if cache is not None else default_cache()
        core, hit = build_nlp(robot, int(N), options, cache)
        return cls(core, time.perf_counter() - t0, hit, robot)

    # ------------------------------------------------------------------ properties
    @property
    def robot(self) -> Robot:
        """The robot this NLP was asked for (its actuator limits are the defaults of a
        solve; the build itself is shared by every set of limits)."""
        return self._robot

    @property
    def clearance_names(self) -> list[str]:
        """Labels of the clearance rows (empty without collision rows)."""
        c = self._core.collision
        return list(c.names) if c is not None else []

    @property
    def obstacle_slots(self) -> dict[str, int]:
        """How many obstacles of each kind a solve may pass (0 without collision rows)."""
        c = self._core.collision
        layout = c.layout if c is not None else EnvironmentLayout.of()
        return dict(layout.slots)

    @property
    def N(self) -> int:
        return self._core.layout.N

    @property
    def options(self) -> NLPOptions:
        return self._core.options

    @property
    def layout(self) -> NLPLayout:
        return self._core.layout

    @property
    def compiled(self) -> bool:
        """True if the stage functions run as compiled C code."""
        return self._core.compiled

    @property
    def dynamics(self) -> Dynamics:
        return self._core.dyn

    def __repr__(self) -> str:
        c = self._core
        return (
            f"TrajectoryNLP(robot={c.robot.name!r}, N={c.layout.N}, "
            f"integrator={c.options.integrator!r}, n_z={c.layout.n_z}, n_g={c.layout.n_g}, "
            f"compiled={c.compiled}, cache_hit={self.cache_hit!r})"
        )

    def solve(
        self,
        t: np.ndarray,
        ee_ref: np.ndarray,
        q0: np.ndarray,
        w0: np.ndarray | None = None,
        masks: np.ndarray | None = None,
        limits: np.ndarray | Mapping[str, Any] | None = None,
        *,
        warm_start: Any = None,
        max_wall_time: float | None = None,
        max_iter: int | None = None,
        settings: NLPSettings | Mapping[str, Any] | None = None,
        rate_limits: np.ndarray | None = None,
        F_prev: np.ndarray | None = None,
        environment: Mapping[str, Any] | None = None,
        ee_tolerance: np.ndarray | None = None,
        current: np.ndarray | None = None,
        prechecked: HoldingLoad | bool = False,
    ) -> NLPResult:
        """Plan one trajectory.

        Parameters
        ----------
        t
            (N+1,) uniformly spaced node times [s].
        ee_ref
            (N+1, 3) end-effector reference at the nodes, NED [m]; ``ee_ref[0]`` must be
            within the tolerance of ``ee_position(q0)``.
        q0, w0
            Initial coordinates and quasi-velocities (6+n,) [m, rad, m/s, rad/s]
            (``w0`` default rest).
        masks
            (N, p) 0/1 health of each actuator per interval (see :func:`interval_masks`);
            default all healthy. Failed actuators are exactly zero on masked intervals.
        limits
            (p, 2) ``[min, max]`` per actuator [N, N m] or ``{name: [min, max]}``;
            default ``robot.actuator_limits``.
        warm_start
            ``None`` (kinematic guess), an :class:`NLPResult` of this NLP (primal-dual
            warm start), any trajectory with ``t, q, w, w_dot, F`` (attributes or
            keys, e.g. a closed-form ``Plan``; primal only, resampled onto ``t``), or a
            :class:`~problems.trajectory.warm_start.ShiftedStart` (a trajectory and the
            multipliers of a result of another grid, moved onto this one).
        max_wall_time
            Time budget [s] for this call (IPOPT gets what is left after the set-up);
            exceeding it raises :class:`~models.errors.PlanningTimeout`.
        max_iter
            IPOPT iteration limit (then ``success`` is False unless the point is
            infeasible, which raises).
        settings
            :class:`NLPSettings` (tolerance, roll/pitch limit, terminal rest, weights,
            IPOPT settings).
        rate_limits
            (p,) thrust-rate limits [N/s, N m/s] (``inf``: none; default none). Ignored
            at a fault transition (a failure is not a commanded change).
        F_prev
            (p,) actuator forces at ``t[0]`` (fixes the first node's thrust).
        environment
            Seabed, obstacles and clearance (the dict form of
            :class:`planner.requests.Environment`); the hull and links keep clear of them
            and of each other. At most :attr:`obstacle_slots` obstacles of each kind.
        ee_tolerance
            (N+1,) end-effector ball radius per node [m] (default
            ``settings.ee_tolerance`` everywhere), e.g. relaxed over a catch-up window.
        current
            (3,) ocean current, NED [m/s], constant over the plan (default still water); a
            non-zero one needs a build with ``options.current`` (it is a parameter: a new
            current never rebuilds). The robot must be able to hold station against it at
            ``q0`` within the thrust reserve, at a heading inside the band, with every
            fault set (:func:`problems.allocation.holding.check_current_authority`).
        prechecked
            The caller has run both checks (authority of every fault set and, in a
            current, station keeping) with these inputs: True, or the
            :class:`~problems.allocation.holding.HoldingLoad` it got in a current. They
            are then not run again.

        Raises
        ------
        InvalidRequestError
            Malformed inputs (shapes, non-uniform ``t``, start state outside its bounds).
        InfeasibleProblemError
            The faults leave a direction without authority, the current is beyond what the
            healthy actuators can hold, or the solver ends at an
            infeasible point (the message names the worst constraints, the actuators at
            their bounds and the times).
        PlanningTimeout
            ``max_wall_time`` ran out (the partial result is in ``err.result``).
        SolverError
            IPOPT failed for another reason.
        """
        t_start = time.perf_counter()
        core = self._core
        st = NLPSettings.from_mapping(settings).updated(max_iter=max_iter)
        if max_wall_time is not None:
            st = st.updated(max_wall_time=float(max_wall_time))
        req = check_request(
            core,
            st,
            t=t,
            ee_ref=ee_ref,
            q0=q0,
            w0=w0,
            masks=masks,
            limits=limits,
            rate_limits=rate_limits,
            default_limits=np.asarray(self._robot.actuator_limits, dtype=float),
            environment=environment,
            ee_tolerance=ee_tolerance,
            current=current,
        )
        holding = prechecked if isinstance(prechecked, HoldingLoad) else None
        if not prechecked:
            holding = check_request_authority(
                core.dyn,
                req.q0,
                req.masks,
                req.t,
                req.limits,
                req.current,
                st.thrust_reserve,
                st.heading_band,
                st.heading_center,
            )
        bounds = make_bounds(core, req, st, F_prev, self._robot.file_actuator_limits)
        start = initial_point(core, warm_start, req, bounds, st)
        remaining = st.max_wall_time - (time.perf_counter() - t_start)
        if remaining <= 0:
            raise PlanningTimeout(
                f"max_wall_time: {st.max_wall_time:.3g} s spent before the solver started",
                field="max_wall_time",
            )
        warm = start.kind in ("primal-dual", "shifted-primal-dual")
        options = self._ipopt_options(st, warm=warm, remaining=remaining)
        duals = (start.lam_x, start.lam_g) if warm else None
        run = run_ipopt(core, options, start.z, bounds, st, duals)
        run, rounds = self._keep_clear_between_nodes(run, req, bounds, st, t_start)
        res = make_result(core, self.build_time, run, req, bounds, start.kind, t_start)
        res = replace(res, between_rounds=rounds)
        if holding is not None:
            res = replace(res, holding=holding.stats())
        return outcome(res, st)

    def _keep_clear_between_nodes(
        self, run: IpoptRun, req: Any, bounds: Bounds, st: NLPSettings, t_start: float
    ) -> tuple[IpoptRun, int]:
        """Re-solve, warm, with the clearance rows raised where the path dips below them
        between the nodes (:mod:`~problems.trajectory.between`); ``(run, rounds)``, the
        run's counts and times summed over the rounds."""
        core, rounds, raised = self._core, 0, None
        while run.status in SUCCESS and rounds < MAX_ROUNDS:
            lift = between_lift(core, req, bounds, run.z)  # the dip below the request's rows
            remaining = st.max_wall_time - (time.perf_counter() - t_start)
            if lift is None or remaining <= 0:
                break
            raised = lift if raised is None else raised + lift
            lbg = np.array(bounds.lbg)
            lbg[core.layout.node_rows("clear")] += raised
            tight = replace(bounds, lbg=lbg)
            options = self._ipopt_options(st, warm=True, remaining=remaining)
            again = run_ipopt(core, options, run.z, tight, st, (run.lam_x, run.lam_g))
            rounds += 1
            run = replace(
                again,
                iterations=run.iterations + again.iterations,
                ipopt_time=run.ipopt_time + again.ipopt_time,
                eval_time=run.eval_time + again.eval_time,
            )
        return run, rounds

    def _ipopt_options(self, st: NLPSettings, warm: bool, remaining: float) -> dict:
        return ipopt_options(st, warm=warm, remaining=remaining)

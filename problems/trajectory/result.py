"""The outcome of a trajectory solve (:class:`NLPResult`), and how it is read off the
solver's point: node arrays in SI units, the piecewise-linear thrust as interval means,
the objective terms, the largest violation per constraint group in physical units, and
the worst violations named (:mod:`problems.trajectory.diagnosis`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from problems.trajectory.diagnosis import Violation, violations
from problems.trajectory.ipopt import SUCCESS, IpoptRun
from problems.trajectory.transcription import TERM_NAMES

if TYPE_CHECKING:
    from problems.trajectory.bounds import Bounds
    from problems.trajectory.built import BuiltNLP
    from problems.trajectory.inputs import Request

__all__ = ["NLPResult", "make_result"]


@dataclass(frozen=True)
class NLPResult:
    """The outcome of :meth:`TrajectoryNLP.solve`.

    Attributes
    ----------
    status : IPOPT return status (``"Solve_Succeeded"``, ...).
    success : the solver converged (optimal or to its acceptable level).
    iterations : IPOPT iterations.
    build_time : seconds spent building or loading the NLP this result came from.
    solve_time : wall seconds of :meth:`TrajectoryNLP.solve` (guess + IPOPT + checks).
    ipopt_time : wall seconds inside IPOPT.
    eval_time : of ``ipopt_time``, the wall seconds spent evaluating the NLP's functions
        and derivatives (the rest is IPOPT's own work, mostly sparse factorisations).
    constraint_violation : largest violation of a constraint row (the rows are scaled:
        dynamics residuals by the generalised force capacity, positions in m).
    max_violations : per constraint group, the largest violation in physical units
        (``dynamics`` [N, N m], ``ee`` [m], ``defect`` [m, rad, m/s], ``rate`` [N/s]).
    objective : total objective; objective_terms : its weighted terms by name.
    t : (N+1,) [s]; q, w, w_dot : (N+1, 6+n); F : (N, p) interval means [N, N m];
    F_nodes : (N+1, p) node values of the piecewise-linear thrust; ee : (N+1, 3) NED [m];
    ee_error : (N+1, 3) ``ee - ee_ref`` [m].
    clearance : (N+1, n_clear) the clearance rows at the nodes [m] (>= 0 is clear; empty
        without collision rows); clearance_names : their labels.
    z, lam_x, lam_g : primal and dual vectors (for a warm start of the same NLP).
    warm_start : ``"primal-dual"``, ``"primal"`` or ``"none"`` (kinematic guess).
    diagnosis : worst violations at the returned point (empty when feasible).
    between_rounds : warm re-solves that raised clearance rows where the path dipped below
        them between the nodes (:mod:`problems.trajectory.between`; ``iterations`` and
        the times include them).
    holding : in a current, the station-keeping load
        (:meth:`problems.allocation.holding.HoldingLoad.stats`: the current, its speed and
        bearing, ``hold_share``), else None.
    """

    status: str
    success: bool
    iterations: int
    build_time: float
    solve_time: float
    ipopt_time: float
    constraint_violation: float
    max_violations: dict
    objective: float
    objective_terms: dict
    t: np.ndarray
    q: np.ndarray
    w: np.ndarray
    w_dot: np.ndarray
    F: np.ndarray
    F_nodes: np.ndarray
    ee: np.ndarray
    ee_error: np.ndarray
    z: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    warm_start: str = "none"
    diagnosis: tuple[Violation, ...] = ()
    n_z: int = 0
    n_g: int = 0
    layout_key: str = ""
    eval_time: float = 0.0
    clearance: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)
    clearance_names: tuple[str, ...] = ()
    holding: dict | None = None
    between_rounds: int = 0

    def __post_init__(self) -> None:
        for name in (
            "t",
            "q",
            "w",
            "w_dot",
            "F",
            "F_nodes",
            "ee",
            "ee_error",
            "z",
            "lam_x",
            "lam_g",
            "clearance",
        ):
            arr = np.array(getattr(self, name), dtype=float)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def is_optimal(self) -> bool:
        """True if IPOPT reports an optimal solution (not just acceptable)."""
        return self.status == "Solve_Succeeded"

    def stats(self) -> dict:
        """JSON-able diagnostics (for ``Plan.stats``)."""
        return {
            "solver": "ipopt",
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "ipopt_time": self.ipopt_time,
            "eval_time": self.eval_time,
            "constraint_violation": self.constraint_violation,
            "max_violations": dict(self.max_violations),
            "objective": self.objective,
            "objective_terms": dict(self.objective_terms),
            "warm_start": self.warm_start,
            "max_ee_error": float(np.max(np.linalg.norm(self.ee_error, axis=1))),
            "min_clearance": float(np.min(self.clearance)) if self.clearance.size else None,
            "between_rounds": self.between_rounds,
            **({"current": dict(self.holding)} if self.holding is not None else {}),
        }


def make_result(
    core: BuiltNLP,
    build_time: float,
    run: IpoptRun,
    req: Request,
    bounds: Bounds,
    kind: str,
    t_start: float,
) -> NLPResult:
    """The result at IPOPT's point ``run.z`` (``t_start``: ``perf_counter`` at the start
    of the solve, for ``solve_time``; ``kind``: the warm start used)."""
    lay, z, b = core.layout, run.z, bounds
    q = z[lay.node_index("q")]
    F_nodes = np.clip(z[lay.node_index("f")] * b.F_scale, b.F_lo, b.F_hi)
    f_val, g_val = core.nlp.nlp(z, b.P)
    g = np.asarray(g_val, dtype=float).ravel()
    terms = np.asarray(core.nlp.terms(z, b.P), dtype=float).ravel()
    over = np.maximum(g - b.ubg, 0.0) + np.maximum(b.lbg - g, 0.0)
    over[~np.isfinite(over)] = 0.0
    diagnosis = violations(
        core.robot,
        lay,
        req.t,
        g,
        b.lbg,
        b.ubg,
        F_nodes,
        b.F_lo,
        b.F_hi,
        b.tau_scale,
        b.F_scale,
        core.collision.names if core.collision is not None else (),
    )
    ee = core.dyn.ee_position(q)
    return NLPResult(
        status=run.status,
        success=run.status in SUCCESS,
        iterations=run.iterations,
        build_time=build_time,
        solve_time=time.perf_counter() - t_start,
        ipopt_time=run.ipopt_time,
        constraint_violation=float(np.max(over)) if over.size else 0.0,
        max_violations=_max_violations(core, over, req.h, b),
        objective=float(f_val),
        objective_terms={k: float(v) for k, v in zip(TERM_NAMES, terms)},
        t=req.t,
        q=q,
        w=z[lay.node_index("w")],
        w_dot=z[lay.node_index("a")],
        F=0.5 * (F_nodes[:-1] + F_nodes[1:]),
        F_nodes=F_nodes,
        ee=ee,
        ee_error=ee - req.ee_ref,
        z=z,
        lam_x=run.lam_x,
        lam_g=run.lam_g,
        warm_start=kind,
        diagnosis=tuple(diagnosis),
        n_z=lay.n_z,
        n_g=lay.n_g,
        layout_key=core.layout_key,
        eval_time=run.eval_time,
        clearance=g[lay.node_rows("clear")] if lay.n_clear else np.zeros((lay.N + 1, 0)),
        clearance_names=tuple(core.collision.names) if core.collision is not None else (),
    )


def _max_violations(core: BuiltNLP, over: np.ndarray, h: float, b: Bounds) -> dict[str, float]:
    """Per constraint group, the largest row violation in physical units: ``dynamics``
    [N, N m], ``ee`` [m], ``clearance`` [m], ``defect`` [m, rad, m/s], ``rate`` [N/s]
    (``h``: step [s])."""
    lay = core.layout
    groups = {
        "dynamics": ["id"] + (["id_mid"] if lay.midpoints else []),
        "ee": ["ee"],
        "clearance": ["clear"] if lay.n_clear else [],
        "defect": ["defect_q", "defect_w"] + (["interp_q", "interp_w"] if lay.midpoints else []),
        "rate": ["rate"] if lay.rate_rows else [],
    }
    max_v = {}
    for gname, names in groups.items():
        vals = [0.0]
        for nm in names:
            node = nm in ("id", "ee", "clear")
            rows = lay.node_rows(nm) if node else lay.interval_rows(nm)
            v = over[rows]
            if nm in ("id", "id_mid"):
                v = v * b.tau_scale[None, :]
            elif nm == "rate":
                v = v * b.F_scale[None, :] / h
            vals.append(float(np.max(v)) if v.size else 0.0)
        max_v[gname] = max(vals)
    return max_v

"""How ``udmp-nlp`` starts a plan that replaces no other (a cold plan), measured.

The start
---------
``initial_guess = "auto"`` (the default) is ``"udmp-closed-form"`` on a grid with at
least :data:`MIN_NODES_PER_PERIOD` nodes per period of the task's acceleration bandwidth
(``stats["grid"]``), else ``"ik"``. ``"udmp-closed-form"``: the UDMP closed-form plan on
the NLP's grid gives the kinematics (``q``, ``w``, ``w_dot``); the actuator forces start
at the centre of their bounds (``guess_thrust = "centre"``), and IPOPT's barrier
parameter decreases monotonically from ``mu_init = 2e-3`` with ``bound_push = 1e-3``
(:data:`COLD_SETTINGS`, applied where the request's options do not set them).

Why: the closed forms track the task but ignore the thrust limits (on the ramped square
they need 2-6 times them), so their own forces sit on the bounds once clipped, and the
fraction-to-boundary rule cuts IPOPT's first ~20 steps to 1e-3..1e-1 of their length
while the dynamics rows pull the forces outwards. From the centre of the bounds the
forces have room, and the Newton steps (the rows are linear in ``F``) are taken whole.
The kinematic guess (``"ik"``, the default before) is a crude inverse kinematics that
IPOPT's adaptive barrier needs 104 iterations to improve into the optimum on the ramped
square at ``N = 200``.

Measured (paper-uvms; IPOPT iterations and objective of the old default, the kinematic
guess with IPOPT's adaptive barrier, and of the new one; plan wall time new / old, same
process, one after the other, load average 6.5-8 on 2 cores; ``benchmarks/nlp.py
--sections starts`` prints this table)::

    problem                             old: it  objective  new: it  objective  time
    ramped square N=200                    104     16.347      31     16.347   0.20
    ramped square N=200, T1+T5              64     17.407      31     16.977   0.40
    main job (N=185, T1+T5)                 74     17.561      34     17.127   0.40
    ramped square N=100                     63     25.275      37     25.275   0.41
    ramped square N=100, T1+T5              47     27.485      41     27.485   0.77
    square (catch-up), T1+T5                50     25.363      31     25.363   0.59
    circle, T5 @7 s, T1 @12 s               66      1.714      42      1.943   0.58
    line                                    85     29.997     115     29.930   1.10
    ODIN task, T6 @260 s, T2 @300 s         37      0.247      37      0.247   1.03
    random start 0, N=200, T1+T5            63     16.676      31     16.363   0.30
    random start 1, N=200, T1+T5            73     16.644      60     16.644   0.59
    random start 2, N=200, T1+T5            72     18.803     108     17.507   1.25

(random starts: ``default_rng(0)``, position +-0.3 m, roll and pitch +-3 deg, yaw
+-20 deg, joints +-0.3 rad.) 798 iterations in all against 598; a better optimum in 5
problems, a worse one in 1: the circle (1.943 against 1.714, another local optimum;
``initial_guess = "ik"`` finds the better one). The line takes more iterations (it is at
30.005 after 19 and then descends slowly to 29.930, below the old default's 29.997), the
ODIN task's closed form diverges (the plan falls back, below). Per iteration the new start
is also cheaper (fewer Hessian regularisations: 102-123 against 126-171 ms at N = 200 in
that loaded run). Thrust centred rather than the closed form's own (clipped) took 31 / 31
/ 34 iterations on the first three problems against 46 / 45 / 47.

On grids too coarse for the task (below two nodes per period) the closed form's
kinematics alias: at N = 50 on the ramped square (1.35 nodes per period) it took 181
iterations to 140.5 against the kinematic guess's 110 to 94.2 (T1+T5: 220 to 172.2 against
156 to 100.3), hence ``"auto"``.

The barrier start is a choice the measurements settle only near the issue's range (its
basins change chaotically with it): ``mu_init`` 1e-3 / 2e-3 / 5e-3 / 1e-2 took 31 / 31 /
91 / 139 iterations on the first problem and 50 / 31 / 58 / 49 on the second (all but
2e-3 in the 17.407 optimum), 584 / 561 / 628 / 738 over the eleven problems with a closed
form; ``bound_push`` 1e-2 took 121 and 50 (744 in all). They are settings
(``mu_init``, ``bound_push``, ``mu_strategy``, ``guess_thrust``): a request that sets them
gets its own.

Fallback
--------
A closed form can fail on a task (its resolution diverges: the ODIN task at 7.8 s). The
plan then starts from the kinematic guess with IPOPT's own barrier settings (the old
default) and says so: ``stats["start"]["fallback"]`` holds the closed form's message.

The same fallback is taken when the closed form's path runs into the request's seabed or
obstacles (a body inside its clearance at a node: the closed forms do not know the
environment). From there the monotone barrier cannot get out: on the ramped square
(N = 100) past a riser and a pile (``tests/planner/test_cylinder_obstacle.py``), the
closed-form start with either barrier and the kinematic guess with the monotone one all
ended at IPOPT's 500-iteration limit at an infeasible point, while the kinematic guess
with IPOPT's adaptive barrier found an ``ok`` plan in 153 iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from models.errors import InfeasibleProblemError, PlanningTimeout, SolverError
from models.geometry import is_environment_pair
from planner.methods.context import PlanningContext
from planner.methods.pseudoinverse import Pseudoinverse
from planner.methods.udmp_closed_form import UDMPClosedForm
from planner.requests.options import NLPMethodOptions
from planner.tasks import Task
from planner.violations import clearance_report

__all__ = ["COLD_SETTINGS", "MIN_NODES_PER_PERIOD", "ColdStart", "cold_start"]

#: Closed-form methods that may give the NLP its primal initial guess.
_GUESSES = {"udmp-closed-form": UDMPClosedForm(), "pseudoinverse": Pseudoinverse()}
#: ``"auto"`` starts from the closed form where the grid has at least this many nodes per
#: period of the task's acceleration bandwidth (twice per period: the sampling theorem's
#: bound), else from the kinematic guess.
MIN_NODES_PER_PERIOD = 2.0
#: Solver settings of a start from a closed-form plan (unless the request sets them).
COLD_SETTINGS: dict[str, Any] = {
    "mu_strategy": "monotone",
    "mu_init": 2e-3,
    "bound_push": 1e-3,
    "guess_thrust": "centre",
}


@dataclass(frozen=True)
class ColdStart:
    """The start of a cold plan.

    Attributes
    ----------
    warm
        The closed-form trajectory on the NLP's grid (a primal start), or None (the
        kinematic guess).
    guess
        What it started from: ``"udmp-closed-form"``, ``"pseudoinverse"`` or ``"ik"``.
    settings
        The options to solve with: the request's, with :data:`COLD_SETTINGS` where they
        leave them unset (closed-form starts only).
    fallback
        The closed form's error when it failed and the plan starts from ``"ik"``.
    """

    warm: Any
    guess: str
    settings: NLPMethodOptions
    fallback: str | None = None

    def stats(self) -> dict[str, Any]:
        """JSON-able record for ``plan.stats["start"]``."""
        changed = sorted(set(self.settings.model_fields_set) & set(COLD_SETTINGS))
        return {
            "guess": self.guess,
            "settings": {k: getattr(self.settings, k) for k in changed},
            **({"fallback": self.fallback} if self.fallback else {}),
        }


def cold_start(
    ctx: PlanningContext,
    task: Task,
    t: np.ndarray,
    options: NLPMethodOptions,
    nodes_per_period: float = np.inf,
) -> ColdStart:
    """The start of a cold plan of ``task`` on the grid ``t`` [s] (module notes;
    ``nodes_per_period``: of the grid for the task's acceleration bandwidth, which
    ``"auto"`` reads).

    Raises
    ------
    PlanningTimeout
        The deadline ran out in the closed form.
    """
    name = options.initial_guess
    if name == "auto":
        name = "udmp-closed-form" if nodes_per_period >= MIN_NODES_PER_PERIOD else "ik"
    if name == "ik":
        return ColdStart(None, "ik", options)
    guesser = _GUESSES[name]
    grid = ctx.on_grid(t, _on_grid(task, t, len(t) - 1))
    try:
        warm = guesser.plan(grid, guesser.options(None))
    except PlanningTimeout:
        raise
    except (SolverError, InfeasibleProblemError) as exc:
        return ColdStart(None, "ik", options, fallback=f"{name}: {exc.message}")
    blocked = _runs_into_the_environment(ctx, warm)
    if blocked is not None:
        return ColdStart(None, "ik", options, fallback=f"{name}: {blocked}")
    given = options.model_dump(exclude_unset=True, by_alias=True)
    settings = options.parse({**COLD_SETTINGS, **given}, "options")  # what was given wins
    return ColdStart(warm, name, settings)


def _runs_into_the_environment(ctx: PlanningContext, warm: Any) -> str | None:
    """Where the closed form's path ``warm`` runs inside the clearance of the request's
    seabed or an obstacle (the worst such pair), or None."""
    env = ctx.environment
    if env.seabed is None and not env.obstacles:
        return None
    rows = clearance_report(ctx.robot, warm.t, warm.q, env)
    hits = [r for r in rows if is_environment_pair(r["pair"]) and r["min_clearance"] < 0.0]
    if not hits:
        return None
    worst = min(hits, key=lambda r: r["min_clearance"])
    return (
        f"its path runs {-worst['min_clearance']:.3g} m into the clearance of "
        f"{worst['pair']} at t = {worst['time']:.3g} s (the closed forms do not know the "
        "environment)"
    )


def _on_grid(task: Task, t: np.ndarray, N: int) -> Task:
    """The same task with a suggested step giving exactly ``N`` intervals over ``t``."""
    return replace(task, dt=float(t[-1] - t[0]) / N * (1 + 1e-12))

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

Measured (paper-uvms, IPOPT iterations and objective; same process, one start after the
other; ``benchmarks/nlp.py --starts`` prints the table with times)::

    problem                          ik (old default)   closed form     closed form,
                                     adaptive barrier   (thrust given)  thrust centred
    ramped square N=200              104  16.347        46  16.347      31  16.347
    ramped square N=200, T1+T5 @6 s   64  17.407        45  16.977      31  16.977
    main job (N=185, T1+T5 @6 s)      74  17.561        47  17.127      34  17.127
    ramped square N=100               63  25.275        53  25.181      37  25.275
    ramped square N=100, T1+T5        47  27.485        55  27.485      41  27.485
    square (catch-up), T1+T5          50  25.363        59  25.348      31  25.363
    circle, T5 @7 s, T1 @12 s         66   1.714        44   1.943      42   1.943
    line                              85  29.997       116  29.930     115  29.930
    3 random start postures, N=200,   63  16.676        44  16.363      31  16.363
      T1+T5 (default_rng(0))          73  16.644        75  16.644      60  16.644
                                      72  18.803       126  17.507     108  17.507

(The ODIN task's closed form diverges: that plan falls back to the kinematic guess, see
below.) The closed-form start never ended at a worse optimum than the kinematic guess on
the ramped square, and at a better one in 4 of 7; it ends worse on the circle (1.943
against 1.714: another local optimum; ``initial_guess = "ik"`` finds the better one) and
the line takes 115 iterations (it is at 30.005 after 19 and then descends slowly to
29.930, below the old default's 29.997). The barrier start is a choice the measurements
settle only near the issue's range: ``mu_init`` 1e-3 / 2e-3 / 5e-3 / 1e-2 took 31 / 31 /
91 / 136 iterations on the first problem and 50 / 31 / 58 / 52 on the second (1e-3 and 5e-3
in the 17.407 optimum), 584 / 561 / 628 / 609 over the eleven problems; ``bound_push``
1e-2 took 121 and 50. They are settings (``mu_init``, ``bound_push``, ``mu_strategy``,
``guess_thrust``): a request that sets them gets its own.

Fallback
--------
A closed form can fail on a task (its resolution diverges: the ODIN task at 7.8 s). The
plan then starts from the kinematic guess with IPOPT's own barrier settings (the old
default) and says so: ``stats["start"]["fallback"]`` holds the closed form's message.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from models.errors import InfeasibleProblemError, PlanningTimeout, SolverError
from planner.methods.context import PlanningContext
from planner.methods.pseudoinverse import Pseudoinverse
from planner.methods.udmp_closed_form import UDMPClosedForm
from planner.requests.options import NLPMethodOptions
from planner.tasks import Task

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
    given = options.model_dump(exclude_unset=True, by_alias=True)
    settings = options.parse({**COLD_SETTINGS, **given}, "options")  # what was given wins
    return ColdStart(warm, name, settings)


def _on_grid(task: Task, t: np.ndarray, N: int) -> Task:
    """The same task with a suggested step giving exactly ``N`` intervals over ``t``."""
    return replace(task, dt=float(t[-1] - t[0]) / N * (1 + 1e-12))

"""The multiple-shooting trajectory NLP ("udmp-nlp"): :class:`TrajectoryNLP`.

Build once per (robot, N, options), solve many times::

    nlp = TrajectoryNLP.build(robot, N=200)                  # cached in memory and on disk
    res = nlp.solve(t, ee_ref, q0, w0, masks=masks, limits=limits)
    res2 = nlp.solve(t, ee_ref2, q0, w0, masks=masks, warm_start=res)   # primal-dual warm start

What is decided where
---------------------
Building (once per robot, ``N`` and build options):

* :mod:`~problems.trajectory.options` -- what is fixed at build time
  (:class:`NLPOptions`, part of the cache key) and what a solve may change
  (:class:`NLPSettings`, :class:`NLPWeights`).
* :mod:`~problems.trajectory.transcription` -- the discretisation (node-based
  collocation with lifted accelerations and inverse-dynamics residuals; thrust continuous
  and piecewise linear, i.e. thrust *rate* piecewise constant) and the objective terms.
* :mod:`~problems.trajectory.layout` -- where each number lives in ``z``, ``g`` and
  ``P`` (stage-wise ordering).
* :mod:`~problems.trajectory.assembly` -- the mapped stage functions and the
  hand-assembled exact gradient, Jacobian and Hessian given to IPOPT.
* :mod:`~problems.trajectory.compile`, :mod:`~problems.trajectory.cache` (with its size
  cap, :mod:`~problems.trajectory.eviction`) and :mod:`~problems.trajectory.build` --
  compiled stage code, cached on disk under a content hash (a second process loads it
  in well under a second); :mod:`~problems.trajectory.built` -- what a build keeps in
  memory.
* :mod:`~problems.trajectory.stage_functions`, :mod:`~problems.trajectory.background`
  and :mod:`~problems.trajectory.compile_job` -- a build that misses the disk is served
  by the interpreted stage functions at once while a separate process compiles them
  (one compile per key across processes, none lost), then swapped: no request waits
  for the compiler.

Solving (numbers in, result out; :mod:`~problems.trajectory.nlp` runs the steps):

* :mod:`~problems.trajectory.inputs` -- the request's numbers checked (and
  :func:`interval_masks` from a fault schedule).
* :mod:`~problems.trajectory.bounds` -- the request as variable bounds, row bounds and
  parameters.
* :mod:`~problems.trajectory.warm_start` and :mod:`~problems.trajectory.guess` -- the
  initial point: a previous result, a resampled trajectory (its thrust or the centre of
  the bounds), one with a previous result's multipliers shifted onto the grid, or a
  kinematic guess.
* :mod:`~problems.trajectory.between` -- the clearance rows kept between the nodes.
* :mod:`~problems.trajectory.ipopt` -- IPOPT's options and the call.
* :mod:`~problems.trajectory.result` -- :class:`NLPResult`, read off IPOPT's point;
  :mod:`~problems.trajectory.outcome` -- whether it is returned or raised, and
  :mod:`~problems.trajectory.diagnosis` -- the authority pre-check and the sentences
  explaining infeasible requests.

Everything that varies between requests is numbers: the reference (constraint bounds),
the initial state (fixed variables), fault masks and actuator limits (variable bounds),
the thrust-rate limits (row bounds), ``h`` and the objective weights (the parameter
vector). A new request never rebuilds; only a new ``N`` re-assembles (no recompiling:
the compiled stage functions do not depend on ``N``).

Conventions: ``q`` (N+1, 6+n) generalised coordinates (NED position, ZYX Euler angles,
joint angles), ``w`` (N+1, 6+n) body-frame quasi-velocities and joint rates,
``tau = E F``, SI units. ``F`` in the result is given per interval ``[t_k, t_k+1)`` as
the interval mean of the piecewise-linear thrust (its exact impulse); the node values
are in ``F_nodes``.
"""

from problems.trajectory.cache import SolverCache, default_cache
from problems.trajectory.inputs import interval_masks
from problems.trajectory.ipopt import ipopt_options
from problems.trajectory.nlp import TrajectoryNLP
from problems.trajectory.options import NLPOptions, NLPSettings, NLPWeights
from problems.trajectory.result import NLPResult
from problems.trajectory.warm_start import ShiftedStart

__all__ = [
    "NLPOptions",
    "NLPResult",
    "NLPSettings",
    "NLPWeights",
    "ShiftedStart",
    "SolverCache",
    "TrajectoryNLP",
    "default_cache",
    "interval_masks",
    "ipopt_options",
]

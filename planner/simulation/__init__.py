"""Closed-loop simulation of a :class:`~planner.Plan` (:func:`simulate`, :class:`ClosedLoop`).

=================  ====================================================================
module             holds
=================  ====================================================================
``loop``           :class:`ClosedLoop` (built once per robot, run on many plans)
``simulate``       :func:`simulate`: one plan, one flight
``flight``         the control periods of one flight, stepped
``loop_functions`` the loop's CasADi Functions, still water or in a current (one
                   builder)
``plant``          the perturbed robot, thruster models, faults and the plant's CasADi
                   Functions (RK4 over one control period)
``currents``       the true ocean current of a run (mean, error, disturbance)
``control``        the controller interface and computed torque + allocation QP
``saturation``     the paper's dynamic-state-feedback saturation law (eqs. 27-37)
``references``     the plan's references at the control instants
``replanning``     :class:`ReplanPolicy`: unforeseen faults, detection, re-plans
``gains``          default and requested gains, saturation constants
``noise``          sensor noise channels and presets
``rollout``        the :class:`Rollout` result and :func:`rollout_metrics`
=================  ====================================================================
"""

from planner.simulation.gains import default_gains, saturation_constants
from planner.simulation.loop import CONTROLLERS, ClosedLoop
from planner.simulation.noise import NOISE_CHANNELS, NOISE_PRESETS, PAPER_NOISE
from planner.simulation.plant import THRUSTER_MODELS
from planner.simulation.replanning import ReplanPolicy
from planner.simulation.rollout import Rollout, rollout_metrics
from planner.simulation.simulate import simulate

__all__ = [
    "CONTROLLERS",
    "NOISE_CHANNELS",
    "NOISE_PRESETS",
    "PAPER_NOISE",
    "THRUSTER_MODELS",
    "ClosedLoop",
    "ReplanPolicy",
    "Rollout",
    "default_gains",
    "rollout_metrics",
    "saturation_constants",
    "simulate",
]

"""Thrusters: allocation matrix and fault masks, thruster dynamics, thruster presets.

* :mod:`~models.thrusters.allocation`: ``E`` with ``tau = E F``, fault schedules and masks;
* :mod:`~models.thrusters.params`: :class:`ThrusterParams` and the presets, TOML files in
  ``models/thrusters/presets/`` (:func:`list_presets`);
* the dynamics, one :class:`ThrusterModel` base (:mod:`~models.thrusters.base`) and three
  kinds: :class:`HealeyThruster` (Healey et al. 1995, the paper's eqs. 44-49,
  :mod:`~models.thrusters.healey`), :class:`FirstOrderThruster` (a first-order lag) and
  :class:`IdealThruster` (delivered = commanded); :func:`make_thruster_model` builds one
  by kind.

Every model is written once with CasADi symbols and exposed as named ``casadi.Function``
objects (so the simulator can embed them in its integrator and differentiate them), with
numpy wrappers on top, vectorised over ``n`` thrusters.
"""

from models.thrusters.allocation import (
    actuator_index,
    allocation_matrix,
    fault_mask,
    normalize_faults,
    thruster_matrix,
)
from models.thrusters.base import ThrusterModel
from models.thrusters.factory import THRUSTER_MODEL_KINDS, make_thruster_model
from models.thrusters.first_order import FirstOrderThruster
from models.thrusters.healey import HealeyThruster, ThrusterOutputs
from models.thrusters.ideal import IdealThruster
from models.thrusters.params import ThrusterParams, list_presets
from models.thrusters.steady_state import SteadyState

__all__ = [
    "THRUSTER_MODEL_KINDS",
    "FirstOrderThruster",
    "HealeyThruster",
    "IdealThruster",
    "SteadyState",
    "ThrusterModel",
    "ThrusterOutputs",
    "ThrusterParams",
    "actuator_index",
    "allocation_matrix",
    "fault_mask",
    "list_presets",
    "make_thruster_model",
    "normalize_faults",
    "thruster_matrix",
]

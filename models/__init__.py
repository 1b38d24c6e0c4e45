"""UVMS models: robot descriptions, the dynamics (CasADi), thrusters, modal analysis.

>>> import models
>>> robot = models.load_robot("paper-uvms")
>>> dyn = models.Dynamics(robot)
>>> dyn.mass_matrix(robot.home_q).shape
(9, 9)
"""

from models.dynamics import Dynamics
from models.errors import (
    InfeasibleProblemError,
    InvalidRequestError,
    PlanFileError,
    PlanningTimeout,
    RobotDescriptionError,
    SolverError,
    UnknownNameError,
    UVMSPlannerError,
    WeakAuthorityWarning,
)
from models.hydrodynamics import lamb_k_factors
from models.modal import ModalAnalysis, modal_analysis
from models.robot import Joint, Link, Robot, Thruster, Vehicle
from models.robot_file import list_robots, load_robot, parse_robot
from models.thrusters import (
    THRUSTER_MODEL_KINDS,
    FirstOrderThruster,
    HealeyThruster,
    IdealThruster,
    ThrusterParams,
    make_thruster_model,
)
from models.thrusters import list_presets as list_thruster_presets

__all__ = [
    "THRUSTER_MODEL_KINDS",
    "Dynamics",
    "FirstOrderThruster",
    "HealeyThruster",
    "IdealThruster",
    "InfeasibleProblemError",
    "InvalidRequestError",
    "Joint",
    "Link",
    "ModalAnalysis",
    "PlanFileError",
    "PlanningTimeout",
    "Robot",
    "RobotDescriptionError",
    "SolverError",
    "Thruster",
    "ThrusterParams",
    "UVMSPlannerError",
    "UnknownNameError",
    "Vehicle",
    "WeakAuthorityWarning",
    "lamb_k_factors",
    "list_robots",
    "list_thruster_presets",
    "load_robot",
    "make_thruster_model",
    "modal_analysis",
    "parse_robot",
]

"""Closed-loop simulation of a :class:`~planner.Plan`: controller, allocation, thrusters, plant.

Loop, per control period ``dt_c = control_dt`` [s] (``k = 0 .. K-1``, ``t_k = k dt_c``)::

    y_k      = (q_k, w_k) + noise                          sensors (seeded Gaussian)
    tau_k    = M(q) (w_dot_d + K_d (w_d - w) + K_p e_w + K_i z) + bias(q, w)
                                                           nominal model, e_w = B^-1 (q_d - q)
    F_cmd,k  = AllocationQP.solve(tau_k, mask(t_k), F_prev) known faults, actuator bounds
    x_k+1    = plant_period(x_k, F_cmd,k, masks)           n_sub RK4 steps of dt [s]

That is the ``"computed-torque"`` controller (:mod:`planner.simulation.control`). With
``controller="saturation"`` the first two lines are replaced by the paper's
dynamic-state-feedback law (sec. 5.1, eqs. 30-37, corrected; see
:class:`planner.simulation.saturation.SaturationLaw`), which yields actuator forces
directly (no allocation QP)::

    nu_k     = Gamma eta^T (eta Gamma eta^T)^+ (q^(3)_d + K1 e^(2) + K2 e^(1) + K3 e - gamma)
    F_d      = int nu dt,  Gamma = diag(mask_i / hbar_i(F_d))    (eqs. 32, 35, 37)

The plant (:mod:`planner.simulation.plant`) is :class:`models.Dynamics` of a perturbed copy of the
robot (``model_error``), the thruster model between commanded and delivered thrust
(``"healey"``, ``"first-order"`` or ``"ideal"``), saturation of the commands to the actuator
limits, and the fault schedule: a failed actuator delivers exactly 0 from the first plant
step that starts at or after its fault time, whatever is commanded.

Ocean currents (:mod:`planner.simulation.currents`): a plan made in a current is flown in
it, and ``current``, ``current_error``, ``current_disturbance`` make the true water differ;
the controller knows the planned current only. Still-water runs are those of before.

Electrical power: thrusters from the thruster model (``P = V_m i_m`` for Healey; the
calibrated ``k |F|^{3/2}`` for the others); joint motors ``P = |tau qdot| / 0.8`` (a drive
efficiency of 0.8, no copper loss model). The electrical energy counts positive power only
(drives are assumed not to regenerate): ``E = int sum_i max(P_i, 0) dt`` [J], rectangle rule
on the control grid.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from models._arrays import readonly as _ro
from models.dynamics_cache import shared_dynamics
from models.errors import InvalidRequestError
from models.robot import Robot
from planner.plan_result import Plan
from planner.simulation.control import ComputedTorque, Controller
from planner.simulation.currents import TrueCurrent
from planner.simulation.flight import fly
from planner.simulation.gains import resolve_gains
from planner.simulation.loop_functions import LoopFunctions, build_loop_functions
from planner.simulation.noise import SensorNoise
from planner.simulation.plant import (
    JOINT_MOTOR_EFFICIENCY,
    perturbed_robot,
)
from planner.simulation.references import References
from planner.simulation.replanning import Replanner, ReplanPolicy
from planner.simulation.rollout import Rollout, metrics_of
from planner.simulation.saturation import JerkReferences, SaturationLaw
from planner.simulation.settings import CONTROLLERS, LoopSettings
from problems.allocation import AllocationQP

__all__ = ["CONTROLLERS", "ClosedLoop"]


class ClosedLoop:
    """The closed loop of one robot, built once (CasADi plant, controller, allocation QP)
    and run on many plans with :meth:`run`.

    Parameters
    ----------
    robot
        The robot (with any actuator-limit overrides); the controller's nominal model.
    model_error
        Relative scale ``e`` of the plant's parameter errors, in ``[0, 0.9]`` (see
        :func:`planner.simulation.plant.perturbed_robot`).
    seed
        Seed of the model error and the sensor noise.
    thrusters
        ``"healey"``, ``"first-order"`` or ``"ideal"``.
    dt
        Plant RK4 step [s] (default 0.002 s; the Healey model's stability limit is ~0.014 s
        for the presets with its speed limit, its time constant ~0.1 s).
    control_dt
        Control period [s], a multiple of ``dt`` (default 0.01 s).
    allocation_backend
        Backend of :class:`problems.allocation.AllocationQP` (default ``"osqp"``).
    controller
        ``"computed-torque"`` or ``"saturation"`` (see :func:`simulate`).
    dynamics_options
        Switches passed to :class:`models.Dynamics` for both the plant and the controller
        (``added_mass``, ``drag``, ``restoring``).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        model_error: float = 0.0,
        seed: int = 0,
        thrusters: str = "healey",
        dt: float = 0.002,
        control_dt: float = 0.01,
        allocation_backend: str = "osqp",
        controller: str = "computed-torque",
        dynamics_options: Mapping[str, bool] | None = None,
    ) -> None:
        t0 = time.perf_counter()
        settings = LoopSettings(
            model_error=model_error,
            seed=int(seed) if isinstance(seed, np.integer) else seed,
            thrusters=thrusters,
            dt=dt,
            control_dt=control_dt,
            allocation_backend=allocation_backend,
            controller=controller,
            dynamics_options=dict(dynamics_options or {}),
        )
        n_sub, opts = settings.substeps, settings.switches()
        self.robot = robot
        self.model_error = settings.model_error
        self.seed = settings.seed
        self.thrusters = thrusters
        self.controller_name = controller
        self.dt = float(dt)
        self.control_dt = float(control_dt)
        self.n_sub = n_sub
        self.dynamics_options = opts
        self.nominal = shared_dynamics(robot, **opts)
        self.plant_robot = perturbed_robot(robot, self.model_error, self.seed)
        self.plant_dyn = (
            self.nominal if self.plant_robot is robot else shared_dynamics(self.plant_robot, **opts)
        )
        self._still = self._functions(current=False)
        self._plant = self._still.plant
        self._qp = AllocationQP(
            robot.allocation_matrix, robot.actuator_limits, backend=allocation_backend
        )
        self.allocation_backend = allocation_backend
        self._in_current: LoopFunctions | None = None  # built on the first run in a current
        self._lock = threading.Lock()
        self.build_time = time.perf_counter() - t0

    def _functions(self, current: bool) -> LoopFunctions:
        return build_loop_functions(
            self.plant_robot,
            self.plant_dyn,
            self.nominal,
            self.thrusters,
            self.dt,
            self.n_sub,
            self.controller_name,
            current,
        )

    def _current_parts(self) -> LoopFunctions:
        """The plant and controller Functions in a current (built once, on first use)."""
        with self._lock:
            if self._in_current is None:
                self._in_current = self._functions(current=True)
        return self._in_current

    @property
    def functions(self) -> dict:
        """The CasADi Functions: ``plant_rhs``, ``plant_period``, ``plant_outputs``,
        ``computed_torque`` and, for the saturation controller, ``saturation_terms``."""
        f = dict(self._plant.functions)
        f["computed_torque"] = self._still.computed_torque
        if self._still.saturation_terms is not None:
            f["saturation_terms"] = self._still.saturation_terms
        return f

    def run(
        self,
        plan: Plan,
        *,
        faults: Any = None,
        noise: Any = None,
        gains: Mapping | None = None,
        duration: float | None = None,
        initial_state: Mapping[str, Any] | None = None,
        replanning: ReplanPolicy | None = None,
        current: Any = None,
        current_error: Any = None,
        current_disturbance: Any = None,
    ) -> Rollout:
        """Simulate ``plan`` in closed loop; see :func:`simulate` for the arguments."""
        robot = self.robot
        nd, pt, p = robot.n_dof, robot.n_thrusters, robot.n_actuators
        if plan.q.shape[1] != nd or plan.F.shape[1] != p:
            raise InvalidRequestError(
                f"plan: a plan for robot {plan.robot_name!r} ({plan.q.shape[1]} dof, "
                f"{plan.F.shape[1]} actuators) cannot be flown by robot {robot.name!r} "
                f"({nd} dof, {p} actuators)",
                field="plan",
            )
        faults = robot.normalize_faults(plan.faults if faults is None else faults)
        sensor = SensorNoise.from_request(robot, noise)
        g = resolve_gains(robot, gains, self.controller_name)
        T = plan.duration if duration is None else float(duration)
        if not (np.isfinite(T) and T > 0):
            raise InvalidRequestError(
                f"duration: must be > 0 s, got {duration!r}", field="duration"
            )
        dtc = self.control_dt
        K = max(1, round(T / dtc))
        t = np.arange(K + 1) * dtc
        refs = References.from_plan(plan, t)
        x0 = self._initial_state(plan, initial_state)
        sub_t = t[:-1, None] + self.dt * np.arange(self.n_sub)[None, :]  # (K, n_sub)
        plant_masks = robot.fault_mask(faults, sub_t.ravel()).reshape(K, self.n_sub, p)
        replanner = None
        known = faults
        if replanning is not None:
            if self.controller_name != "computed-torque":
                raise InvalidRequestError(
                    "replanning: needs controller='computed-torque'", field="replanning"
                )
            replanner = Replanner(replanning, robot, self.nominal, plan, tuple(faults), t, refs)
            known = replanner.controller_faults()
        ctrl_masks = robot.fault_mask(known, t[:-1]).reshape(K, p)
        meas_noise = sensor.draw(self.seed, K)
        water_args = (current, current_error, current_disturbance, self.seed)
        water = TrueCurrent.of_run(plan.environment.get("current"), *water_args)
        parts = self._current_parts() if water is not None else None
        currents = water.series(t[:-1]) if water is not None else None  # (K, 3)
        plant = self._plant if parts is None else parts.plant

        t_wall = time.perf_counter()
        controller = self._controller(plan, refs, g, parts, water)
        flight = fly(
            plant.period, controller, x0, meas_noise, ctrl_masks, plant_masks, replanner, currents
        )
        wall = time.perf_counter() - t_wall

        X, F_cmd = flight.X, flight.F_cmd
        outs = plant.outputs.map(K)
        extra = () if currents is None else (currents.T,)
        F_del, i_m, V_m, P, drag, _, w_dot = (
            np.asarray(o).T for o in outs(X[:-1].T, F_cmd.T, plant_masks[:, 0, :].T, *extra)
        )
        ee = np.asarray(self.plant_dyn.functions["ee_position"].map(K + 1)(X[:, :nd].T)).T
        settings = {
            "dt": self.dt,
            "control_dt": dtc,
            "thrusters": self.thrusters,
            "controller": self.controller_name,
            "allocation_backend": self.allocation_backend,
            "noise": sensor.settings,
            "model_error": self.model_error,
            "seed": self.seed,
            "gains": {k: v.tolist() for k, v in g.items()},
            "dynamics_options": dict(self.dynamics_options),
            "joint_motor_efficiency": JOINT_MOTOR_EFFICIENCY,
            **({"current": water.settings} if water is not None else {}),
        }
        fields = {
            "t": _ro(t),
            "q": _ro(X[:, :nd]),
            "w": _ro(X[:, nd : 2 * nd]),
            "q_ref": _ro(refs.q),
            "w_ref": _ro(refs.w),
            "ee": _ro(ee),
            "ee_ref": _ro(refs.ee),
            "F_cmd": _ro(F_cmd),
            "F_delivered": _ro(F_del),
            "tau_cmd": _ro(flight.tau),
            "motor_current": _ro(i_m.reshape(K, pt)),
            "motor_voltage": _ro(V_m.reshape(K, pt)),
            "power": _ro(P),
            "drag": _ro(drag),
            "w_dot": _ro(w_dot),
            "mask": _ro(ctrl_masks),
            "method": plan.method,
            "robot_name": robot.name,
            "task_name": plan.task_name,
            "faults": tuple(faults),
            "actuator_names": tuple(robot.actuator_names),
            "actuator_limits": _ro(np.array(robot.actuator_limits)),
            "current": None if currents is None else _ro(currents),
        }
        metrics = {
            **metrics_of(fields, plant_masks[:, 0, :]),
            "wall_time": wall,
            "wall_time_ratio": wall / float(t[-1] - t[0]),
            "build_time": self.build_time,
            "allocation_unmet_max": float(np.nanmax(flight.unmet)),
            "allocation_status": flight.statuses,
            "diverged": bool(not np.all(np.isfinite(X))),
            **controller.metrics(flight.unmet),
            **(replanner.metrics() if replanner is not None else {}),
        }
        return Rollout(**fields, settings=settings, metrics=metrics)

    def _initial_state(self, plan: Plan, initial_state: Mapping[str, Any] | None) -> np.ndarray:
        """Plant state ``[q, w, s]`` at ``t_0``: the plan's start (or ``initial_state``),
        thrusters at rest."""
        q0 = np.array(plan.q[0], dtype=float)
        w0 = np.array(plan.w[0], dtype=float)
        if initial_state is not None:
            q0 = np.asarray(initial_state.get("q", q0), dtype=float)
            w0 = np.asarray(initial_state.get("w", w0), dtype=float)
        s0 = self._plant.thruster_model.initial_state()
        return np.concatenate([q0, w0, s0])

    def _controller(
        self,
        plan: Plan,
        refs: References,
        gains: Mapping[str, np.ndarray],
        parts: LoopFunctions | None = None,
        water: TrueCurrent | None = None,
    ) -> Controller:
        """A fresh controller of this loop's kind for one run (in a current: knowing the
        planned one, ``water.planned``)."""
        known = None if water is None else water.planned
        if self.controller_name == "saturation":
            jerk_refs = JerkReferences.from_plan(self.nominal, plan, refs)
            terms = (parts or self._still).saturation_terms
            return SaturationLaw(terms, self.robot, gains, jerk_refs, self.control_dt, known)
        ct = (parts or self._still).computed_torque
        return ComputedTorque(ct, self._qp, gains, refs, self.control_dt, current=known)

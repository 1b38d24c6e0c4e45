"""``simulate``: one plan flown once in closed loop (a :class:`ClosedLoop` built for it)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from models.robot import Robot
from planner.plan_result import Plan
from planner.simulation.loop import ClosedLoop
from planner.simulation.replanning import ReplanPolicy
from planner.simulation.rollout import Rollout

__all__ = ["simulate"]


def simulate(
    robot: Robot,
    plan: Plan,
    *,
    faults: Any = None,
    noise: Any = None,
    model_error: float = 0.0,
    seed: int = 0,
    thrusters: str = "healey",
    controller: str = "computed-torque",
    allocation_backend: str = "osqp",
    dt: float = 0.002,
    control_dt: float = 0.01,
    gains: Mapping | None = None,
    duration: float | None = None,
    dynamics_options: Mapping[str, bool] | None = None,
    initial_state: Mapping[str, Any] | None = None,
    replanning: ReplanPolicy | None = None,
    current: Any = None,
    current_error: Any = None,
    current_disturbance: Any = None,
) -> Rollout:
    """Simulate ``plan`` on ``robot`` in closed loop.

    Parameters
    ----------
    robot
        The robot the plan was made for (with the same actuator-limit overrides).
    plan
        The plan: joint references ``q, w, w_dot`` are tracked (linear interpolation).
    faults
        ``[(actuator, time_s), ...]``; default ``plan.faults``. Known to the controller
        (the allocation zeroes failed actuators) and enforced in the plant.
    noise
        ``None``, ``"paper"`` (:data:`~planner.simulation.noise.PAPER_NOISE`) or
        ``{channel: (mean, std)}`` with the channels of
        :data:`~planner.simulation.noise.NOISE_CHANNELS` (units there), added to the
        measured state at every control step.
    model_error
        Relative parameter error ``e`` of the plant in ``[0, 0.9]`` (0.1 = 10 %).
    seed
        Seeds the model error and the noise: same seed, same rollout.
    thrusters
        ``"healey"`` (default), ``"first-order"`` or ``"ideal"``.
    controller
        ``"computed-torque"`` (default: computed torque + allocation QP) or
        ``"saturation"`` (the paper's dynamic-state-feedback law with the fault-saturation
        matrix, eqs. 30-37; see :class:`planner.simulation.saturation.SaturationLaw`).
    allocation_backend
        :class:`problems.allocation.AllocationQP` backend (default ``"osqp"``).
    dt, control_dt
        Plant RK4 step and control period [s].
    gains
        ``{"k_p", "k_d", "k_i"}`` (computed torque) or ``{"k_1", "k_2", "k_3", "k_sat"}``
        (saturation law; ``k_1 k_2 > k_3`` required, ``k_sat`` a scalar >= 0, 0 switches the
        saturation weights off) as scalars or (6+n,) arrays; default
        :func:`~planner.simulation.gains.default_gains`.
    duration
        Simulated time [s]; default the plan's duration (references held at the end).
    dynamics_options
        ``added_mass``, ``drag``, ``restoring`` switches for plant and controller.
    initial_state
        ``{"q": ..., "w": ...}`` of the plant; default the plan's start.
    replanning
        A :class:`~planner.simulation.replanning.ReplanPolicy`: the faults the plan does
        not list are unforeseen, the controller learns of each after its detection delay,
        asks for a re-plan from its measurement and switches when the answer arrives
        (computed-torque controller only; see :mod:`planner.simulation.replanning`).
        Default None: every fault known in advance (as without it before).
    current, current_error, current_disturbance
        The true ocean current (:class:`~planner.simulation.currents.TrueCurrent`): its
        mean, (3,) NED [m/s] or a :class:`models.currents.CurrentProfile`, default the
        plan's (``plan.environment["current"]``); ``{"speed" [m/s], "direction_deg"}``
        bounds of a seeded error of it; ``{"std" [m/s], "time_constant" [s]}`` a
        Gauss-Markov disturbance (default 0.05 m/s, 60 s).

    Returns
    -------
    Rollout
        Time series and :func:`~planner.simulation.rollout.rollout_metrics`, plus
        ``wall_time`` [s] of the loop, ``wall_time_ratio`` (wall / simulated time) and
        ``build_time`` [s]. The saturation controller adds ``saturation_clip_time`` [s]
        (time its ``F_d`` was clipped at the limit margin), ``saturation_weight_max``
        (largest ``hbar_i`` of a healthy actuator) and ``jerk_unmet_max``
        (``max |eta nu + gamma - v|`` [m/s^3, rad/s^3]; its ``allocation_unmet_max`` is
        the same number, there being no QP).
    """
    loop = ClosedLoop(
        robot,
        model_error=model_error,
        seed=seed,
        thrusters=thrusters,
        dt=dt,
        control_dt=control_dt,
        allocation_backend=allocation_backend,
        controller=controller,
        dynamics_options=dynamics_options,
    )
    return loop.run(
        plan,
        faults=faults,
        noise=noise,
        gains=gains,
        duration=duration,
        initial_state=initial_state,
        replanning=replanning,
        current=current,
        current_error=current_error,
        current_disturbance=current_disturbance,
    )

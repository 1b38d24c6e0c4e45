"""The settings of a closed-loop run, declared: what :func:`planner.simulate` takes.

One model per group of settings, with types, ranges and the one error wording of every
declared model (field path, value, allowed range; :mod:`models.declared`):

* :class:`LoopSettings`: the loop itself (``thrusters``, ``controller``, ``dt``,
  ``control_dt``, ``model_error``, ``seed``, ``allocation_backend``,
  ``dynamics_options``), :class:`~planner.simulation.loop.ClosedLoop`'s arguments;
* :class:`NoiseChannels`: sensor noise ``{channel: [mean, std]}`` (units per channel,
  :data:`~planner.simulation.noise.NOISE_CHANNELS`);
* :class:`CurrentErrorSpec` and :class:`DisturbanceSpec`: the true current's error and
  its Gauss-Markov disturbance (:mod:`planner.simulation.currents`);
* :class:`ReplanPolicy`: how the loop meets unforeseen faults
  (:mod:`planner.simulation.replanning`).

What depends on the robot (the lengths of gains, the noise's joint channels) is checked
when the run is built.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from models.currents import MAX_CURRENT_SPEED
from models.declared import HERE, Declared, DeclaredRoot, Float, Int, custom_error, fmt
from planner.simulation.plant import THRUSTER_MODELS

__all__ = [
    "CONTROLLERS",
    "GAUSS_MARKOV_STD",
    "GAUSS_MARKOV_TIME_CONSTANT",
    "THRUSTER_MODELS",
    "CurrentErrorSpec",
    "DisturbanceSpec",
    "DynamicsSwitches",
    "LoopSettings",
    "NoiseChannels",
    "ReplanPolicy",
]

#: The closed-loop controllers.
CONTROLLERS = ("computed-torque", "saturation")

Seconds = Annotated[Float, Field(ge=0.0, description="[s]")]
#: The current's default disturbance: stationary standard deviation [m/s] and
#: correlation time [s].
GAUSS_MARKOV_STD = 0.05
GAUSS_MARKOV_TIME_CONSTANT = 60.0


def _one_of(value: Any, names: tuple[str, ...], what: str) -> str:
    if value not in names:
        raise custom_error(
            f"{HERE}: unknown {what} {fmt(value)}; available: {list(names)}", kind="unknown_name"
        )
    return value


class DynamicsSwitches(Declared):
    """Terms of :class:`models.Dynamics` switched for plant and controller alike."""

    where: ClassVar[str] = "dynamics_options"

    added_mass: bool = True
    drag: bool = True
    restoring: bool = True


class LoopSettings(DeclaredRoot):
    """The settings of a :class:`~planner.simulation.loop.ClosedLoop` (SI units)."""

    model_error: Annotated[Float, Field(ge=0.0, le=0.9, description="relative, [0, 0.9]")] = 0.0
    seed: Annotated[Int, Field(ge=0)] = 0
    thrusters: str = "healey"
    controller: str = "computed-torque"
    dt: Annotated[Float, Field(gt=0.0, le=1.0, description="plant step [s]")] = 0.002
    control_dt: Annotated[Float, Field(gt=0.0, le=10.0, description="control period [s]")] = 0.01
    allocation_backend: str = "osqp"
    dynamics_options: DynamicsSwitches = Field(default_factory=DynamicsSwitches)

    @field_validator("thrusters")
    @classmethod
    def _thruster_model(cls, value: str) -> str:
        return _one_of(value, THRUSTER_MODELS, "model")

    @field_validator("controller")
    @classmethod
    def _controller(cls, value: str) -> str:
        return _one_of(value, CONTROLLERS, "controller")

    @model_validator(mode="after")
    def _period(self) -> LoopSettings:
        if not abs(self.substeps * self.dt - self.control_dt) <= 1e-9 * self.control_dt:
            raise custom_error(
                f"control_dt = {fmt(self.control_dt)} s must be a positive multiple of "
                f"dt = {fmt(self.dt)} s",
                "control_dt",
            )
        return self

    @property
    def substeps(self) -> int:
        """Plant steps per control period."""
        return max(1, round(self.control_dt / self.dt))

    def switches(self) -> dict[str, bool]:
        """The dynamics switches given (the keyword arguments of :class:`models.Dynamics`)."""
        return self.dynamics_options.model_dump(exclude_unset=True)


#: A ``[mean, std]`` pair: a finite mean, a standard deviation >= 0.
MeanStd = tuple[Float, Annotated[Float, Field(ge=0.0)]]


class NoiseChannels(Declared):
    """Sensor noise per channel, ``[mean, std]`` in the channel's units."""

    where: ClassVar[str] = "noise"

    position: MeanStd = None  # [m]
    angle_deg: MeanStd = None  # [deg]
    joint_deg: MeanStd = None  # [deg]
    velocity: MeanStd = None  # [m/s]
    angular_rate_deg: MeanStd = None  # [deg/s]
    joint_rate_deg: MeanStd = None  # [deg/s]

    @model_validator(mode="before")
    @classmethod
    def _pairs(cls, data: Any) -> Any:
        if isinstance(data, Mapping):  # (mean, std) tuples and lists alike
            return {k: list(v) if isinstance(v, tuple) else v for k, v in data.items()}
        return data

    def given(self) -> dict[str, list[float]]:
        """``{channel: [mean, std]}`` of the channels given."""
        return {k: list(getattr(self, k)) for k in self.model_fields_set}


class CurrentErrorSpec(Declared):
    """Bounds of the error of the true mean current."""

    where: ClassVar[str] = "current_error"

    speed: Annotated[
        Float, Field(ge=0.0, le=MAX_CURRENT_SPEED, description=f"[m/s], [0, {MAX_CURRENT_SPEED:g}]")
    ] = 0.0
    direction_deg: Annotated[Float, Field(ge=0.0, le=180.0, description="[deg], [0, 180]")] = 0.0


class DisturbanceSpec(Declared):
    """The slow Gauss-Markov disturbance of the current."""

    where: ClassVar[str] = "current_disturbance"

    std: Annotated[Float, Field(ge=0.0, le=2.0, description="stationary [m/s], [0, 2]")] = (
        GAUSS_MARKOV_STD
    )
    time_constant: Annotated[
        Float, Field(ge=0.1, le=1e5, description="correlation time [s], [0.1, 1e5]")
    ] = GAUSS_MARKOV_TIME_CONSTANT
    vertical: bool = False


class ReplanPolicy(DeclaredRoot):
    """How the closed loop meets faults its plan was not told of
    (:mod:`planner.simulation.replanning`).

    Attributes
    ----------
    detection_delay
        Seconds [s] from a fault to the controller knowing of it, ``>= 0`` (default 0.2).
    replan
        Ask for a re-plan at each detection (False: only the allocation adapts).
    latency
        Seconds [s] from the request to the switch, ``>= 0``; None (default): the
        re-plan's measured wall time.
    start
        ``"measured"`` (the measurement at detection) or ``"reference"`` (the flown
        plan's state at detection).
    method, options
        The re-plan's method and options (default the plan's, see :func:`planner.replan`).
    time_budget
        Wall-time budget of each re-plan [s] (None: none).
    """

    where: ClassVar[str] = "replanning"

    detection_delay: Seconds = 0.2
    replan: bool = True
    latency: Seconds | None = None
    start: Literal["measured", "reference"] = "measured"
    method: str | None = None
    options: Mapping[str, Any] | None = None
    time_budget: Annotated[Float, Field(gt=0.0)] | None = None

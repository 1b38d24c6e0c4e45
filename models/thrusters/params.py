"""Thruster parameters (Healey model, paper sec. 7.2) and the presets shipped as TOML.

A preset is a file ``models/thrusters/presets/<name>.toml`` whose keys are the fields of
:class:`ThrusterParams` (the file name is the preset's name); unknown keys are errors.

Symbol table (maths letter -> :class:`ThrusterParams` field)
------------------------------------------------------------
``rho`` rho, ``r`` radius, ``A`` duct_area, ``eta`` efficiency, ``gamma`` pitch,
``alpha_1`` alpha1, ``K_t`` torque_constant, ``K_f`` friction, ``K_fb`` feedback_gain,
``I`` inertia, ``R_m`` resistance, ``K_emf`` emf_constant; ``C_L``, ``C_D``, ``eps_F``,
``eps_v``, ``eps_i`` are properties (the given ``lift_coefficient``, ... or their
defaults).

Consistency at ``u = 0``: ``theta = 0``, so ``F_act = L = alpha_2' Omega |Omega|`` and
``Q = 0.7 r D = alpha_1' F_act`` with ``alpha_2' = 1/2 rho A (0.7 r)^2 C_L sin 2 gamma``
and ``alpha_1' = 0.7 r (C_D / C_L) tan gamma``. The blade coefficients are chosen (by
default) so that ``alpha_2' = alpha_2`` and ``alpha_1' = alpha_1``: then eqs. 44, 45 and
46-49 describe the same propeller.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from models._fields import FieldReader
from models.errors import RobotDescriptionError, UnknownNameError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["DEFAULT_PRESET", "ThrusterParams", "list_presets"]

#: Preset used when no thruster parameters are given.
DEFAULT_PRESET = "tecnadyne-2010"


@dataclass(frozen=True)
class ThrusterParams:
    """Parameters of one thruster (Healey model, paper sec. 7.2), SI units.

    Parameters
    ----------
    name
        Preset name or a free label.
    rho
        Water density ``rho`` [kg/m^3].
    radius
        Propeller radius ``r`` [m].
    duct_area
        Thruster duct area ``A`` [m^2] (also the reference area of ``L`` and ``D``).
    efficiency
        Propeller efficiency ``eta`` [-], in (0, 1].
    pitch
        Mean pitch angle of the blades ``gamma`` [rad], in (0, pi/2).
    alpha1
        Steady torque per unit thrust ``alpha_1`` [N m / N = m] (eq. 45).
    torque_constant
        Motor torque constant ``K_t`` [N m/A].
    friction
        Motor viscous friction ``K_f`` [N m s/rad].
    feedback_gain
        Speed-loop gain ``K_fb`` [N m s/rad] (eq. 45, corrected).
    inertia
        Rotor + propeller + entrained water inertia ``I`` [kg m^2].
    resistance
        Motor resistance ``R_m`` [ohm].
    emf_constant
        Back-emf constant ``K_emf`` [V s/rad].
    max_current
        Drive current limit [A].
    max_voltage
        Supply voltage [V] (the drive cannot exceed it).
    max_thrust
        Rated maximum thrust [N] (the speed at which ``alpha_2 Omega^2 = max_thrust`` is
        the rated maximum speed).
    time_constant
        Time constant [s] of the first-order equivalent
        (:class:`~models.thrusters.FirstOrderThruster`); for the presets, the measured
        63 % rise time of the Healey model at full step.
    lift_coefficient, drag_coefficient
        Amplitudes ``C_L``, ``C_D`` of ``C_L sin 2 alpha`` and ``C_D (1 - cos 2 alpha)``
        [-]. ``None`` (default): the values consistent with ``alpha_1`` and ``alpha_2``
        (:meth:`consistent_blade_coefficients`), which make the steady state exact. The
        effective values are the properties ``C_L`` and ``C_D`` (so that
        ``dataclasses.replace(params, radius=...)`` re-derives them).
    friction_feedforward
        Add ``K_f Omega_r`` to the commanded motor torque (see
        :mod:`models.thrusters.healey`).
    smoothing_thrust, smoothing_speed, smoothing_current
        ``eps_F`` [N], ``eps_v`` [m/s], ``eps_i`` [A] of the smooth sign/abs/clip;
        ``None``: ``1e-4 max_thrust``, ``1e-3 * 0.7 r Omega_max``, ``0.02 max_current``
        (effective values: the properties ``eps_F``, ``eps_v``, ``eps_i``).
    thrust_limits
        ``(lo, hi)`` [N], ``lo <= 0 <= hi``, ``lo < hi``: the drive limits the propeller
        speed so that the delivered thrust stays inside them at the present inflow (the
        Healey model's speed limit, see :mod:`models.thrusters.healey`). ``None``
        (default): no speed limit, only the current and voltage limits. The simulator
        sets it to the robot's actuator limits.
    """

    name: str
    rho: float
    radius: float
    duct_area: float
    efficiency: float
    pitch: float
    alpha1: float
    torque_constant: float
    friction: float
    feedback_gain: float
    inertia: float
    resistance: float
    emf_constant: float
    max_current: float
    max_voltage: float
    max_thrust: float
    time_constant: float = 0.1
    lift_coefficient: float | None = None
    drag_coefficient: float | None = None
    friction_feedforward: bool = True
    smoothing_thrust: float | None = None
    smoothing_speed: float | None = None
    smoothing_current: float | None = None
    thrust_limits: tuple[float, float] | None = None
    notes: str = field(default="", compare=False, repr=False)

    def __post_init__(self) -> None:
        positive = (
            ("rho", self.rho, "(0, inf) kg/m^3"),
            ("radius", self.radius, "(0, inf) m"),
            ("duct_area", self.duct_area, "(0, inf) m^2"),
            ("alpha1", self.alpha1, "(0, inf) m"),
            ("torque_constant", self.torque_constant, "(0, inf) N m/A"),
            ("inertia", self.inertia, "(0, inf) kg m^2"),
            ("resistance", self.resistance, "(0, inf) ohm"),
            ("emf_constant", self.emf_constant, "(0, inf) V s/rad"),
            ("max_current", self.max_current, "(0, inf) A"),
            ("max_voltage", self.max_voltage, "(0, inf) V"),
            ("max_thrust", self.max_thrust, "(0, inf) N"),
            ("time_constant", self.time_constant, "(0, inf) s"),
        )
        for key, value, allowed in positive:
            self._check(key, value, allowed, lambda v: v > 0.0)
        for key, value in (("friction", self.friction), ("feedback_gain", self.feedback_gain)):
            self._check(key, value, "[0, inf) N m s/rad", lambda v: v >= 0.0)
        self._check("efficiency", self.efficiency, "(0, 1]", lambda v: 0.0 < v <= 1.0)
        self._check("pitch", self.pitch, "(0, pi/2) rad", lambda v: 0.0 < v < math.pi / 2)
        for key in (
            "lift_coefficient",
            "drag_coefficient",
            "smoothing_thrust",
            "smoothing_speed",
            "smoothing_current",
        ):
            if getattr(self, key) is not None:
                self._check(key, getattr(self, key), "(0, inf) or None", lambda v: v > 0.0)
        if self.thrust_limits is not None:
            self._check_thrust_limits()
        # The rated point must be reachable inside the drive limits.
        i_max_thrust = self.steady_current(self.max_thrust)
        if i_max_thrust >= self.max_current:
            raise RobotDescriptionError(
                f"thruster {self.name!r}: max_thrust {self.max_thrust:g} N needs "
                f"{i_max_thrust:.4g} A in steady state; max_current {self.max_current:g} A "
                "must exceed it",
                field="thruster_params.max_current",
            )
        v_max_thrust = self.steady_voltage(self.max_thrust)
        if v_max_thrust >= self.max_voltage:
            raise RobotDescriptionError(
                f"thruster {self.name!r}: max_thrust {self.max_thrust:g} N needs "
                f"{v_max_thrust:.4g} V in steady state; max_voltage {self.max_voltage:g} V "
                "must exceed it",
                field="thruster_params.max_voltage",
            )

    def _check(self, key: str, value: Any, allowed: str, ok: Callable[[float], bool]) -> None:
        good = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not good or not math.isfinite(value) or not ok(float(value)):
            raise RobotDescriptionError(
                f"thruster {self.name!r}: {key} = {value!r} is out of range; allowed {allowed}",
                field=f"thruster_params.{key}",
            )

    def _check_thrust_limits(self) -> None:
        lim = self.thrust_limits
        try:
            lo, hi = (float(v) for v in lim)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            lo = hi = math.nan
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= 0.0 <= hi and lo < hi):
            raise RobotDescriptionError(
                f"thruster {self.name!r}: thrust_limits = {lim!r} is out of range; allowed "
                "(lo, hi) [N] with lo <= 0 <= hi, lo < hi, or None",
                field="thruster_params.thrust_limits",
            )

    # -- derived quantities ---------------------------------------------------------------
    @property
    def alpha2(self) -> float:
        """``alpha_2 = rho A r^2 eta^2 tan^2 gamma`` [N s^2/rad^2] (thrust = alpha_2 Omega^2)."""
        return (
            self.rho
            * self.duct_area
            * self.radius**2
            * self.efficiency**2
            * math.tan(self.pitch) ** 2
        )

    @property
    def max_speed(self) -> float:
        """Rated propeller speed ``sqrt(max_thrust / alpha_2)`` [rad/s] (eq. 44)."""
        return math.sqrt(self.max_thrust / self.alpha2)

    @property
    def C_L(self) -> float:
        """Effective lift amplitude: ``lift_coefficient`` or the consistent value."""
        if self.lift_coefficient is not None:
            return float(self.lift_coefficient)
        return self.consistent_blade_coefficients()[0]

    @property
    def C_D(self) -> float:
        """Effective drag amplitude: ``drag_coefficient`` or the consistent value."""
        if self.drag_coefficient is not None:
            return float(self.drag_coefficient)
        return self.consistent_blade_coefficients()[1]

    @property
    def eps_F(self) -> float:
        """Effective thrust smoothing [N]: ``smoothing_thrust`` or ``1e-4 max_thrust``."""
        if self.smoothing_thrust is not None:
            return float(self.smoothing_thrust)
        return 1e-4 * self.max_thrust

    @property
    def eps_v(self) -> float:
        """Effective speed smoothing [m/s]: ``smoothing_speed`` or ``1e-3 * 0.7 r Omega_max``."""
        if self.smoothing_speed is not None:
            return float(self.smoothing_speed)
        return 1e-3 * 0.7 * self.radius * self.max_speed

    @property
    def eps_i(self) -> float:
        """Effective current smoothing [A]: ``smoothing_current`` or ``0.02 max_current``."""
        if self.smoothing_current is not None:
            return float(self.smoothing_current)
        return 0.02 * self.max_current

    def consistent_blade_coefficients(self) -> tuple[float, float]:
        """``(C_L, C_D)`` for which the blade model reproduces ``alpha_2`` and ``alpha_1``.

        At ``u = 0``: ``L = 1/2 rho A (0.7 r Omega)^2 C_L sin 2 gamma = alpha_2 Omega^2`` and
        ``Q / L = 0.7 r (C_D / C_L) tan gamma = alpha_1``.
        """
        k = 0.5 * self.rho * self.duct_area * (0.7 * self.radius) ** 2
        c_l = self.alpha2 / (k * math.sin(2.0 * self.pitch))
        c_d = self.alpha1 * c_l / (0.7 * self.radius * math.tan(self.pitch))
        return c_l, c_d

    def steady_current(self, thrust: float) -> float:
        """Ideal (unsmoothed) steady current ``(alpha_1 |F| + K_f Omega_r) / K_t`` [A]."""
        f = abs(float(thrust))
        return (self.alpha1 * f + self.friction * math.sqrt(f / self.alpha2)) / self.torque_constant

    def steady_voltage(self, thrust: float) -> float:
        """Ideal steady voltage ``R_m i + K_emf Omega_r`` [V] at thrust ``|F|``."""
        f = abs(float(thrust))
        omega = math.sqrt(f / self.alpha2)
        return self.resistance * self.steady_current(f) + self.emf_constant * omega

    def steady_power(self, thrust: float) -> float:
        """Ideal steady electrical power ``V_m i_m`` [W] at thrust ``|F|`` and ``u = 0``."""
        return self.steady_voltage(thrust) * self.steady_current(thrust)

    def power_coefficient(self) -> float:
        """``k`` [W/N^1.5] of the momentum-theory estimate ``P = k |F|^1.5``.

        Calibrated so that ``P(max_thrust)`` equals :meth:`steady_power` at ``max_thrust``.
        """
        return self.steady_power(self.max_thrust) / self.max_thrust**1.5

    # -- presets -----------------------------------------------------------------------
    @classmethod
    def preset(cls, name: str) -> ThrusterParams:
        """A documented parameter set by name (see :func:`list_presets`).

        Raises
        ------
        UnknownNameError
            If ``name`` is not a preset; the message lists the presets.
        RobotDescriptionError
            If the preset file is not valid TOML or breaks the schema (names the key).
        """
        return _load_preset(name)

    @classmethod
    def list_presets(cls) -> list[str]:
        """Names of the thruster parameter presets."""
        return list_presets()


@functools.cache
def _load_preset(name: str) -> ThrusterParams:
    """The preset ``name``, read once per process (the result is frozen, safe to share)."""
    names = list_presets()
    if name not in names:
        raise UnknownNameError(
            f"unknown thruster preset {name!r}; available: {names}",
            field="thruster_params",
        )
    return _read_preset(_presets_dir() / f"{name}.toml")


def _presets_dir() -> Path:
    return Path(str(resources.files("models.thrusters") / "presets"))


def list_presets() -> list[str]:
    """Names of the thruster parameter presets (for ``ThrusterParams.preset``)."""
    return sorted(p.stem for p in _presets_dir().glob("*.toml"))


def _read_preset(path: Path) -> ThrusterParams:
    """Parse one preset file: every :class:`ThrusterParams` field but ``name`` (the stem).

    Fields without a default are required; ``friction_feedforward`` is a boolean,
    ``notes`` a string, the rest numbers (ranges are checked by :class:`ThrusterParams`).
    """
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RobotDescriptionError(f"{path.name}: not valid TOML: {exc}", field=None) from exc
    r = FieldReader(data, "thruster_params", RobotDescriptionError, path.name)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(ThrusterParams):
        if f.name == "name":
            continue
        required = f.default is dataclasses.MISSING
        if not required and not r.has(f.name):
            continue
        if f.name == "thrust_limits":
            values[f.name] = tuple(float(v) for v in r.limits(f.name))
        elif f.type == "bool":
            values[f.name] = r.boolean(f.name)
        elif f.type == "str":
            values[f.name] = r.string(f.name)
        else:
            values[f.name] = r.number(f.name)
    r.reject_unknown()
    return ThrusterParams(name=path.stem, **values)

"""The frozen robot description: ``Vehicle``, ``Thruster``, ``Link``, ``Joint``, ``Robot``.

Build one from a robot file with :func:`models.load_robot` (:mod:`models.robot_file`
holds the schema and its validation).

Frames: vehicle body frame x forward, y starboard, z down, origin at the hull's
geometric centre. Each joint's frame is placed by ``origin_xyz`` / ``origin_rpy``
relative to its parent (the body frame for the first joint, the previous link frame
afterwards), then rotated by the joint angle about ``axis``; the link frame coincides
with it and the link (a cylinder) runs along its +x axis from the joint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from models._arrays import readonly as _frozen
from models.errors import InvalidRequestError
from models.hydrodynamics import cylinder_added_mass
from models.ranges import MAX_ACTUATOR_LIMIT, MIN_LIMIT_SPAN
from models.thrusters import allocation

__all__ = ["Joint", "Link", "Robot", "Thruster", "Vehicle"]


def rpy_to_matrix(rpy: Sequence[float]) -> np.ndarray:
    """Fixed-axis roll-pitch-yaw (URDF convention) ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class HullShape:
    """The hull's collision body, in the body frame (``[vehicle.collision]``).

    Attributes
    ----------
    kind : {"ellipsoid", "box", "capsule"}
    size : (3,) array [m]
        Semi-axes (ellipsoid), half extents (box), or ``[half_length, radius, radius]``
        (capsule along body x).
    center : (3,) array [m]
    """

    kind: str
    size: np.ndarray
    center: np.ndarray


@dataclass(frozen=True)
class Vehicle:
    """The vehicle (floating base). All vectors in the body frame, about its origin.

    Attributes
    ----------
    mass : float
        Dry mass [kg].
    volume : float
        Displaced volume [m^3] (buoyancy ``rho g volume``).
    r_cg, r_cb : (3,) arrays
        Centres of gravity and buoyancy [m].
    inertia_cg : (3, 3) array
        Rigid-body inertia about the centre of gravity [kg m^2].
    added_mass : (6, 6) array
        Added-mass matrix (positive, about the origin) [kg, kg m, kg m^2].
    linear_damping : (6, 6) array
        ``D_l`` [N s/m, N m s] (force ``-D_l nu``).
    quadratic_damping : (6,) array
        ``D_q`` [N s^2/m^2, N m s^2] (force ``-D_q * |nu| * nu``).
    semi_axes : (3,) array or None
        Ellipsoid semi-axes [m] if the shape was given (used for URDF/plots).
    collision : HullShape or None
        The hull's collision body if ``[vehicle.collision]`` gives one (else the
        ``semi_axes`` ellipsoid is used, see :func:`models.geometry.hull_shape`).
    """

    mass: float
    volume: float
    r_cg: np.ndarray
    r_cb: np.ndarray
    inertia_cg: np.ndarray
    added_mass: np.ndarray
    linear_damping: np.ndarray
    quadratic_damping: np.ndarray
    semi_axes: np.ndarray | None = None
    collision: HullShape | None = None


@dataclass(frozen=True)
class Thruster:
    """A thruster: ``position`` [m] and unit ``direction`` in the body frame, ``limits`` [N]."""

    name: str
    position: np.ndarray
    direction: np.ndarray
    limits: np.ndarray
    model: str = "tecnadyne-2010"


@dataclass(frozen=True)
class Link:
    """A cylindrical link along its frame's +x axis.

    Attributes
    ----------
    length, radius : float
        [m].
    mass : float
        [kg].
    r_cg, r_cb : (3,) arrays
        Centres of gravity / buoyancy in the link frame [m] (default ``[L/2, 0, 0]``).
    inertia_cg : (3, 3)
        Inertia about the centre of gravity [kg m^2] (solid cylinder unless given).
    volume : float
        Displaced volume [m^3] (``pi R^2 L`` unless given).
    normal_drag_coefficient, axial_drag_coefficient, added_mass_coefficient : float
        ``C_n`` (on the diameter, per unit length), ``C_a`` (on the end area ``pi R^2``),
        ``C_m`` (normal added mass per unit length ``C_m rho pi R^2``).
    """

    length: float
    radius: float
    mass: float
    r_cg: np.ndarray
    r_cb: np.ndarray
    inertia_cg: np.ndarray
    volume: float
    normal_drag_coefficient: float = 1.1
    axial_drag_coefficient: float = 0.1
    added_mass_coefficient: float = 1.0


@dataclass(frozen=True)
class Joint:
    """A revolute joint and the link it carries.

    ``origin_xyz`` [m] / ``origin_rpy`` [rad] place the joint frame in the parent frame;
    ``axis`` is a unit vector in the joint frame; ``limits`` [rad]; ``torque_limits``
    [N m] of its motor; ``home`` [rad] the default configuration.
    """

    name: str
    origin_xyz: np.ndarray
    origin_rpy: np.ndarray
    axis: np.ndarray
    limits: np.ndarray
    torque_limits: np.ndarray
    home: float
    link: Link

    @property
    def R_parent_to_joint(self) -> np.ndarray:
        """Rotation of the joint frame (at zero angle) expressed in the parent frame."""
        return rpy_to_matrix(self.origin_rpy)


@dataclass(frozen=True)
class Robot:
    """A validated, immutable UVMS description. Build with :func:`models.load_robot`.

    Generalised coordinates ``q = [x, y, z, phi, theta, psi, q_1..q_n]`` and actuators
    ``F = [thrusters..., joint motors...]`` (see the design notes).
    """

    name: str
    description: str
    vehicle: Vehicle
    thrusters: tuple[Thruster, ...]
    joints: tuple[Joint, ...]
    ee_offset: np.ndarray
    home_pose: np.ndarray
    water_density: float = 1025.0
    gravity: float = 9.81
    source: str = ""
    _file_limits: np.ndarray | None = field(default=None, repr=False, compare=False)
    _derived: dict = field(default_factory=dict, repr=False, compare=False)

    # -- sizes and names --------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        return len(self.joints)

    @property
    def n_dof(self) -> int:
        """``6 + n``: length of ``q``, ``w`` and ``tau``."""
        return 6 + len(self.joints)

    @property
    def n_thrusters(self) -> int:
        return len(self.thrusters)

    @property
    def n_actuators(self) -> int:
        """``p``: thrusters then joint motors."""
        return len(self.thrusters) + len(self.joints)

    @property
    def actuator_names(self) -> list[str]:
        return [t.name for t in self.thrusters] + [j.name for j in self.joints]

    @property
    def dof_names(self) -> list[str]:
        return ["x", "y", "z", "roll", "pitch", "yaw"] + [j.name for j in self.joints]

    @property
    def actuator_limits(self) -> np.ndarray:
        """(p, 2) array of ``[min, max]`` per actuator [N or N m] (read-only)."""
        if "limits" not in self._derived:
            lim = [t.limits for t in self.thrusters] + [j.torque_limits for j in self.joints]
            self._derived["limits"] = _frozen(np.array(lim).reshape(-1, 2))
        return self._derived["limits"]

    @property
    def joint_limits(self) -> np.ndarray:
        """(n, 2) joint angle limits [rad]."""
        return _frozen(np.array([j.limits for j in self.joints]).reshape(-1, 2))

    @property
    def home_q(self) -> np.ndarray:
        """Default start configuration ``[home_pose, joint homes]`` (6+n,)."""
        return _frozen(np.concatenate([self.home_pose, [j.home for j in self.joints]]))

    @property
    def thruster_matrix(self) -> np.ndarray:
        """(6, p_t): body-frame force and moment of each thruster per newton."""
        return allocation.thruster_matrix(
            [t.position for t in self.thrusters], [t.direction for t in self.thrusters]
        )

    @property
    def allocation_matrix(self) -> np.ndarray:
        """``E`` ((6+n) x p): ``tau = E F`` (thrusters, then one motor per joint)."""
        if "E" not in self._derived:
            E = allocation.allocation_matrix(self.thruster_matrix, self.n_joints)
            self._derived["E"] = _frozen(E)
        return self._derived["E"]

    # -- actuators and faults ---------------------------------------------------------
    def actuator_index(self, actuator: int | str, field: str = "actuator") -> int:
        """Index of an actuator given by 0-based index or by name."""
        return allocation.actuator_index(
            actuator, self.actuator_names, robot=self.name, field=field
        )

    def normalize_faults(self, faults: Any) -> tuple[tuple[int, float], ...]:
        """Validate a fault schedule into ``((index, time_s), ...)`` sorted by time.

        Accepts ``[(actuator, time), ...]`` or ``[{"actuator": ..., "time": ...}, ...]``.
        """
        return allocation.normalize_faults(faults, self.actuator_names, robot=self.name)

    def fault_mask(self, faults: Any, t: float | np.ndarray) -> np.ndarray:
        """0/1 health mask over actuators at time(s) ``t``: (p,) or (len(t), p).

        An actuator is failed (0) from its fault time on (``t >= time``).
        """
        return allocation.fault_mask(self.normalize_faults(faults), self.n_actuators, t)

    def with_actuator_limits(self, limits: Any) -> Robot:
        """A copy with new actuator limits: a (p, 2) array or ``{name: [min, max]}``."""
        new = np.array(self.actuator_limits)
        if isinstance(limits, Mapping):
            for key, val in limits.items():
                idx = self.actuator_index(key, field=f"actuator_limits.{key}")
                new[idx] = _check_limits(val, f"actuator_limits.{key}", InvalidRequestError)
        else:
            arr = np.asarray(limits, dtype=float)
            if arr.shape != new.shape:
                raise InvalidRequestError(
                    f"actuator_limits: must have shape [{self.n_actuators}, 2], "
                    f"got {list(arr.shape)}",
                    field="actuator_limits",
                )
            for i in range(len(arr)):
                new[i] = _check_limits(arr[i], f"actuator_limits[{i}]", InvalidRequestError)
        thrusters = tuple(replace(t, limits=_frozen(new[i])) for i, t in enumerate(self.thrusters))
        pt = self.n_thrusters
        joints = tuple(
            replace(j, torque_limits=_frozen(new[pt + i])) for i, j in enumerate(self.joints)
        )
        return replace(
            self,
            thrusters=thrusters,
            joints=joints,
            _file_limits=self.file_actuator_limits,
            _derived={},
        )

    @property
    def file_actuator_limits(self) -> np.ndarray:
        """(p, 2) the actuator limits of the robot file, before any
        :meth:`with_actuator_limits` override (what scalings that must not depend on a
        request's limits use)."""
        return self._file_limits if self._file_limits is not None else self.actuator_limits

    # -- exports ----------------------------------------------------------------------
    def to_urdf(self) -> str:
        """The rigid-body chain as URDF text (see :mod:`models.urdf`)."""
        from models.urdf import robot_to_urdf

        return robot_to_urdf(self)

    def fingerprint(self, actuator_limits: bool = True) -> str:
        """A stable hash of every number of the description (cache key); without the
        actuator limits (thrust and joint torque limits) when ``actuator_limits`` is False,
        for what only ever takes them as numbers."""
        import hashlib

        h = hashlib.sha256()
        skip = set() if actuator_limits else {(Thruster, "limits"), (Joint, "torque_limits")}

        def feed(obj: Any) -> None:
            if isinstance(obj, np.ndarray):
                h.update(np.ascontiguousarray(obj, dtype=float).tobytes())
            elif isinstance(obj, tuple | list):
                for o in obj:
                    feed(o)
            elif hasattr(obj, "__dataclass_fields__"):
                for name in obj.__dataclass_fields__:
                    if not name.startswith("_") and name != "source":
                        if (type(obj), name) not in skip:
                            feed(getattr(obj, name))
            else:
                h.update(repr(obj).encode())

        feed(self)
        return h.hexdigest()[:16]


def _check_limits(value: Any, fld: str, error_cls: type) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error_cls(f"{fld}: must be [min, max], got {value!r}", field=fld) from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or not arr[0] < arr[1]:
        raise error_cls(
            f"{fld}: must be [min, max] with finite min < max, got {value!r}", field=fld
        )
    if np.abs(arr).max() > MAX_ACTUATOR_LIMIT or arr[1] - arr[0] < MIN_LIMIT_SPAN:
        raise error_cls(
            f"{fld}: [{arr[0]:.4g}, {arr[1]:.4g}] is out of range: min < max must lie within "
            f"+-{MAX_ACTUATOR_LIMIT:g} and max - min be at least {MIN_LIMIT_SPAN:g} [N or N m]",
            field=fld,
        )
    return arr


def link_added_mass(link: Link, rho: float) -> np.ndarray:
    """6x6 added mass of a link about its joint origin (strip theory)."""
    return cylinder_added_mass(link.length, link.radius, link.added_mass_coefficient, rho)

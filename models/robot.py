"""Robot descriptions: the TOML schema, its validation, and the frozen ``Robot``.

A robot file has the tables ``[robot]`` (name, description), ``[environment]``
(``water_density`` [kg/m^3], ``gravity`` [m/s^2]), ``[vehicle]`` (mass, buoyancy,
centres, inertia, added mass, damping, or a ``[vehicle.shape]`` from which they are
computed), ``[[thrusters]]`` and ``[[joints]]`` (each with a ``[joints.link]``).
See ``models/presets/paper-uvms.toml`` for a fully commented example; every key is
documented in the README's robot-file section. Unknown keys are errors.

Frames: vehicle body frame x forward, y starboard, z down, origin at the hull's
geometric centre. Each joint's frame is placed by ``origin_xyz`` / ``origin_rpy``
relative to its parent (the body frame for the first joint, the previous link frame
afterwards), then rotated by the joint angle about ``axis``; the link frame coincides
with it and the link (a cylinder) runs along its +x axis from the joint.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from models._arrays import readonly as _frozen
from models._fields import FieldReader
from models.errors import InvalidRequestError, RobotDescriptionError, UnknownNameError
from models.hydrodynamics import (
    cylinder_added_mass,
    ellipsoid_damping,
    ellipsoid_inertia,
    spheroid_added_mass,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "Joint",
    "Link",
    "Robot",
    "Thruster",
    "Vehicle",
    "list_robots",
    "load_robot",
    "parse_robot",
]

_UNIT_TOL = 1e-6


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
    """A validated, immutable UVMS description. Build with :func:`load_robot`.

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
        cols = [
            np.concatenate([t.direction, np.cross(t.position, t.direction)]) for t in self.thrusters
        ]
        return np.array(cols).T.reshape(6, -1)

    @property
    def allocation_matrix(self) -> np.ndarray:
        """``E`` ((6+n) x p): ``tau = E F`` (thrusters, then one motor per joint)."""
        if "E" not in self._derived:
            n, pt = self.n_joints, self.n_thrusters
            E = np.zeros((6 + n, pt + n))
            E[:6, :pt] = self.thruster_matrix
            E[6:, pt:] = np.eye(n)
            self._derived["E"] = _frozen(E)
        return self._derived["E"]

    # -- actuators and faults ---------------------------------------------------------
    def actuator_index(self, actuator: int | str, field: str = "actuator") -> int:
        """Index of an actuator given by 0-based index or by name."""
        names = self.actuator_names
        if isinstance(actuator, bool):
            raise InvalidRequestError(f"{field}: must be an index or a name", field=field)
        if isinstance(actuator, int | np.integer):
            if not 0 <= int(actuator) < len(names):
                raise InvalidRequestError(
                    f"{field}: actuator index {actuator} out of range [0, {len(names) - 1}] "
                    f"for robot {self.name!r}",
                    field=field,
                )
            return int(actuator)
        if isinstance(actuator, str):
            if actuator not in names:
                raise UnknownNameError(
                    f"{field}: unknown actuator {actuator!r}; robot {self.name!r} has {names}",
                    field=field,
                )
            return names.index(actuator)
        raise InvalidRequestError(
            f"{field}: must be an actuator index or name, got {actuator!r}", field=field
        )

    def normalize_faults(self, faults: Any) -> tuple[tuple[int, float], ...]:
        """Validate a fault schedule into ``((index, time_s), ...)`` sorted by time.

        Accepts ``[(actuator, time), ...]`` or ``[{"actuator": ..., "time": ...}, ...]``.
        """
        if faults is None:
            return ()
        out = []
        for i, item in enumerate(faults):
            fld = f"faults[{i}]"
            if isinstance(item, Mapping):
                unknown = set(item) - {"actuator", "time"}
                if unknown:
                    raise InvalidRequestError(
                        f"{fld}: unknown key {sorted(unknown)[0]!r}; allowed: actuator, time",
                        field=fld,
                    )
                if "actuator" not in item:
                    raise InvalidRequestError(
                        f"{fld}.actuator: is required", field=f"{fld}.actuator"
                    )
                act, t = item["actuator"], item.get("time", 0.0)
            else:
                try:
                    act, t = item
                except (TypeError, ValueError):
                    raise InvalidRequestError(
                        f"{fld}: must be (actuator, time_s), got {item!r}", field=fld
                    ) from None
            idx = self.actuator_index(act, field=f"{fld}.actuator")
            if (
                isinstance(t, bool)
                or not isinstance(t, int | float | np.floating)
                or not (math.isfinite(float(t)) and float(t) >= 0.0)
            ):
                raise InvalidRequestError(
                    f"{fld}.time: must be a finite time >= 0 s, got {t!r}", field=f"{fld}.time"
                )
            out.append((idx, float(t)))
        return tuple(sorted(out, key=lambda f: (f[1], f[0])))

    def fault_mask(self, faults: Any, t: float | np.ndarray) -> np.ndarray:
        """0/1 health mask over actuators at time(s) ``t``: (p,) or (len(t), p).

        An actuator is failed (0) from its fault time on (``t >= time``).
        """
        faults = self.normalize_faults(faults)
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        mask = np.ones((tt.size, self.n_actuators))
        for idx, tf in faults:
            mask[tt >= tf, idx] = 0.0
        return mask[0] if np.ndim(t) == 0 else mask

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
        return replace(self, thrusters=thrusters, joints=joints, _derived={})

    # -- exports ----------------------------------------------------------------------
    def to_urdf(self) -> str:
        """The rigid-body chain as URDF text (see :mod:`models.urdf`)."""
        from models.urdf import robot_to_urdf

        return robot_to_urdf(self)

    def fingerprint(self) -> str:
        """A stable hash of every number of the description (cache key)."""
        import hashlib

        h = hashlib.sha256()

        def feed(obj: Any) -> None:
            if isinstance(obj, np.ndarray):
                h.update(np.ascontiguousarray(obj, dtype=float).tobytes())
            elif isinstance(obj, tuple | list):
                for o in obj:
                    feed(o)
            elif hasattr(obj, "__dataclass_fields__"):
                for name in obj.__dataclass_fields__:
                    if not name.startswith("_") and name != "source":
                        feed(getattr(obj, name))
            else:
                h.update(repr(obj).encode())

        feed(self)
        return h.hexdigest()[:16]


# ---------------------------------------------------------------------------------------
# loading


def _presets_dir() -> Path:
    return Path(str(resources.files("models") / "presets"))


def list_robots() -> list[str]:
    """Names of the preset robots shipped with the package."""
    return sorted(p.stem for p in _presets_dir().glob("*.toml"))


def load_robot(name_or_path: str | os.PathLike) -> Robot:
    """Load and validate a robot: a preset name (see :func:`list_robots`) or a TOML path.

    Raises
    ------
    UnknownNameError
        Neither a preset nor an existing file.
    RobotDescriptionError
        The file is not valid TOML or violates the schema (the message names the file
        and the field).
    """
    text_name = os.fspath(name_or_path)
    preset = _presets_dir() / f"{text_name}.toml"
    path = preset if preset.is_file() else Path(text_name)
    if not path.is_file():
        raise UnknownNameError(
            f"robot {text_name!r}: no such preset or file; presets: {list_robots()}",
            field="robot",
        )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise RobotDescriptionError(f"{path.name}: not valid TOML: {exc}", field=None) from exc
    return parse_robot(data, source=path.name)


def parse_robot(data: Mapping[str, Any], source: str = "<dict>") -> Robot:
    """Validate a parsed robot description (the TOML tables as a dict)."""
    root = FieldReader(data, "", RobotDescriptionError, source)
    meta = root.sub("robot", required=True)
    name = meta.string("name")
    description = meta.string("description", "")
    meta.reject_unknown()

    env = root.sub("environment")
    rho, g = 1025.0, 9.81
    if env is not None:
        rho = env.number("water_density", 1025.0, min=0.0, strict_min=True)
        g = env.number("gravity", 9.81, min=0.0)
        env.reject_unknown()

    vehicle = _parse_vehicle(root.sub("vehicle", required=True), rho)
    thrusters = tuple(_parse_thruster(r) for r in root.subs("thrusters"))
    if not thrusters:
        root.fail("thrusters", "at least one [[thrusters]] entry is required")
    names = [t.name for t in thrusters]
    joints = []
    for i, r in enumerate(root.subs("joints")):
        joints.append(
            _parse_joint(
                r, rho, first=(i == 0), parent_length=(joints[-1].link.length if joints else 0.0)
            )
        )
    names += [j.name for j in joints]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        root.fail("thrusters/joints", f"actuator names must be unique, {dup[0]!r} repeats")

    default_ee = [joints[-1].link.length, 0.0, 0.0] if joints else [0.0, 0.0, 0.0]
    ee = root.sub("end_effector")
    if ee is not None:
        ee_offset = ee.array("offset", (3,), default_ee)
        ee.reject_unknown()
    else:
        ee_offset = np.array(default_ee, dtype=float)

    home = root.sub("home")
    home_pose = np.zeros(6)
    if home is not None:
        home_pose[:3] = home.array("position", (3,), [0.0, 0.0, 0.0])
        home_pose[3:] = home.angle_array("attitude", (3,), [0.0, 0.0, 0.0])
        home.reject_unknown()
        if abs(home_pose[4]) >= math.pi / 2 - 1e-3:
            home.fail(
                home.field("attitude"), "pitch must be inside (-90, 90) deg (Euler singularity)"
            )
    root.reject_unknown()

    robot = Robot(
        name=name,
        description=description,
        vehicle=vehicle,
        thrusters=thrusters,
        joints=tuple(joints),
        ee_offset=_frozen(ee_offset),
        home_pose=_frozen(home_pose),
        water_density=rho,
        gravity=g,
        source=source,
    )
    _check_authority(robot, root)
    return robot


def _check_limits(value: Any, fld: str, error_cls: type) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error_cls(f"{fld}: must be [min, max], got {value!r}", field=fld) from None
    if arr.shape != (2,) or not np.all(np.isfinite(arr)) or not arr[0] < arr[1]:
        raise error_cls(
            f"{fld}: must be [min, max] with finite min < max, got {value!r}", field=fld
        )
    return arr


def _parse_vehicle(r: FieldReader, rho: float) -> Vehicle:
    mass = r.number("mass", min=0.0, strict_min=True)
    shape = r.sub("shape")
    semi_axes = None
    drag_cd = None
    if shape is not None:
        shape.string("type", "ellipsoid", choices=["ellipsoid"])
        semi_axes = shape.array("semi_axes", (3,), min=0.0)
        if np.any(semi_axes <= 0):
            shape.fail(shape.field("semi_axes"), f"must be > 0 m, got {semi_axes.tolist()}")
        drag_cd = shape.array("drag_coefficients", (3,), [0.2, 0.6, 0.6], min=0.0)
        shape.reject_unknown()

    if r.has("volume") and r.has("buoyancy"):
        r.fail(r.field("buoyancy"), "give either volume [m^3] or buoyancy [N], not both")
    if r.has("buoyancy"):
        volume = r.number("buoyancy", min=0.0) / (rho * 9.81)
    elif r.has("volume"):
        volume = r.number("volume", min=0.0)
    elif semi_axes is not None:
        volume = 4.0 / 3.0 * math.pi * float(np.prod(semi_axes))
    else:
        r.fail(r.field("volume"), "is required (displaced volume [m^3]) unless a shape is given")
    r_cg = r.array("center_of_gravity", (3,), [0.0, 0.0, 0.0])
    r_cb = r.array("center_of_buoyancy", (3,), [0.0, 0.0, 0.0])

    if r.has("inertia"):
        inertia = _inertia(r, "inertia")
    elif semi_axes is not None:
        inertia = ellipsoid_inertia(mass, semi_axes)
    else:
        r.fail(
            r.field("inertia"), "is required (3x3 [kg m^2] about the CoG) unless a shape is given"
        )

    added = r.raw("added_mass", "lamb" if semi_axes is not None else None)
    if isinstance(added, str):
        if added != "lamb":
            r.fail(
                r.field("added_mass"), f"must be a 6x6 matrix, a 6-vector or 'lamb', got {added!r}"
            )
        if semi_axes is None:
            r.fail(r.field("added_mass"), "'lamb' needs [vehicle.shape] semi_axes")
        try:
            added_mass = spheroid_added_mass(semi_axes, rho)
        except ValueError as exc:
            r.fail(r.field("added_mass"), f"'lamb' needs a spheroid (a >= b == c): {exc}")
    elif added is None:
        added_mass = np.zeros((6, 6))
    else:
        added_mass = _matrix6(r, "added_mass", added)
        if not np.allclose(added_mass, added_mass.T, atol=1e-9):
            r.fail(r.field("added_mass"), "must be symmetric")
        if np.min(np.linalg.eigvalsh(added_mass)) < -1e-9:
            r.fail(
                r.field("added_mass"),
                "must be positive semi-definite (stored positive, e.g. [0][0] = -X_udot)",
            )

    lin = r.raw("linear_damping", [0.0] * 6)
    linear_damping = _matrix6(r, "linear_damping", lin)
    if np.min(np.linalg.eigvalsh(0.5 * (linear_damping + linear_damping.T))) < -1e-9:
        r.fail(r.field("linear_damping"), "must be positive semi-definite (dissipative)")
    if r.has("quadratic_damping"):
        quad = r.array("quadratic_damping", (6,), min=0.0)
    elif drag_cd is not None:
        quad = ellipsoid_damping(semi_axes, drag_cd, rho)
    else:
        quad = np.zeros(6)
    r.reject_unknown()
    return Vehicle(
        mass=mass,
        volume=volume,
        r_cg=_frozen(r_cg),
        r_cb=_frozen(r_cb),
        inertia_cg=_frozen(inertia),
        added_mass=_frozen(added_mass),
        linear_damping=_frozen(linear_damping),
        quadratic_damping=_frozen(quad),
        semi_axes=None if semi_axes is None else _frozen(semi_axes),
    )


def _matrix6(r: FieldReader, key: str, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float) if not isinstance(value, str) else None
    if arr is not None and arr.shape == (6,):
        arr = np.diag(arr)
    return r.check_array(r.field(key), value if arr is None else arr, (6, 6))


def _inertia(r: FieldReader, key: str) -> np.ndarray:
    value = r.raw(key)
    arr = np.asarray(value, dtype=float) if isinstance(value, list) else None
    if arr is not None and arr.shape == (3,):
        arr = np.diag(arr)
    inertia = r.check_array(r.field(key), value if arr is None else arr, (3, 3))
    if not np.allclose(inertia, inertia.T, atol=1e-9):
        r.fail(r.field(key), "must be symmetric")
    ev = np.linalg.eigvalsh(inertia)
    if ev[0] <= 0:
        r.fail(r.field(key), f"must be positive definite, eigenvalues {ev.tolist()}")
    if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
        r.fail(r.field(key), f"violates the triangle inequality of principal moments {ev.tolist()}")
    return inertia


def _unit(r: FieldReader, key: str, default: Any = None) -> np.ndarray:
    v = r.array(key, (3,), default)
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > _UNIT_TOL:
        r.fail(r.field(key), f"must be a unit vector (norm 1), got norm {norm:.6g}")
    return v


def _parse_thruster(r: FieldReader) -> Thruster:
    name = r.string("name")
    position = r.array("position", (3,))
    direction = _unit(r, "direction")
    limits = r.limits("limits")
    model = r.string("model", "tecnadyne-2010")
    r.reject_unknown()
    return Thruster(name, _frozen(position), _frozen(direction), _frozen(limits), model)


def _parse_joint(r: FieldReader, rho: float, first: bool, parent_length: float) -> Joint:
    name = r.string("name")
    if first and not r.has("origin_xyz"):
        r.fail(
            r.field("origin_xyz"),
            "is required for the first joint (the arm's mounting point in the body frame [m])",
        )
    origin_xyz = r.array("origin_xyz", (3,), [parent_length, 0.0, 0.0])
    origin_rpy = r.angle_array("origin_rpy", (3,), [0.0, 0.0, 0.0])
    axis = _unit(r, "axis", [0.0, 1.0, 0.0])
    lim_key = "limits_deg" if r.has("limits_deg") else "limits"
    lim = r.limits(lim_key, [-math.pi, math.pi])
    limits = np.deg2rad(lim) if lim_key == "limits_deg" else lim
    torque_limits = r.limits("torque_limits")
    home = r.angle("home", 0.0)
    if not limits[0] <= home <= limits[1]:
        r.fail(
            r.field("home"),
            f"must lie inside the joint limits [{limits[0]:.4g}, "
            f"{limits[1]:.4g}] rad, got {home:.4g}",
        )
    lr = r.sub("link", required=True)
    length = lr.number("length", min=0.0, strict_min=True)
    radius = lr.number("radius", min=0.0, strict_min=True)
    mass = lr.number("mass", min=0.0, strict_min=True)
    r_cg = lr.array("center_of_gravity", (3,), [length / 2, 0.0, 0.0])
    r_cb = lr.array("center_of_buoyancy", (3,), [length / 2, 0.0, 0.0])
    if lr.has("inertia"):
        inertia = _inertia(lr, "inertia")
    else:
        ixx = mass * radius**2 / 2.0
        iyy = mass * (3 * radius**2 + length**2) / 12.0
        inertia = np.diag([ixx, iyy, iyy])
    volume = lr.number("volume", math.pi * radius**2 * length, min=0.0)
    c_n = lr.number("normal_drag_coefficient", 1.1, min=0.0)
    c_a = lr.number("axial_drag_coefficient", 0.1, min=0.0)
    c_m = lr.number("added_mass_coefficient", 1.0, min=0.0)
    lr.reject_unknown()
    r.reject_unknown()
    link = Link(
        length, radius, mass, _frozen(r_cg), _frozen(r_cb), _frozen(inertia), volume, c_n, c_a, c_m
    )
    return Joint(
        name,
        _frozen(origin_xyz),
        _frozen(origin_rpy),
        _frozen(axis),
        _frozen(limits),
        _frozen(torque_limits),
        home,
        link,
    )


def _check_authority(robot: Robot, root: FieldReader) -> None:
    """Every body-frame force and moment direction must be producible by the thrusters."""
    T = robot.thruster_matrix
    s = np.linalg.svd(T, compute_uv=False)
    rank = int(np.sum(s > 1e-9 * max(s[0], 1.0)))
    if rank < 6:
        _, _, vt = np.linalg.svd(T.T)
        missing = vt[-1]
        labels = ["X", "Y", "Z", "K", "M", "N"]
        desc = " + ".join(f"{v:.2f} {lab}" for v, lab in zip(missing, labels) if abs(v) > 1e-6)
        root.fail(
            "thrusters",
            f"the thrusters span only {rank} of the 6 body-frame force/moment directions; "
            f"no thrust produces {desc} (X,Y,Z forces, K,M,N moments). Add or re-orient thrusters.",
        )
    # Each link must have a mass and volume that are physically sensible.
    for i, j in enumerate(robot.joints):
        if j.link.volume > 0 and j.link.mass / j.link.volume > 25000:
            root.fail(f"joints[{i}].link.mass", "density above 25000 kg/m^3 is not physical")


def link_added_mass(link: Link, rho: float) -> np.ndarray:
    """6x6 added mass of a link about its joint origin (strip theory)."""
    return cylinder_added_mass(link.length, link.radius, link.added_mass_coefficient, rho)

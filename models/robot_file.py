"""Robot files: the TOML schema, its validation, and the presets shipped as TOML.

A robot file has the tables ``[robot]`` (name, description), ``[environment]``
(``water_density`` [kg/m^3], ``gravity`` [m/s^2]), ``[vehicle]`` (mass, buoyancy,
centres, inertia, added mass, damping, or a ``[vehicle.shape]`` from which they are
computed), ``[[thrusters]]`` and ``[[joints]]`` (each with a ``[joints.link]``).
See ``models/presets/paper-uvms.toml`` for a fully commented example; every key is
documented in the README's robot-file section. Unknown keys are errors. Frames and the
meaning of every field: :mod:`models.robot`.

Every number has a physical range (:mod:`models.ranges`: masses up to 1e6 kg, offsets up
to 100 m, ...), names are plain names (``[A-Za-z0-9][A-Za-z0-9_.-]{0,63}``, never a
path), a thruster's ``model`` is a thruster preset (``models.thrusters.list_presets()``),
and a thruster set whose matrix has a smallest singular value below
``ranges.MIN_AUTHORITY`` loads with a :class:`~models.errors.WeakAuthorityWarning`.
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from models import ranges as R
from models._arrays import readonly as _frozen
from models._fields import FieldReader
from models.errors import RobotDescriptionError, UnknownNameError, WeakAuthorityWarning
from models.hydrodynamics import ellipsoid_damping, ellipsoid_inertia, spheroid_added_mass
from models.robot import HullShape, Joint, Link, Robot, Thruster, Vehicle
from models.thrusters.params import list_presets as thruster_presets

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["list_robots", "load_robot", "parse_robot"]

_UNIT_TOL = 1e-6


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
    except RecursionError:  # tomllib parses nested arrays recursively
        raise RobotDescriptionError(
            f"{path.name}: not a robot file: arrays or tables nested too deeply", field=None
        ) from None
    return parse_robot(data, source=path.name)


def parse_robot(data: Mapping[str, Any], source: str = "<dict>") -> Robot:
    """Validate a parsed robot description (the TOML tables as a dict)."""
    root = FieldReader(data, "", RobotDescriptionError, source)
    meta = root.sub("robot", required=True)
    name = meta.name("name")
    description = meta.string("description", "")
    meta.reject_unknown()

    env = root.sub("environment")
    rho, g = 1025.0, 9.81
    if env is not None:
        rho = env.number("water_density", 1025.0, min=R.DENSITY_RANGE[0], max=R.DENSITY_RANGE[1])
        g = env.number("gravity", 9.81, min=R.GRAVITY_RANGE[0], max=R.GRAVITY_RANGE[1])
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
        ee_offset = ee.array("offset", (3,), default_ee, abs_max=R.MAX_LENGTH)
        ee.reject_unknown()
    else:
        ee_offset = np.array(default_ee, dtype=float)

    home = root.sub("home")
    home_pose = np.zeros(6)
    if home is not None:
        home_pose[:3] = home.array("position", (3,), [0.0, 0.0, 0.0], abs_max=R.MAX_POSITION)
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


def _parse_vehicle(r: FieldReader, rho: float) -> Vehicle:
    mass = r.number("mass", min=0.0, max=R.MAX_MASS, strict_min=True)
    shape = r.sub("shape")
    semi_axes = None
    drag_cd = None
    if shape is not None:
        shape.string("type", "ellipsoid", choices=["ellipsoid"])
        semi_axes = shape.array("semi_axes", (3,), min=R.MIN_LENGTH, max=R.MAX_LENGTH)
        drag_cd = shape.array(
            "drag_coefficients", (3,), [0.2, 0.6, 0.6], min=0.0, max=R.MAX_COEFFICIENT
        )
        shape.reject_unknown()

    if r.has("volume") and r.has("buoyancy"):
        r.fail(r.field("buoyancy"), "give either volume [m^3] or buoyancy [N], not both")
    if r.has("buoyancy"):
        volume = r.number("buoyancy", min=0.0, max=R.MAX_VOLUME * rho * 9.81) / (rho * 9.81)
    elif r.has("volume"):
        volume = r.number("volume", min=0.0, max=R.MAX_VOLUME)
    elif semi_axes is not None:
        volume = 4.0 / 3.0 * math.pi * float(np.prod(semi_axes))
    else:
        r.fail(r.field("volume"), "is required (displaced volume [m^3]) unless a shape is given")
    r_cg = r.array("center_of_gravity", (3,), [0.0, 0.0, 0.0], abs_max=R.MAX_LENGTH)
    r_cb = r.array("center_of_buoyancy", (3,), [0.0, 0.0, 0.0], abs_max=R.MAX_LENGTH)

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
        quad = r.array("quadratic_damping", (6,), min=0.0, max=R.MAX_INERTIA)
    elif drag_cd is not None:
        quad = ellipsoid_damping(semi_axes, drag_cd, rho)
    else:
        quad = np.zeros(6)
    collision = _parse_collision(r.sub("collision"))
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
        collision=collision,
    )


def _parse_collision(c: FieldReader | None) -> HullShape | None:
    """``[vehicle.collision]``: the hull's collision body (default: the shape's ellipsoid)."""
    if c is None:
        return None
    kind = c.string("type", choices=["ellipsoid", "box", "capsule"])
    if kind in ("ellipsoid", "box"):
        key = "semi_axes" if kind == "ellipsoid" else "half_extents"
        size = c.array(key, (3,), min=R.MIN_LENGTH, max=R.MAX_LENGTH)
    else:
        length = c.number("length", min=R.MIN_LENGTH, max=R.MAX_LENGTH)
        radius = c.number("radius", min=R.MIN_LENGTH, max=R.MAX_LENGTH)
        size = np.array([0.5 * length, radius, radius])
    center = c.array("center", (3,), [0.0, 0.0, 0.0], abs_max=R.MAX_LENGTH)
    c.reject_unknown()
    return HullShape(kind, _frozen(size), _frozen(center))


def _as_diagonal(value: Any, n: int) -> Any:
    """``diag(value)`` for a list of ``n`` numbers, else ``value`` (checked by the caller)."""
    try:
        arr = np.asarray(value, dtype=float) if isinstance(value, list) else None
    except (TypeError, ValueError, OverflowError, RecursionError):
        return value
    return np.diag(arr) if arr is not None and arr.shape == (n,) else value


def _matrix6(r: FieldReader, key: str, value: Any) -> np.ndarray:
    return r.check_array(r.field(key), _as_diagonal(value, 6), (6, 6), abs_max=R.MAX_INERTIA)


def _inertia(r: FieldReader, key: str) -> np.ndarray:
    value = _as_diagonal(r.raw(key), 3)
    inertia = r.check_array(r.field(key), value, (3, 3), abs_max=R.MAX_INERTIA)
    if not np.allclose(inertia, inertia.T, atol=1e-9):
        r.fail(r.field(key), "must be symmetric")
    ev = np.linalg.eigvalsh(inertia)
    if ev[0] <= 0:
        r.fail(r.field(key), f"must be positive definite, eigenvalues {ev.tolist()}")
    if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
        r.fail(r.field(key), f"violates the triangle inequality of principal moments {ev.tolist()}")
    return inertia


def _unit(r: FieldReader, key: str, default: Any = None) -> np.ndarray:
    v = r.array(key, (3,), default, abs_max=2.0)
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > _UNIT_TOL:
        r.fail(r.field(key), f"must be a unit vector (norm 1), got norm {norm:.6g}")
    return v


def _actuator_limits(r: FieldReader, key: str, default: Any = None) -> np.ndarray:
    return r.limits(key, default, abs_max=R.MAX_ACTUATOR_LIMIT, min_span=R.MIN_LIMIT_SPAN)


def _parse_thruster(r: FieldReader) -> Thruster:
    name = r.name("name")
    position = r.array("position", (3,), abs_max=R.MAX_LENGTH)
    direction = _unit(r, "direction")
    limits = _actuator_limits(r, "limits")
    model = r.string("model", "tecnadyne-2010", choices=thruster_presets())
    r.reject_unknown()
    return Thruster(name, _frozen(position), _frozen(direction), _frozen(limits), model)


def _parse_joint(r: FieldReader, rho: float, first: bool, parent_length: float) -> Joint:
    name = r.name("name")
    if first and not r.has("origin_xyz"):
        r.fail(
            r.field("origin_xyz"),
            "is required for the first joint (the arm's mounting point in the body frame [m])",
        )
    origin_xyz = r.array("origin_xyz", (3,), [parent_length, 0.0, 0.0], abs_max=R.MAX_LENGTH)
    origin_rpy = r.angle_array("origin_rpy", (3,), [0.0, 0.0, 0.0])
    axis = _unit(r, "axis", [0.0, 1.0, 0.0])
    lim_key = "limits_deg" if r.has("limits_deg") else "limits"
    deg = lim_key == "limits_deg"
    lim = r.limits(
        lim_key,
        [-math.pi, math.pi],
        abs_max=math.degrees(R.MAX_JOINT_ANGLE) if deg else R.MAX_JOINT_ANGLE,
    )
    limits = np.deg2rad(lim) if deg else lim
    torque_limits = _actuator_limits(r, "torque_limits")
    home = r.angle("home", 0.0, abs_max=R.MAX_JOINT_ANGLE)
    if not limits[0] <= home <= limits[1]:
        r.fail(
            r.field("home"),
            f"must lie inside the joint limits [{limits[0]:.4g}, "
            f"{limits[1]:.4g}] rad, got {home:.4g}",
        )
    lr = r.sub("link", required=True)
    length = lr.number("length", min=R.MIN_LENGTH, max=R.MAX_LENGTH)
    radius = lr.number("radius", min=R.MIN_LENGTH, max=R.MAX_LENGTH)
    mass = lr.number("mass", min=0.0, max=R.MAX_LINK_MASS, strict_min=True)
    r_cg = lr.array("center_of_gravity", (3,), [length / 2, 0.0, 0.0], abs_max=R.MAX_LENGTH)
    r_cb = lr.array("center_of_buoyancy", (3,), [length / 2, 0.0, 0.0], abs_max=R.MAX_LENGTH)
    if lr.has("inertia"):
        inertia = _inertia(lr, "inertia")
    else:
        ixx = mass * radius**2 / 2.0
        iyy = mass * (3 * radius**2 + length**2) / 12.0
        inertia = np.diag([ixx, iyy, iyy])
    volume = lr.number("volume", math.pi * radius**2 * length, min=0.0, max=R.MAX_VOLUME)
    c_n = lr.number("normal_drag_coefficient", 1.1, min=0.0, max=R.MAX_COEFFICIENT)
    c_a = lr.number("axial_drag_coefficient", 0.1, min=0.0, max=R.MAX_COEFFICIENT)
    c_m = lr.number("added_mass_coefficient", 1.0, min=0.0, max=R.MAX_COEFFICIENT)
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
    if s[-1] < R.MIN_AUTHORITY:
        _, _, vt = np.linalg.svd(T.T)
        labels = ["X", "Y", "Z", "K", "M", "N"]
        weak = " + ".join(f"{v:.2f} {lab}" for v, lab in zip(vt[-1], labels) if abs(v) > 1e-6)
        warnings.warn(
            f"{root.source}: thrusters: the thruster matrix has a smallest singular value of "
            f"{s[-1]:.4g} (< {R.MIN_AUTHORITY:g}): the direction {weak} needs "
            f"{1 / s[-1]:.3g} N of thrust per N or N m; check the thruster positions and "
            "directions",
            WeakAuthorityWarning,
            stacklevel=3,
        )
    # Each link must have a mass and volume that are physically sensible.
    for i, j in enumerate(robot.joints):
        if j.link.volume > 0 and j.link.mass / j.link.volume > 25000:
            root.fail(f"joints[{i}].link.mass", "density above 25000 kg/m^3 is not physical")

"""Robot files: loading, the presets shipped as TOML, and the :class:`Robot` of a file.

A robot file has the tables ``[robot]`` (name, description), ``[environment]``
(``water_density`` [kg/m^3], ``gravity`` [m/s^2]), ``[vehicle]`` (mass, buoyancy,
centres, inertia, added mass, damping, or a ``[vehicle.shape]`` from which they are
computed), ``[[thrusters]]`` and ``[[joints]]`` (each with a ``[joints.link]``).
See ``models/presets/paper-uvms.toml`` for a fully commented example; every key is
documented in the README's robot-file section, declared in :mod:`models.robot_spec` (one
model per table; unknown keys are errors, worded as for requests). Frames and the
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
from models.errors import RobotDescriptionError, UnknownNameError, WeakAuthorityWarning
from models.hydrodynamics import ellipsoid_damping, ellipsoid_inertia, spheroid_added_mass
from models.robot import HullShape, Joint, Link, Robot, Thruster, Vehicle
from models.robot_spec import CollisionSpec, JointSpec, RobotSpec, VehicleSpec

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
    """Validate a parsed robot description (the TOML tables as a dict) and build it.

    Raises
    ------
    RobotDescriptionError
        The message starts with ``source`` and names the field (its ``field``), the
        value and the allowed range.
    """
    try:
        spec = RobotSpec.parse(data)
        robot = _robot(spec, source)
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"{source}: {exc.message}", field=exc.field) from None
    _check_authority(robot, source)
    return robot


def _robot(spec: RobotSpec, source: str) -> Robot:
    """The :class:`Robot` of a validated spec (the defaults that depend on other values)."""
    rho = spec.environment.water_density
    joints: list[Joint] = []
    for j in spec.joints:
        joints.append(_joint(j, parent_length=joints[-1].link.length if joints else 0.0))
    ee = spec.end_effector.offset if spec.end_effector is not None else None
    if ee is None:
        ee = np.array([joints[-1].link.length, 0.0, 0.0] if joints else [0.0, 0.0, 0.0])
    home_pose = np.concatenate([spec.home.position, spec.home.attitude_rad])
    return Robot(
        name=spec.robot.name,
        description=spec.robot.description,
        vehicle=_vehicle(spec.vehicle, rho),
        thrusters=tuple(
            Thruster(t.name, _frozen(t.position), _frozen(t.direction), _frozen(t.limits), t.model)
            for t in spec.thrusters
        ),
        joints=tuple(joints),
        ee_offset=_frozen(np.asarray(ee, dtype=float)),
        home_pose=_frozen(home_pose),
        water_density=rho,
        gravity=spec.environment.gravity,
        source=source,
    )


def _vehicle(v: VehicleSpec, rho: float) -> Vehicle:
    semi_axes = v.shape.semi_axes if v.shape is not None else None
    if v.buoyancy is not None:
        volume = v.buoyancy / (rho * 9.81)
    elif v.volume is not None:
        volume = v.volume
    else:
        volume = 4.0 / 3.0 * math.pi * float(np.prod(semi_axes))
    inertia = v.inertia if v.inertia is not None else ellipsoid_inertia(v.mass, semi_axes)
    added = v.added_mass if v.added_mass is not None else ("lamb" if v.shape is not None else None)
    if isinstance(added, str):
        try:
            added_mass = spheroid_added_mass(semi_axes, rho)
        except ValueError as exc:
            raise RobotDescriptionError(
                f"vehicle.added_mass: 'lamb' needs a spheroid (a >= b == c): {exc}",
                field="vehicle.added_mass",
            ) from None
    else:
        added_mass = np.zeros((6, 6)) if added is None else added
    if v.quadratic_damping is not None:
        quad = v.quadratic_damping
    elif v.shape is not None:
        quad = ellipsoid_damping(semi_axes, v.shape.drag_coefficients, rho)
    else:
        quad = np.zeros(6)
    return Vehicle(
        mass=v.mass,
        volume=volume,
        r_cg=_frozen(v.center_of_gravity),
        r_cb=_frozen(v.center_of_buoyancy),
        inertia_cg=_frozen(inertia),
        added_mass=_frozen(added_mass),
        linear_damping=_frozen(v.linear_damping),
        quadratic_damping=_frozen(quad),
        semi_axes=None if semi_axes is None else _frozen(semi_axes),
        collision=_collision(v.collision),
    )


def _collision(c: CollisionSpec | None) -> HullShape | None:
    """``[vehicle.collision]``: the hull's collision body (default: the shape's ellipsoid)."""
    if c is None:
        return None
    if c.type == "capsule":
        size = np.array([0.5 * c.length, c.radius, c.radius])
    else:
        size = c.semi_axes if c.type == "ellipsoid" else c.half_extents
    return HullShape(c.type, _frozen(size), _frozen(c.center))


def _joint(j: JointSpec, parent_length: float) -> Joint:
    lk = j.link
    length, radius, mass = lk.length, lk.radius, lk.mass
    tip_half = [length / 2, 0.0, 0.0]
    if lk.inertia is not None:
        inertia = lk.inertia
    else:
        ixx = mass * radius**2 / 2.0
        iyy = mass * (3 * radius**2 + length**2) / 12.0
        inertia = np.diag([ixx, iyy, iyy])
    r_cg = lk.center_of_gravity if lk.center_of_gravity is not None else np.array(tip_half)
    r_cb = lk.center_of_buoyancy if lk.center_of_buoyancy is not None else np.array(tip_half)
    link = Link(
        length,
        radius,
        mass,
        _frozen(r_cg),
        _frozen(r_cb),
        _frozen(inertia),
        lk.volume_m3,
        lk.normal_drag_coefficient,
        lk.axial_drag_coefficient,
        lk.added_mass_coefficient,
    )
    xyz = j.origin_xyz if j.origin_xyz is not None else np.array([parent_length, 0.0, 0.0])
    return Joint(
        j.name,
        _frozen(xyz),
        _frozen(j.rpy_rad),
        _frozen(j.axis),
        _frozen(j.limits_rad),
        _frozen(j.torque_limits),
        j.home_rad,
        link,
    )


def _check_authority(robot: Robot, source: str) -> None:
    """Every body-frame force and moment direction must be producible by the thrusters."""
    T = robot.thruster_matrix
    s = np.linalg.svd(T, compute_uv=False)
    rank = int(np.sum(s > 1e-9 * max(s[0], 1.0)))
    if rank < 6:
        _, _, vt = np.linalg.svd(T.T)
        missing = vt[-1]
        labels = ["X", "Y", "Z", "K", "M", "N"]
        desc = " + ".join(f"{v:.2f} {lab}" for v, lab in zip(missing, labels) if abs(v) > 1e-6)
        raise RobotDescriptionError(
            f"{source}: thrusters: the thrusters span only {rank} of the 6 body-frame "
            f"force/moment directions; no thrust produces {desc} (X,Y,Z forces, K,M,N "
            "moments). Add or re-orient thrusters.",
            field="thrusters",
        )
    if s[-1] < R.MIN_AUTHORITY:
        _, _, vt = np.linalg.svd(T.T)
        labels = ["X", "Y", "Z", "K", "M", "N"]
        weak = " + ".join(f"{v:.2f} {lab}" for v, lab in zip(vt[-1], labels) if abs(v) > 1e-6)
        warnings.warn(
            f"{source}: thrusters: the thruster matrix has a smallest singular value of "
            f"{s[-1]:.4g} (< {R.MIN_AUTHORITY:g}): the direction {weak} needs "
            f"{1 / s[-1]:.3g} N of thrust per N or N m; check the thruster positions and "
            "directions",
            WeakAuthorityWarning,
            stacklevel=3,
        )

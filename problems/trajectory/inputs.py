"""The numbers of one trajectory request, checked: every error names the input, its
value and the allowed range (:class:`~models.errors.InvalidRequestError`).

:func:`interval_masks` turns a fault schedule into the per-interval health masks a
solve takes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from models.environment import Environment
from models.errors import InvalidRequestError
from models.robot import Robot
from problems.trajectory.options import NLPSettings

if TYPE_CHECKING:
    from problems.trajectory.built import BuiltNLP

__all__ = ["Request", "as_array", "check_request", "interval_masks"]


def interval_masks(robot: Robot, faults: Any, t: np.ndarray) -> np.ndarray:
    """(N, p) health of every actuator over every whole interval ``[t_k, t_k+1)``.

    An actuator failing at ``t_f`` is 0 on every interval that ends after ``t_f``
    (``t_k+1 > t_f``), so the planned force is exactly zero from ``t_f`` on.
    """
    tt = np.asarray(t, dtype=float).ravel()
    mask = np.ones((tt.shape[0] - 1, robot.n_actuators))
    for idx, tf in robot.normalize_faults(faults):
        mask[tt[1:] > tf, idx] = 0.0
    return mask


def as_array(value: Any, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidRequestError(f"{name}: must be numeric, got {value!r}", field=name) from None
    if arr.shape != shape:
        raise InvalidRequestError(
            f"{name}: must have shape {list(shape)}, got {list(arr.shape)}", field=name
        )
    if not np.all(np.isfinite(arr)):
        raise InvalidRequestError(f"{name}: has non-finite entries", field=name)
    return arr


@dataclass(frozen=True)
class Request:
    """A checked request (shapes as in :meth:`TrajectoryNLP.solve`).

    ``t`` (N+1,) [s] and its spacing ``h`` [s]; ``ee_ref`` (N+1, 3) [m]; ``q0``, ``w0``
    (n,); ``masks`` (N, p) 0/1; ``limits`` (p, 2) [N, N m]; ``rates`` (p,) [N/s]
    (``inf``: none); ``env`` the environment vector (:class:`models.environment.EnvironmentLayout`,
    empty without collision rows); ``ee_tolerance`` (N+1,) [m] the end-effector ball radius
    per node; ``current`` (3,) the ocean current, NED [m/s] (zeros: still water).
    """

    t: np.ndarray
    h: float
    ee_ref: np.ndarray
    q0: np.ndarray
    w0: np.ndarray
    masks: np.ndarray
    limits: np.ndarray
    rates: np.ndarray
    env: np.ndarray
    ee_tolerance: np.ndarray
    current: np.ndarray


def check_request(
    core: BuiltNLP,
    settings: NLPSettings,
    *,
    t: Any,
    ee_ref: Any,
    q0: Any,
    w0: Any,
    masks: Any,
    limits: Any,
    rate_limits: Any,
    default_limits: np.ndarray,
    environment: Any = None,
    ee_tolerance: Any = None,
    current: Any = None,
) -> Request:
    """Check a solve's inputs against the built NLP and the settings (see the module doc).

    ``default_limits`` (p, 2) are the caller's robot's actuator limits (used when
    ``limits`` is None: the built NLP is shared by every set of limits); ``environment``
    is an :class:`models.environment.Environment`, its dict form or None;
    ``ee_tolerance`` a radius per node (N+1,) [m] or None for ``settings.ee_tolerance``;
    ``current`` the ocean current (3,) NED [m/s] or None (still water; a non-zero current
    needs a build with the ``current`` option).
    """
    lay, robot = core.layout, core.robot
    N, n, p = lay.N, robot.n_dof, robot.n_actuators
    t, h = _times(t, N)
    ee_ref = as_array(ee_ref, (N + 1, 3), "ee_ref")
    q0 = as_array(q0, (n,), "q0")
    w0 = np.zeros(n) if w0 is None else as_array(w0, (n,), "w0")
    masks = np.ones((N, p)) if masks is None else as_array(masks, (N, p), "masks")
    if np.any((masks != 0.0) & (masks != 1.0)):
        raise InvalidRequestError("masks: entries must be 0 or 1", field="masks")
    lim = _limits(robot, limits, default_limits)
    rates = np.full(p, np.inf) if rate_limits is None else np.asarray(rate_limits, float)
    if rates.shape != (p,) or np.any(np.isnan(rates)) or np.any(rates <= 0):
        raise InvalidRequestError(
            f"rate_limits: must be {p} values in (0, inf] N/s, got {rate_limits!r}",
            field="rate_limits",
        )
    if np.any(np.isfinite(rates)) and not lay.rate_rows:
        raise InvalidRequestError(
            "rate_limits: this NLP was built with rate_constraints=False", field="rate_limits"
        )
    if ee_tolerance is None:
        tol = np.full(N + 1, settings.ee_tolerance)
    else:
        tol = as_array(np.broadcast_to(ee_tolerance, (N + 1,)), (N + 1,), "ee_tolerance")
        if np.any(tol <= 0):
            raise InvalidRequestError("ee_tolerance: must be > 0 m", field="ee_tolerance")
    _check_start(core, q0, ee_ref, float(tol[0]), settings)
    env = _environment(core, environment)
    v_c = np.zeros(3) if current is None else as_array(current, (3,), "current")
    if np.any(v_c) and not lay.current:
        raise InvalidRequestError(
            "current: this NLP was built without a current (build option current)",
            field="current",
        )
    return Request(t, h, ee_ref, q0, w0, masks, lim, rates, env, tol, v_c)


def _environment(core: BuiltNLP, environment: Any) -> np.ndarray:
    """The environment vector of the build's collision model (empty without one)."""
    env = Environment.parse(environment, "environment")
    if core.collision is None:
        if env.obstacles or env.seabed is not None:
            raise InvalidRequestError(
                "environment: this NLP was built with collisions=False", field="environment"
            )
        return np.zeros(0)
    if env.seabed is not None and not core.collision.seabed:
        raise InvalidRequestError(
            "environment.seabed: this NLP was built without seabed rows (build option seabed_rows)",
            field="environment.seabed",
        )
    return core.collision.layout.encode(env)


def _times(t: Any, N: int) -> tuple[np.ndarray, float]:
    """(N+1,) increasing, uniformly spaced node times and their spacing [s]."""
    t = as_array(t, (N + 1,), "t")
    h = float(t[1] - t[0])
    if h <= 0 or np.max(np.abs(np.diff(t) - h)) > 1e-6 * max(1.0, abs(h)):
        raise InvalidRequestError(
            f"t: must be increasing with uniform spacing (h = {h:.6g} s), got spacing "
            f"in [{np.min(np.diff(t)):.6g}, {np.max(np.diff(t)):.6g}] s",
            field="t",
        )
    return t, h


def _limits(robot: Robot, limits: Any, default: np.ndarray) -> np.ndarray:
    """(p, 2) actuator limits [N, N m]: ``default``, a ``{name: [min, max]}`` override of
    it, or an array."""
    if limits is None:
        return np.array(default, dtype=float)
    if isinstance(limits, Mapping):
        base = robot.with_actuator_limits(default)
        return np.array(base.with_actuator_limits(limits).actuator_limits, dtype=float)
    lim = as_array(limits, (robot.n_actuators, 2), "limits")
    bad = np.flatnonzero(lim[:, 0] > lim[:, 1])
    if bad.size:
        j = int(bad[0])
        raise InvalidRequestError(
            f"limits[{j}] ({robot.actuator_names[j]}): min {lim[j, 0]:g} > max {lim[j, 1]:g}",
            field=f"limits[{j}]",
        )
    return lim


def _check_start(
    core: BuiltNLP, q0: np.ndarray, ee_ref: np.ndarray, tol: float, st: NLPSettings
) -> None:
    """The start state inside the joint and roll/pitch limits, ``ee_ref[0]`` at its
    end-effector position (within ``tol`` [m])."""
    robot, dyn = core.robot, core.dyn
    jl = np.asarray(robot.joint_limits)
    for i in range(robot.n_joints):
        if not jl[i, 0] <= q0[6 + i] <= jl[i, 1]:
            raise InvalidRequestError(
                f"q0[{6 + i}] ({robot.dof_names[6 + i]}): {q0[6 + i]:.4g} rad is outside "
                f"the joint limits [{jl[i, 0]:.4g}, {jl[i, 1]:.4g}] rad",
                field=f"q0[{6 + i}]",
            )
    for i, name in ((3, "roll"), (4, "pitch")):
        if abs(q0[i]) > st.roll_pitch_limit:
            raise InvalidRequestError(
                f"q0[{i}] ({name}): {q0[i]:.4g} rad is outside [-{st.roll_pitch_limit:.4g}, "
                f"{st.roll_pitch_limit:.4g}] rad (settings.roll_pitch_limit)",
                field=f"q0[{i}]",
            )
    err = float(np.linalg.norm(dyn.ee_position(q0) - ee_ref[0]))
    if err > tol:
        raise InvalidRequestError(
            f"ee_ref[0]: is {err:.4g} m from the end-effector position of q0, more than "
            f"the tolerance {tol:.3g} m (anchor the task at dynamics.ee_position(q0))",
            field="ee_ref",
        )

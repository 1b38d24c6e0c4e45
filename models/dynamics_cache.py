"""One :class:`~models.dynamics.Dynamics` per robot description and switches, shared by
every caller of the process (the one Dynamics cache)."""

from __future__ import annotations

from models.build_cache import BuildCache
from models.dynamics import Dynamics
from models.robot import Robot

__all__ = ["shared_dynamics"]


#: Dynamics of the robots used lately, by the robot's fingerprint (every number of the
#: description, limits included) and the switches: :func:`shared_dynamics`.
_SHARED_SIZE = 8
_shared: BuildCache[Dynamics] = BuildCache(_SHARED_SIZE)


def shared_dynamics(
    robot: Robot,
    added_mass: bool = True,
    drag: bool = True,
    restoring: bool = True,
    drag_smoothing: float = 1e-3,
) -> Dynamics:
    """``Dynamics(robot, added_mass, drag, restoring, drag_smoothing)``, built once per
    description and switches.

    Building takes ~70 ms (paper-uvms), a tenth of an NLP re-plan; :func:`planner.plan`,
    :func:`planner.replan`, the batch workers and the closed loop use this when no
    ``dynamics`` is given. A Dynamics is read-only after construction (its lazily built
    group under a lock), so one object serves every thread; the last ``_SHARED_SIZE`` are
    kept.
    """
    switches = (bool(added_mass), bool(drag), bool(restoring), float(drag_smoothing))
    return _shared.get(
        (robot.fingerprint(), switches), lambda: Dynamics(robot, *switches[:3], switches[3])
    )

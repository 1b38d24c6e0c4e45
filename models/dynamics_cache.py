"""One :class:`~models.dynamics.Dynamics` per robot description, shared by every caller."""

from __future__ import annotations

from models.build_cache import BuildCache
from models.dynamics import Dynamics
from models.robot import Robot

__all__ = ["shared_dynamics"]


#: Dynamics of the robots planned lately, by the robot's fingerprint (every number of the
#: description, limits included): :func:`shared_dynamics`.
_SHARED_SIZE = 8
_shared: BuildCache[Dynamics] = BuildCache(_SHARED_SIZE)


def shared_dynamics(robot: Robot) -> Dynamics:
    """The default :class:`Dynamics` of ``robot``, built once per description.

    Building takes ~70 ms (paper-uvms), a tenth of an NLP re-plan; :func:`planner.plan`
    and :func:`planner.replan` use this when no ``dynamics`` is given. A Dynamics is
    read-only after construction (its lazily built group under a lock), so one object
    serves every thread; the last ``_SHARED_SIZE`` descriptions are kept.
    """
    return _shared.get(robot.fingerprint(), lambda: Dynamics(robot))

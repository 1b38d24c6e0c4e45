"""One :class:`~models.dynamics.Dynamics` per robot description, shared by every caller."""

from __future__ import annotations

import threading
from collections import OrderedDict

from models.dynamics import Dynamics
from models.robot import Robot

__all__ = ["shared_dynamics"]


#: Dynamics of the robots planned lately, by the robot's fingerprint (every number of the
#: description, limits included): :func:`shared_dynamics`.
_SHARED_SIZE = 8
_shared: OrderedDict[str, Dynamics] = OrderedDict()
_shared_lock = threading.Lock()


def shared_dynamics(robot: Robot) -> Dynamics:
    """The default :class:`Dynamics` of ``robot``, built once per description.

    Building takes ~70 ms (paper-uvms), a tenth of an NLP re-plan; :func:`planner.plan`
    and :func:`planner.replan` use this when no ``dynamics`` is given. A Dynamics is
    read-only after construction (its lazily built group under a lock), so one object
    serves every thread; the last ``_SHARED_SIZE`` descriptions are kept.
    """
    key = robot.fingerprint()
    with _shared_lock:
        dyn = _shared.get(key)
        if dyn is not None:
            _shared.move_to_end(key)
            return dyn
    dyn = Dynamics(robot)  # outside the lock: a build does not block other robots
    with _shared_lock:
        dyn = _shared.setdefault(key, dyn)
        _shared.move_to_end(key)
        while len(_shared) > _SHARED_SIZE:
            _shared.popitem(last=False)
    return dyn

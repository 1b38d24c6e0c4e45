"""Physical ranges of the numbers in robot descriptions, and those requests share.

Every number of a robot file is checked against one of these ranges when the file is
read (:mod:`models.robot_file`), so no value can overflow the dynamics or be lost to
rounding (a mass of 1e308 kg, a 1e-300 m link). The ranges cover every underwater
vehicle-manipulator system with a wide margin; a value outside is a typo or an attack.
The request declarations (:mod:`planner.requests.common`) take :data:`MAX_POSITION` and
the actuator-limit ranges from here, so a request can never set what a robot file may not.

=========================  ==================  ==========================================
name                       value               applies to
=========================  ==================  ==========================================
``MAX_POSITION``           1e5 m               positions in NED (home pose, start states)
``MAX_LENGTH``             100 m               body-frame offsets, link lengths, semi-axes
``MIN_LENGTH``             1e-4 m              link lengths and radii, semi-axes
``MAX_MASS``               1e6 kg              vehicle mass (link masses: ``MAX_LINK_MASS``)
``MAX_LINK_MASS``          1e5 kg              one link
``MAX_VOLUME``             1e4 m^3             displaced volumes
``MAX_INERTIA``            1e9 (SI)            inertia and added-mass entries, damping
``MAX_COEFFICIENT``        10                  drag and added-mass coefficients
``DENSITY_RANGE``          [500, 2000] kg/m^3  water density
``GRAVITY_RANGE``          [0, 30] m/s^2       gravity
``MAX_ACTUATOR_LIMIT``     1e6 N or N m        |actuator limit|
``MIN_LIMIT_SPAN``         1e-3 N or N m       ``max - min`` of an actuator's limits
``MAX_JOINT_ANGLE``        4 pi rad            joint limits, home angles
``MIN_AUTHORITY``          0.05                smallest singular value of the thruster
                                               matrix before a warning
=========================  ==================  ==========================================
"""

from __future__ import annotations

import math

__all__ = [
    "DENSITY_RANGE",
    "GRAVITY_RANGE",
    "MAX_ACTUATOR_LIMIT",
    "MAX_COEFFICIENT",
    "MAX_INERTIA",
    "MAX_JOINT_ANGLE",
    "MAX_LENGTH",
    "MAX_LINK_MASS",
    "MAX_MASS",
    "MAX_POSITION",
    "MAX_VOLUME",
    "MIN_AUTHORITY",
    "MIN_LENGTH",
    "MIN_LIMIT_SPAN",
]

MAX_POSITION = 1e5
MAX_LENGTH = 100.0
MIN_LENGTH = 1e-4
MAX_MASS = 1e6
MAX_LINK_MASS = 1e5
MAX_VOLUME = 1e4
MAX_INERTIA = 1e9
MAX_COEFFICIENT = 10.0
DENSITY_RANGE = (500.0, 2000.0)
GRAVITY_RANGE = (0.0, 30.0)
MAX_ACTUATOR_LIMIT = 1e6
MIN_LIMIT_SPAN = 1e-3
MAX_JOINT_ANGLE = 4.0 * math.pi
#: Smallest singular value of the (6, p_t) thruster matrix [N per N, N m per N] below
#: which loading a robot warns: some body-frame direction then needs 20 times the thrust
#: of a direction a single thruster drives (the presets: 0.58 and 1.06).
MIN_AUTHORITY = 0.05

"""The quintic smoothstep shared by the rest-to-rest ramps and the time warp.

``sigma(u) = 6u^5 - 15u^4 + 10u^3`` rises from 0 to 1 on ``[0, 1]`` with
``sigma' = sigma'' = 0`` at both ends; used as a velocity shape it starts and stops a
motion with continuous acceleration and jerk. ``S(u) = u^6 - 3u^5 + 5u^4/2`` is its
integral from 0 (``S(1) = 1/2``), the matching position shape.
"""

from __future__ import annotations

import numpy as np

__all__ = ["SMOOTHSTEP", "SMOOTHSTEP_INTEGRAL"]

SMOOTHSTEP = np.polynomial.Polynomial([0.0, 0.0, 0.0, 10.0, -15.0, 6.0])
"""``sigma(u) = 6u^5 - 15u^4 + 10u^3`` (velocity shape, dimensionless)."""

SMOOTHSTEP_INTEGRAL = SMOOTHSTEP.integ()
"""``S(u) = u^6 - 3u^5 + 5u^4/2``, ``S(0) = 0``, ``S(1) = 1/2`` (position shape)."""

"""Sensor noise of the closed loop: seeded Gaussian noise added to the measured ``(q, w)``.

A request names it ``None``, a preset of :data:`NOISE_PRESETS` (``"paper"`` is
:data:`PAPER_NOISE`, the section-7.3 noise) or ``{channel: (mean, std)}`` with the
channels of :data:`NOISE_CHANNELS` (units there; degrees are converted to radians here).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from models.errors import UnknownNameError
from models.robot import Robot
from planner.simulation.settings import NoiseChannels

__all__ = ["NOISE_CHANNELS", "NOISE_PRESETS", "PAPER_NOISE", "SensorNoise"]

#: channel -> (unit, how it enters): noise is added to the measured state.
NOISE_CHANNELS = MappingProxyType(
    {
        "position": "m, on x, y, z",
        "angle_deg": "deg, on roll, pitch, yaw",
        "joint_deg": "deg, on the joint angles",
        "velocity": "m/s, on u, v, w",
        "angular_rate_deg": "deg/s, on p, q, r",
        "joint_rate_deg": "deg/s, on the joint rates",
    }
)

#: The paper's sensor noise (sec. 7.3): 1 mm mean / 1 mm std on positions,
#: 0.01 deg mean / 0.05 deg std on angles (vehicle and joints).
PAPER_NOISE: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        "position": (1e-3, 1e-3),
        "angle_deg": (0.01, 0.05),
        "joint_deg": (0.01, 0.05),
    }
)


#: The paper's noise per experiment, by name: ``"paper"`` / ``"paper-7.3"`` (the unified
#: square, :data:`PAPER_NOISE`); ``"paper-4.3"`` (ODIN's moves: 2 mm mean / 1.5 mm std on
#: positions, 0.15 deg / 0.15 deg on attitude; the joints' channel is empty, ODIN has no
#: arm); ``"paper-6.2"`` (the drag-minimisation line: 1 mm / 1 mm, 0.1 deg / 0.1 deg,
#: joints 0.01 deg / 0.01 deg).
NOISE_PRESETS: Mapping[str, Mapping[str, tuple[float, float]]] = MappingProxyType(
    {
        "paper": PAPER_NOISE,
        "paper-7.3": PAPER_NOISE,
        "paper-4.3": MappingProxyType({"position": (2e-3, 1.5e-3), "angle_deg": (0.15, 0.15)}),
        "paper-6.2": MappingProxyType(
            {"position": (1e-3, 1e-3), "angle_deg": (0.1, 0.1), "joint_deg": (0.01, 0.01)}
        ),
    }
)


@dataclass(frozen=True)
class SensorNoise:
    """Mean and standard deviation of the noise on the measured ``[q, w]``.

    Attributes
    ----------
    mean, std : (2 (6+n),) [m, rad, m/s, rad/s]
        Per measured coordinate, in the state's own units.
    settings : dict
        The validated request, channel -> ``[mean, std]`` in the channel's units (what a
        rollout's ``settings["noise"]`` records).
    """

    mean: np.ndarray
    std: np.ndarray
    settings: dict

    @classmethod
    def from_request(cls, robot: Robot, noise: Any) -> SensorNoise:
        """Validate ``noise`` (``None``, ``"paper"`` or a dict of channels) for ``robot``.

        Raises
        ------
        UnknownNameError
            A preset not in :data:`NOISE_PRESETS`.
        InvalidRequestError
            An unknown channel, or a pair that is not ``(finite mean, std >= 0)``.
        """
        nd = robot.n_dof
        mean, std = np.zeros(2 * nd), np.zeros(2 * nd)
        if noise is None:
            return cls(mean, std, {})
        if isinstance(noise, str):
            if noise not in NOISE_PRESETS:
                raise UnknownNameError(
                    f"noise: unknown preset {noise!r}; available: {list(NOISE_PRESETS)} or a "
                    f"dict of channel -> (mean, std) with channels {list(NOISE_CHANNELS)}",
                    field="noise",
                )
            noise = NOISE_PRESETS[noise]
        d2r = np.pi / 180.0
        slots = {
            "position": (slice(0, 3), 1.0),
            "angle_deg": (slice(3, 6), d2r),
            "joint_deg": (slice(6, nd), d2r),
            "velocity": (slice(nd, nd + 3), 1.0),
            "angular_rate_deg": (slice(nd + 3, nd + 6), d2r),
            "joint_rate_deg": (slice(nd + 6, 2 * nd), d2r),
        }
        channels = NoiseChannels.parse(noise)  # the declared settings (field paths, ranges)
        clean = channels.given()
        for key, (m, s) in clean.items():
            sl, k = slots[key]
            mean[sl], std[sl] = m * k, s * k
        return cls(mean, std, clean)

    def draw(self, seed: int, n_steps: int) -> np.ndarray:
        """(n_steps, 2 (6+n)) noise samples, one row per control step, seeded by ``seed``."""
        rng = np.random.default_rng(seed)
        return self.mean + self.std * rng.standard_normal((n_steps, self.mean.size))

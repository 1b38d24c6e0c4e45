"""The kinematic chain of a UVMS: the one forward kinematics, as CasADi expressions.

Frames (every rotation maps the frame's axes into its parent's coordinates):

.. math::
    R_0 = R_{nb} = R_z(\\psi) R_y(\\theta) R_x(\\phi), \\quad p_0 = p_{nb} = [x, y, z]
    \\qquad \\text{(the vehicle, body to NED)}

    R_i = R_{i-1} R_{o,i} \\mathrm{Rot}(a_i, q_i), \\quad p_i = p_{i-1} + R_{i-1} o_i

for joint ``i`` (``o_i`` its ``origin_xyz``, ``R_o,i`` the fixed rotation of its
``origin_rpy``, ``a_i`` its axis in its own frame, Rodrigues' rotation by the joint angle).
Link ``i`` is the segment from ``p_i`` to ``p_i + R_i [L_i, 0, 0]`` (its capsule axis) and
the end-effector sits at ``p_n + R_n e`` (``e`` the robot's ``ee_offset``).

One :class:`KinematicChain` per robot serves the dynamics (the frames of the recursive
Newton-Euler pass, the end-effector), the collision geometry (link axes in NED or in the
body frame, where they depend on the joint angles alone) and the drawings. Each call
builds new expressions from the symbols it is given (so each caller's graph is its own).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from models.robot import Robot
from models.spatial import axis_rotation, rpy_matrix

__all__ = ["ChainFrames", "KinematicChain"]


@dataclass(frozen=True)
class ChainFrames:
    """The frames of every body at one configuration (CasADi expressions).

    Attributes
    ----------
    bodies : list of (R (3, 3), p (3,))
        ``bodies[0]`` the vehicle, ``bodies[i]`` joint ``i``'s frame (the frame of link
        ``i``), in the coordinates of the chain's base (NED, or the body frame).
    relative : list of (R (3, 3), p (3,))
        ``relative[i - 1]``: joint ``i``'s frame in its parent's (``R_o,i Rot(a_i, q_i)``
        and ``o_i``), what the Newton-Euler pass transforms motions and forces by.
    """

    bodies: list[tuple[Any, Any]]
    relative: list[tuple[Any, Any]]

    @property
    def last(self) -> tuple[Any, Any]:
        """``(R_n, p_n)``: the frame of the last link (the vehicle's without joints)."""
        return self.bodies[-1]


class KinematicChain:
    """Forward kinematics of one robot (see the module docstring).

    Parameters
    ----------
    robot
        The description: joint origins, fixed rotations, axes, link lengths, the
        end-effector offset.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    @staticmethod
    def base(q: Any) -> tuple[Any, Any]:
        """``(R_nb, p_nb)``: the vehicle's rotation (body -> NED, ZYX Euler angles
        ``q[3:6]``) and position ``q[0:3]`` [m]."""
        return rpy_matrix(q[3], q[4], q[5]), q[0:3]

    def frames(self, q: Any, base: tuple[Any, Any] | None = None) -> ChainFrames:
        """Every body's frame at ``q`` (6+n,): in NED from the vehicle's pose, or from
        ``base = (R_0, p_0)`` (``(I, 0)``: the body frame)."""
        R, p = self.base(q) if base is None else base
        bodies, relative = [(R, p)], []
        for i, j in enumerate(self.robot.joints):
            R_rel = ca.mtimes(ca.DM(j.R_parent_to_joint), axis_rotation(j.axis, q[6 + i]))
            p_rel = ca.DM(np.asarray(j.origin_xyz, dtype=float))
            p = p + ca.mtimes(R, p_rel)
            R = ca.mtimes(R, R_rel)
            bodies.append((R, p))
            relative.append((R_rel, p_rel))
        return ChainFrames(bodies, relative)

    def link_axes(self, frames: ChainFrames) -> list[tuple[Any, Any]]:
        """``[(a_i, b_i)]``: the ends of every link's capsule axis, from its joint to
        ``L_i`` [m] along the link frame's +x axis."""
        out = []
        for j, (R, p) in zip(self.robot.joints, frames.bodies[1:]):
            out.append((p, p + ca.mtimes(R, ca.DM([j.link.length, 0.0, 0.0]))))
        return out

    def end_effector(self, frames: ChainFrames) -> Any:
        """The end-effector's position (3,) [m] in the frames' coordinates."""
        R, p = frames.last
        return p + ca.mtimes(R, ca.DM(np.asarray(self.robot.ee_offset, dtype=float)))

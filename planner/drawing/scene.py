"""Drawing one plan's UVMS in 3D (matplotlib): hull, link capsules, thrusters, obstacles,
seabed and the end-effector path, at any instant of the plan.

:class:`Scene` holds what every frame shares (the robot's kinematics, the environment,
the faults, fixed axis bounds over the whole plan) and :meth:`Scene.draw` draws one
instant onto a 3D axes. The axes show NED with equal scaling: east to the right, north
into the picture, depth increasing downwards (the view of a right-handed NED frame,
not its mirror image). Bodies in contact at the drawn instant (clearance < 0 by
:class:`models.geometry.CollisionModel`, no margin) are drawn in magenta.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from models.bodies import hull_shape
from models.environment import Environment, EnvironmentLayout
from models.errors import InvalidRequestError
from models.geometry import CollisionModel
from models.interpolation import interp_columns
from models.meshes import capsule_mesh
from models.robot import Robot
from planner.drawing.pose import Pose, PoseModel, hull_surface
from planner.plan_result import Plan

__all__ = ["COLOURS", "Scene", "contact_model", "instants", "legend_handles", "set_view"]

#: Colours of the drawing (one place, shared by the legend).
COLOURS = {
    "hull": "lightsteelblue",
    "link": "darkorange",
    "contact": "magenta",
    "thruster": "tab:green",
    "failed": "tab:red",
    "obstacle": "dimgray",
    "seabed": "tan",
    "planned": "tab:blue",
    "demanded": "black",
}
#: Sample points per link of the contact check (1 m links: 5 cm apart).
_CONTACT_SAMPLES = 21


def _enu(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """NED points (..., 3) as the plot's (east, north, down) coordinates."""
    P = np.asarray(points, dtype=float)
    return P[..., 1], P[..., 0], P[..., 2]


def set_view(ax: Any, lo: np.ndarray, hi: np.ndarray, compact: bool = False) -> None:
    """Equal scaling over the NED box ``lo``-``hi`` [m], depth growing downwards;
    ``compact``: no tick labels or axis names (small panels)."""
    ax.set_xlim(lo[1], hi[1])
    ax.set_ylim(lo[0], hi[0])
    ax.set_zlim(hi[2], lo[2])  # inverted: z (down) grows downwards
    span = np.maximum(hi - lo, 1e-6)
    ax.set_box_aspect((span[1], span[0], span[2]), zoom=1.15)
    ax.view_init(elev=22.0, azim=-55.0)
    if compact:
        ax.set_xticklabels([])
        ax.set_yticklabels([])
        ax.set_zticklabels([])
        return
    ax.set_xlabel("y east [m]", fontsize=7, labelpad=-6)
    ax.set_ylabel("x north [m]", fontsize=7, labelpad=-6)
    ax.set_zlabel("z down [m]", fontsize=7, labelpad=-6)
    ax.tick_params(labelsize=6, pad=-2)


def legend_handles(
    contact: bool = False, obstacles: bool = False, seabed: bool = False
) -> list[Any]:
    """Proxy artists for the legend of a drawing (matplotlib): the robot and the paths,
    plus obstacles, seabed and contact when drawn."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    c = COLOURS
    handles = [
        Patch(color=c["hull"], alpha=0.6, label="hull"),
        Line2D([], [], color=c["link"], lw=5, label="link capsules"),
        Line2D([], [], color=c["thruster"], marker="^", ls="", label="thruster"),
        Line2D([], [], color=c["failed"], marker="x", ls="", label="failed thruster"),
        Line2D([], [], color=c["planned"], lw=1.5, label="planned ee path"),
        Line2D([], [], color=c["demanded"], lw=1.0, ls="--", label="demanded ee path"),
    ]
    if obstacles:
        handles.append(Patch(color=c["obstacle"], alpha=0.5, label="obstacle"))
    if seabed:
        handles.append(Patch(color=c["seabed"], alpha=0.5, label="seabed"))
    if contact:
        handles.append(Patch(color=c["contact"], label="in contact"))
    return handles


def contact_model(robot: Robot, environment: Environment) -> CollisionModel:
    """The collision model of the contact checks: ``robot`` with slots for exactly the
    obstacles of ``environment``, links sampled every ``1 / 20`` of their length."""
    layout = EnvironmentLayout.fitting(environment)
    return CollisionModel(robot, samples=2, layout=layout, fine_samples=_CONTACT_SAMPLES)


class Scene:
    """A plan ready to draw at any instant.

    Parameters
    ----------
    robot
        The robot the plan was made for.
    plan
        The plan: ``q`` (linearly interpolated between nodes), ``ee``/``ee_ref``,
        ``faults`` and ``environment`` are drawn.
    contacts
        Check the drawn instants for contact: ``True`` builds a
        :class:`~models.geometry.CollisionModel` (:func:`contact_model`, ~1 s), or pass
        one (built for this robot and an environment with the same obstacle counts);
        ``False`` draws no contacts.
    """

    def __init__(self, robot: Robot, plan: Plan, *, contacts: bool | CollisionModel = True) -> None:
        if plan.q.shape[1] != robot.n_dof:
            raise InvalidRequestError(
                f"robot: a plan for {plan.robot_name!r} ({plan.q.shape[1]} coordinates) "
                f"cannot be drawn on robot {robot.name!r} ({robot.n_dof} coordinates)",
                field="robot",
            )
        self.robot = robot
        self.plan = plan
        self.pose_model = PoseModel(robot)
        self.hull = hull_shape(robot)
        self.environment = Environment.parse(dict(plan.environment or {}))
        self.faults = robot.normalize_faults(plan.faults)
        self._contact_model: CollisionModel | None = None
        if isinstance(contacts, CollisionModel):
            self._contact_model = contacts
        elif contacts:
            self._contact_model = contact_model(robot, self.environment)
        self._contact_env = None
        if self._contact_model is not None:
            self._contact_env = self._contact_model.layout.encode(self.environment, 0.0)
        self.lo, self.hi = self._bounds()

    # ------------------------------------------------------------------ numbers
    def q_at(self, t: float) -> np.ndarray:
        """Configuration (6+n,) at task time ``t`` [s] (linear between nodes, clamped)."""
        return interp_columns(self.plan.t, self.plan.q, [float(t)])[0]

    def pose_at(self, t: float) -> Pose:
        """The :class:`~planner.drawing.pose.Pose` at ``t`` [s]."""
        return self.pose_model(self.q_at(t))

    def failed_at(self, t: float) -> np.ndarray:
        """(p_t,) bool: thrusters failed at ``t`` (fault time <= t)."""
        pt = self.robot.n_thrusters
        failed = np.zeros(pt, dtype=bool)
        for idx, tf in self.faults:
            if idx < pt and tf <= t:
                failed[idx] = True
        return failed

    def contacts_at(self, t: float) -> set[str]:
        """Names of the bodies in contact at ``t`` (``"hull"``, ``"J1 link"``,
        ``"seabed"``, ``"sphere 0"``, ...): clearance < 0 without any margin."""
        if self._contact_model is None:
            return set()
        d = self._contact_model.clearance(self.q_at(t), self._contact_env, fine=True)
        out: set[str] = set()
        for name, value in zip(self._contact_model.fine_names, d):
            if value < 0.0:
                out.update(part.strip() for part in name.split("/"))
        return out

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """NED box holding the robot over the plan, the paths and the obstacles."""
        pts = [self.plan.ee, self.plan.ee_ref]
        reach = float(np.max(self.hull.size)) if self.hull.kind != "none" else 0.0
        reach = max(reach, float(np.max(self.pose_model(self.plan.q[0]).radii, initial=0.0)))
        step = max(1, len(self.plan.t) // 60)
        for q in self.plan.q[::step]:
            pts.append(self.pose_model(q).points())
        P = np.vstack(pts)
        lo, hi = P.min(axis=0) - reach, P.max(axis=0) + reach
        for _, shape in self.environment.numbered():
            extent = shape.extent()  # None: unbounded (drawn cut to the box)
            if extent is not None:
                c, r = extent
                lo, hi = np.minimum(lo, c - r), np.maximum(hi, c + r)
        seabed = self._seabed_plane()
        if seabed is not None:
            n, d = seabed
            span = float(np.max(hi - lo))
            if abs(n[2]) > 0.5 and d / n[2] - hi[2] < 2.0 * span:  # near enough to show
                hi[2] = max(hi[2], d / n[2] + 0.05 * span)
        pad = 0.05 * np.max(hi - lo)
        return lo - pad, hi + pad

    def _seabed_plane(self) -> tuple[np.ndarray, float] | None:
        """``(n, d)`` of the seabed ``n . x = d`` (unit ``n``), or None."""
        sb = self.environment.seabed
        return None if sb is None else sb.plane()

    # ------------------------------------------------------------------ drawing
    def draw(
        self,
        ax: Any,
        t: float,
        *,
        resolution: int = 16,
        title: bool = True,
        legend: bool = False,
        compact: bool = False,
    ) -> dict[str, Any]:
        """Draw the UVMS at ``t`` [s] onto the 3D axes ``ax`` (cleared first).

        Drawn bottom-up (seabed, obstacles, hull, links, thrusters, paths) rather than
        depth-sorted, so nothing above the seabed vanishes under it. ``resolution``:
        mesh points around a body; ``compact``: no tick labels (small panels).

        Returns ``{"t" [s], "pose", "failed" (thruster names), "contacts" (body names)}``.
        """
        ax.cla()
        ax.computed_zorder = False
        t = float(t)
        pose = self.pose_at(t)
        failed = self.failed_at(t)
        contacts = self.contacts_at(t)
        self._draw_environment(ax, contacts, resolution)
        self._draw_robot(ax, pose, failed, contacts, resolution)
        self._draw_paths(ax, pose)
        set_view(ax, self.lo, self.hi, compact)
        names = [self.robot.actuator_names[i] for i in np.flatnonzero(failed)]
        if title:
            text = f"t = {t:.2f} s"
            if names:
                text += f"  failed: {', '.join(names)}"
            if contacts:
                text += f"\ncontact: {', '.join(sorted(contacts))}"
            ax.set_title(text, fontsize=8)
        if legend:
            ax.legend(handles=self.legend(bool(contacts)), fontsize=6, loc="upper left")
        return {"t": t, "pose": pose, "failed": names, "contacts": sorted(contacts)}

    def legend(self, contact: bool = False) -> list[Any]:
        """:func:`legend_handles` for this scene's environment."""
        env = self.environment
        return legend_handles(contact, bool(env.obstacles), env.seabed is not None)

    def _draw_robot(
        self, ax: Any, pose: Pose, failed: np.ndarray, contacts: set[str], n: int
    ) -> None:
        c = COLOURS
        hull = hull_surface(self.hull, pose, n)
        hull_colour = c["contact"] if "hull" in contacts else c["hull"]
        if "grid" in hull:
            ax.plot_surface(
                *_enu(np.stack(hull["grid"], axis=-1)),
                color=hull_colour,
                alpha=0.35,
                linewidth=0,
                shade=True,
            )
        elif "faces" in hull:
            self._faces(ax, hull["faces"], hull_colour, 0.35)
        for i, ((a, b), r) in enumerate(zip(pose.links, pose.radii)):
            name = f"{self.robot.joints[i].name} link"
            colour = c["contact"] if name in contacts else c["link"]
            grid = np.stack(capsule_mesh(a, b, r, max(n // 2 + 2, 8)), axis=-1)
            ax.plot_surface(*_enu(grid), color=colour, alpha=0.9, linewidth=0, shade=True)
        size = float(np.max(self.hull.size)) if self.hull.kind != "none" else 0.5
        arrow = 0.3 * size
        P, D = pose.thruster_positions, pose.thruster_directions
        for ok, colour, marker in ((~failed, c["thruster"], "^"), (failed, c["failed"], "x")):
            if not ok.any():
                continue
            ax.quiver(*_enu(P[ok]), *_enu(D[ok] * arrow), color=colour, linewidth=1.2)
            ax.scatter(*_enu(P[ok]), color=colour, marker=marker, s=14, depthshade=False)

    def _draw_paths(self, ax: Any, pose: Pose) -> None:
        c = COLOURS
        ax.plot(*_enu(self.plan.ee_ref), color=c["demanded"], lw=0.9, ls="--")
        ax.plot(*_enu(self.plan.ee), color=c["planned"], lw=1.3)
        ax.scatter(*_enu(pose.ee[None, :]), color=c["planned"], s=12, depthshade=False)

    def _draw_environment(self, ax: Any, contacts: set[str], n: int) -> None:
        c = COLOURS
        seabed = self._seabed_plane()
        if seabed is not None:
            self._draw_seabed(ax, *seabed, c["contact"] if "seabed" in contacts else c["seabed"])
        for name, shape in self.environment.numbered():
            colour = c["contact"] if name in contacts else c["obstacle"]
            surface = shape.surface(self.lo, self.hi, n)
            if "grid" in surface:
                grid = np.stack(surface["grid"], axis=-1)
                ax.plot_surface(*_enu(grid), color=colour, alpha=0.5, lw=0)
            elif "faces" in surface:
                self._faces(ax, surface["faces"], colour, 0.5)

    def _draw_seabed(self, ax: Any, n: np.ndarray, d: float, colour: str) -> None:
        """The plane ``n . x = d`` over the drawing's horizontal extent (if not vertical)."""
        if abs(n[2]) < 1e-3:
            return
        x = np.linspace(self.lo[0], self.hi[0], 2)
        y = np.linspace(self.lo[1], self.hi[1], 2)
        X, Y = np.meshgrid(x, y)
        Z = (d - n[0] * X - n[1] * Y) / n[2]
        if np.all(Z > self.hi[2]) or np.all(Z < self.lo[2]):
            return  # outside the drawn box
        ax.plot_surface(Y, X, np.clip(Z, self.lo[2], self.hi[2]), color=colour, alpha=0.3, lw=0)

    @staticmethod
    def _faces(ax: Any, faces: np.ndarray, colour: str, alpha: float) -> None:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        quads = [np.column_stack(_enu(f)) for f in faces]
        ax.add_collection3d(Poly3DCollection(quads, facecolor=colour, alpha=alpha, lw=0.3))


def instants(plan: Plan, times: Sequence[float] | None = None, n: int = 6) -> list[float]:
    """The drawn instants [s]: ``times``, else ``n`` evenly spaced from the plan's start
    to its end.

    Raises
    ------
    InvalidRequestError
        (field ``times``) a time that is not a number or outside the plan's span (a
        drawing at a time the plan does not reach would show another instant).
    """
    t0, t1 = float(plan.t[0]), float(plan.t[-1])
    if times:
        slack = 1e-9 * max(1.0, abs(t1))
        bad = [t for t in times if not (t0 - slack <= float(t) <= t1 + slack)]
        if bad:
            raise InvalidRequestError(
                f"times: {', '.join(f'{float(t):g}' for t in bad)} s outside the plan, which "
                f"runs from {t0:g} to {t1:g} s",
                field="times",
            )
        return [min(max(float(t), t0), t1) for t in times]
    return list(np.linspace(t0, t1, max(int(n), 1)))

"""``planner.drawing`` and ``uvms-plan show``: the drawn geometry against the dynamics'
kinematics and the allocation matrix, the meshes against their equations, contacts on
poses known to collide, and the files (PNG, GIF frames) the command writes."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from conftest import random_state
from scipy.spatial.transform import Rotation

from models.errors import InvalidRequestError
from models.geometry import hull_shape
from planner.cli import main
from planner.drawing import PoseModel, Scene, draw_instants, frame_times, posture_strip
from planner.drawing.pose import box_faces, capsule_mesh, ellipsoid_mesh, hull_surface
from planner.plan_result import Plan

GEOM = 1e-12  # [m] drawn points vs the dynamics' / the meshes' equations


def sweep_plan(
    robot, dyn, J1_end_deg: float = 170.0, nodes: int = 21, duration: float = 2.0
) -> Plan:
    """At rest but for J1 turning from home to ``J1_end_deg``: past ~120 deg link 1
    (mounted at the bow, pointing forward at 0) swings back through the hull; T1 and T5
    fail at half time."""
    t = np.linspace(0.0, duration, nodes)
    q = np.tile(np.asarray(robot.home_q, dtype=float), (nodes, 1))
    q[:, 6] = np.linspace(q[0, 6], np.radians(J1_end_deg), nodes)
    ee = np.array([dyn.ee_position(qk) for qk in q])
    zeros = np.zeros_like(q)
    return Plan(
        t=t,
        q=q,
        w=zeros,
        w_dot=zeros,
        F=np.zeros((nodes - 1, robot.n_actuators)),
        ee=ee,
        ee_ref=ee,
        method="test",
        robot_name=robot.name,
        task_name="J1 sweep",
        faults=((0, duration / 2), (4, duration / 2)),
    )


@pytest.fixture(scope="module")
def plan_file(paper_robot, paper_dyn, tmp_path_factory):
    path = tmp_path_factory.mktemp("show") / "sweep.npz"
    sweep_plan(paper_robot, paper_dyn).save(path)
    return path


# ---------------------------------------------------------------------- geometry helper
def test_link_capsules_end_at_the_dynamics_link_positions(paper_robot, paper_dyn):
    model = PoseModel(paper_robot)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, _ = random_state(paper_robot, rng)
        pose = model(q)
        joints = paper_dyn.link_positions(q)  # (n+2, 3): vehicle, J1..Jn, end-effector
        # every capsule starts at its joint; link i ends at joint i+1 (paper-uvms joints
        # sit at the previous link's tip) and the last one at the end-effector
        np.testing.assert_allclose(pose.links[:, 0], joints[1:-1], atol=GEOM)
        np.testing.assert_allclose(pose.links[:, 1], joints[2:], atol=GEOM)
        np.testing.assert_allclose(pose.ee, paper_dyn.ee_position(q), atol=GEOM)
        lengths = np.linalg.norm(pose.links[:, 1] - pose.links[:, 0], axis=1)
        np.testing.assert_allclose(lengths, [j.link.length for j in paper_robot.joints])
        np.testing.assert_array_equal(pose.radii, [j.link.radius for j in paper_robot.joints])
        # body -> NED rotation: ZYX Euler angles (scipy's intrinsic "ZYX")
        R = Rotation.from_euler("ZYX", q[[5, 4, 3]]).as_matrix()
        np.testing.assert_allclose(pose.R_nb, R, atol=GEOM)


def test_thrusters_drawn_as_the_allocation_matrix_says(paper_robot):
    """Rows 0-2 of E are the body-frame directions, rows 3-5 position x direction."""
    model = PoseModel(paper_robot)
    q, _ = random_state(paper_robot, np.random.default_rng(5))
    pose = model(q)
    E = np.asarray(paper_robot.allocation_matrix)[:6, : paper_robot.n_thrusters]
    d_body = pose.thruster_directions @ pose.R_nb  # NED -> body, row-wise
    r_body = (pose.thruster_positions - q[:3]) @ pose.R_nb
    np.testing.assert_allclose(d_body.T, E[:3], atol=GEOM)
    np.testing.assert_allclose(np.cross(r_body, d_body).T, E[3:], atol=1e-12)


def test_meshes_lie_on_their_surfaces():
    rng = np.random.default_rng(6)
    R = Rotation.from_euler("ZYX", rng.uniform(-1, 1, 3)).as_matrix()
    c, a = np.array([1.0, -2.0, 3.0]), np.array([1.0, 0.5, 0.3])
    P = np.stack(ellipsoid_mesh(c, R, a, 10), axis=-1).reshape(-1, 3)
    body = (P - c) @ R  # R^T (p - c)
    np.testing.assert_allclose(np.sum((body / a) ** 2, axis=1), 1.0, atol=1e-12)
    # capsule: every point at the radius from the segment, both caps reached
    A, B, r = np.array([0.0, 1.0, 2.0]), np.array([1.0, -1.0, 2.5]), 0.2
    P = np.stack(capsule_mesh(A, B, r, 12), axis=-1).reshape(-1, 3)
    ab = B - A
    s = np.clip((P - A) @ ab / (ab @ ab), 0.0, 1.0)
    dist = np.linalg.norm(P - (A + s[:, None] * ab), axis=1)
    np.testing.assert_allclose(dist, r, atol=1e-12)
    assert s.min() == 0.0 and s.max() == 1.0
    # box: 6 faces, every corner at +-h in the box frame
    h = np.array([0.3, 0.2, 0.5])
    F = box_faces(c, R, h)
    assert F.shape == (6, 4, 3)
    np.testing.assert_allclose(np.abs((F.reshape(-1, 3) - c) @ R), np.tile(h, (24, 1)))


def test_hull_surface_is_the_robot_ellipsoid(paper_robot):
    pose = PoseModel(paper_robot)(np.asarray(paper_robot.home_q, dtype=float))
    X, Y, Z = hull_surface(hull_shape(paper_robot), pose, 8)["grid"]
    body = (np.stack([X, Y, Z], axis=-1).reshape(-1, 3) - pose.p_nb) @ pose.R_nb
    a = np.asarray(paper_robot.vehicle.semi_axes)
    np.testing.assert_allclose(np.sum((body / a) ** 2, axis=1), 1.0, atol=1e-12)


# ---------------------------------------------------------------------- contacts
def test_contacts_on_a_link_through_the_hull(paper_robot, paper_dyn):
    scene = Scene(paper_robot, sweep_plan(paper_robot, paper_dyn))
    assert scene.contacts_at(0.0) == set()  # home pose: clear
    assert {"J1 link", "hull"} <= scene.contacts_at(2.0)  # J1 at 170 deg: inside
    np.testing.assert_array_equal(scene.failed_at(0.99)[[0, 4]], [False, False])
    np.testing.assert_array_equal(scene.failed_at(1.0)[[0, 4]], [True, True])


def test_contacts_with_obstacles_and_seabed(paper_robot, paper_dyn):
    plan = sweep_plan(paper_robot, paper_dyn)
    ee0 = [float(v) for v in plan.ee[0]]
    sphere = {"sphere": {"center": ee0, "radius": 0.2}}  # around the end-effector
    seabed = {"depth": ee0[2] + 3.0}  # 3 m below the end-effector
    far = dataclasses.replace(plan, environment={"obstacles": [sphere], "seabed": seabed})
    got = Scene(paper_robot, far).contacts_at(0.0)
    assert {"sphere 0", "J3 link"} <= got and "seabed" not in got
    deep = dataclasses.replace(plan, environment={"seabed": {"depth": ee0[2]}})
    assert {"seabed", "J3 link"} <= Scene(paper_robot, deep).contacts_at(0.0)


# ---------------------------------------------------------------------- files
def test_frame_times(paper_robot, paper_dyn):
    plan = sweep_plan(paper_robot, paper_dyn, nodes=201, duration=12.5)  # dt 62.5 ms
    np.testing.assert_allclose(frame_times(plan, fps=8.0), plan.t[::2])  # real time
    np.testing.assert_allclose(frame_times(plan, every=64), [0.0, 4.0, 8.0, 12.0, 12.5])
    with pytest.raises(InvalidRequestError, match="every"):
        frame_times(plan, every=0)
    with pytest.raises(InvalidRequestError, match="fps"):
        frame_times(plan, fps=0.0)


@pytest.mark.slow
def test_show_writes_png_of_instants(plan_file, tmp_path, capsys):
    out = tmp_path / "instants.png"
    assert main(["show", str(plan_file), "--out", str(out), "--times", "0,1.2,2"]) == 0
    text = capsys.readouterr().out
    assert "3 instants" in text and "failed T1, T5" in text and "contact" in text
    import matplotlib.image as mpimg

    assert os.path.getsize(out) > 20_000
    img = mpimg.imread(out)
    assert img.shape[1] > 900 and float(np.var(img[..., :3])) > 1e-3


@pytest.mark.parametrize("times", ["nan", "2.5", "0,inf", "-1"])
def test_show_refuses_times_outside_the_plan(plan_file, tmp_path, capsys, times):
    """The plan runs 0-2 s: a drawing at 2.5 s used to show the robot at 2 s, at NaN
    an empty scene."""
    out = tmp_path / "bad.png"
    assert main(["show", str(plan_file), "--out", str(out), f"--times={times}"]) == 2
    err = capsys.readouterr().err
    assert "times" in err and "outside the plan, which runs from 0 to 2 s" in err
    assert not out.exists()


@pytest.mark.slow
def test_show_writes_gif_frames(plan_file, tmp_path):
    from PIL import Image

    out = tmp_path / "sweep.gif"
    assert main(["show", str(plan_file), "--out", str(out), "--every", "5", "--fps", "4"]) == 0
    assert os.path.getsize(out) > 10_000
    with Image.open(out) as im:
        assert im.n_frames == 5  # nodes 0, 5, 10, 15, 20
        assert im.size[0] > 300


def test_show_mp4_without_ffmpeg_names_gif(plan_file, tmp_path, monkeypatch, capsys):
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    assert main(["show", str(plan_file), "--out", str(tmp_path / "a.mp4")]) == 2
    err = capsys.readouterr().err
    assert "ffmpeg" in err and ".gif" in err
    assert main(["show", str(plan_file), "--out", str(tmp_path / "a.bmp")]) == 2
    assert ".png" in capsys.readouterr().err
    assert main(["show", str(plan_file), "--out", str(tmp_path / "a.png"), "--robot", "odin"]) == 2
    assert "cannot be drawn on robot 'odin'" in capsys.readouterr().err


@pytest.mark.slow
def test_draw_instants_and_strip_report_panels(paper_robot, paper_dyn, tmp_path):
    plan = sweep_plan(paper_robot, paper_dyn)
    panels = draw_instants(paper_robot, plan, tmp_path / "a.svg", n=2)
    assert [p["t"] for p in panels] == [0.0, 2.0]
    assert panels[0]["contacts"] == [] and "J1 link" in panels[1]["contacts"]
    assert (tmp_path / "a.svg").read_text().lstrip().startswith("<?xml")
    rows = posture_strip(
        paper_robot,
        {"sweep": plan, "still": sweep_plan(paper_robot, paper_dyn, 0.0)},
        tmp_path / "strip.png",
        n=3,
    )
    assert [len(v) for v in rows.values()] == [3, 3]
    assert rows["still"][-1]["contacts"] == [] and rows["sweep"][-1]["contacts"]

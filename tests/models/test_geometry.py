"""Collision geometry (models.geometry) against brute-force sampled geometry."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from models import distances
from models.distances import ellipsoid_distance, segment_distance
from models.environment import EnvironmentLayout
from models.errors import InvalidRequestError, RobotDescriptionError
from models.geometry import CollisionModel

TOL = {
    "ellipsoid": 2e-5,  # [m] vs a 1601 x 801 surface grid (grid spacing ~2 mm, error ~h^2)
    "segment": 1e-9,  # [m] closed form vs dense sampling of the segment
    "sampled_capsule": 2e-3,  # [m] brute force over surface samples of both capsules
}


def _ellipsoid_surface(a: np.ndarray, n_th: int = 801, n_ph: int = 1601) -> np.ndarray:
    th = np.linspace(0.0, np.pi, n_th)
    ph = np.linspace(0.0, 2 * np.pi, n_ph)
    TH, PH = np.meshgrid(th, ph)
    pts = np.stack(
        [a[0] * np.cos(TH), a[1] * np.sin(TH) * np.cos(PH), a[2] * np.sin(TH) * np.sin(PH)], -1
    )
    return pts.reshape(-1, 3)


@pytest.mark.parametrize("a", [(1.0, 0.5, 0.5), (0.315, 0.315, 0.305), (2.0, 1.0, 0.3)])
@pytest.mark.slow
def test_point_to_ellipsoid_distance_matches_brute_force(a):
    a = np.array(a)
    p = ca.SX.sym("p", 3)
    f = ca.Function("d", [p], [ellipsoid_distance(p, a)])
    surface = _ellipsoid_surface(a)
    rng = np.random.default_rng(1)
    for _ in range(25):
        x = rng.normal(size=3) * 1.5 * a.max()
        inside = np.sum((x / a) ** 2) < 1.0
        brute = np.min(np.linalg.norm(surface - x, axis=1))
        got = float(f(x))
        if inside:
            assert -brute - 1e-9 <= got <= 0.0  # negative, and no deeper than the true depth
        else:
            assert abs(got - brute) < TOL["ellipsoid"]


def test_point_to_ellipsoid_converges_from_far_away():
    a = np.array([1.0, 0.5, 0.5])
    p = ca.SX.sym("p", 3)
    f = ca.Function("d", [p], [ellipsoid_distance(p, a)])
    for x in ([100.0, 0.0, 0.0], [0.0, 0.0, -60.0], [30.0, -40.0, 20.0]):
        x = np.array(x)
        # far away the distance approaches |x| - (support radius along x / |x|)
        surface = _ellipsoid_surface(a, 401, 801)
        brute = np.min(np.linalg.norm(surface - x, axis=1))
        assert abs(float(f(x)) - brute) < 1e-4


def test_point_to_segment_distance_matches_dense_sampling():
    p, a, b = ca.SX.sym("p", 3), ca.SX.sym("a", 3), ca.SX.sym("b", 3)
    f = ca.Function("d", [p, a, b], [segment_distance(p, a, b)])
    rng = np.random.default_rng(2)
    s = np.linspace(0.0, 1.0, 200_001)[:, None]
    for _ in range(20):
        x, a0, b0 = rng.normal(size=(3, 3))
        brute = np.min(np.linalg.norm(a0 + s * (b0 - a0) - x, axis=1))
        assert abs(float(f(x, a0, b0)) - brute) < TOL["segment"] + 1e-10


def _capsule_surface(a: np.ndarray, b: np.ndarray, r: float, n: int = 60) -> np.ndarray:
    """Points on the capsule surface (cylinder + hemispherical caps)."""
    axis = (b - a) / np.linalg.norm(b - a)
    u = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v
    s = np.linspace(0.0, 1.0, n)[:, None]
    cyl = (a + s * (b - a))[:, None, :] + r * ring[None, :, :]
    rng = np.random.default_rng(3)
    sph = rng.normal(size=(4000, 3))
    sph /= np.linalg.norm(sph, axis=1)[:, None]
    return np.concatenate([cyl.reshape(-1, 3), a + r * sph, b + r * sph])


def _link_ends(robot, dyn, q):
    """NED ends of every link axis (from the kinematics of models.Dynamics)."""
    pts = dyn.link_positions(q)  # vehicle origin, joints..., end-effector
    return [(pts[1 + i], pts[2 + i]) for i in range(robot.n_joints)]


@pytest.mark.slow
def test_link_against_link_and_sphere_rows_match_brute_force(paper_robot, paper_dyn):
    cm = CollisionModel(paper_robot, samples=41)
    rng = np.random.default_rng(4)
    env_dict = {"obstacles": [{"sphere": {"center": [2.5, 0.3, 1.0], "radius": 0.25}}]}
    env = cm.layout.encode(env_dict, 0.0)
    radii = [j.link.radius for j in paper_robot.joints]
    for _ in range(4):
        q = paper_robot.home_q + np.concatenate([rng.normal(size=6) * 0.1, rng.normal(size=3)])
        d = cm.clearance(q, env, fine=True)
        ends = _link_ends(paper_robot, paper_dyn, q)
        # J1 link / J3 link: non-adjacent capsules
        rows = [k for k, n in enumerate(cm.fine_names) if n == "J1 link / J3 link"]
        s1, s3 = _capsule_surface(*ends[0], radii[0]), _capsule_surface(*ends[2], radii[2])
        if np.min(d[rows]) > 0:  # apart: the rows' minimum is the surfaces' distance
            brute = np.min(np.linalg.norm(s1[:, None, :] - s3[None, ::7, :], axis=2))
            assert abs(np.min(d[rows]) - brute) < TOL["sampled_capsule"] * 10
        # J3 link / sphere 0: exact (clamped projection)
        k = cm.fine_names.index("J3 link / sphere 0")
        a, b = ends[2]
        s = np.linspace(0.0, 1.0, 100_001)[:, None]
        c = np.array([2.5, 0.3, 1.0])
        exact = np.min(np.linalg.norm(a + s * (b - a) - c, axis=1)) - radii[2] - 0.25
        assert abs(d[k] - exact) < 1e-6


@pytest.mark.slow
def test_link_against_hull_rows_match_brute_force(paper_robot, paper_dyn):
    cm = CollisionModel(paper_robot, samples=41)
    env = cm.layout.encode(None, 0.0)
    a = np.asarray(paper_robot.vehicle.semi_axes)
    surface = _ellipsoid_surface(a, 201, 401)
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = paper_robot.home_q.copy()
        q[6:] += rng.normal(size=3) * 0.8
        d = cm.clearance(q, env, fine=True)
        ends = _link_ends(paper_robot, paper_dyn, q)  # the vehicle is level at home
        for i, j in enumerate(paper_robot.joints):
            rows = [k for k, n in enumerate(cm.fine_names) if n == f"{j.name} link / hull"]
            lo, hi = ends[i]
            s0 = min((2 * j.link.radius + 0.2) / j.link.length, 1.0) if i == 0 else 0.0
            s = np.linspace(s0, 1.0, 41)
            pts = lo + s[:, None] * (hi - lo) - q[:3]
            brute = np.array([np.min(np.linalg.norm(surface - x, axis=1)) for x in pts])
            inside = np.sum((pts / a) ** 2, axis=1) < 1
            expect = np.where(inside, -np.inf, brute - j.link.radius)
            got = d[rows]
            ok = ~inside
            assert np.all(np.abs(got[ok] - expect[ok]) < 5e-3)  # grid spacing of the surface
            assert np.all(got[inside] < 0)


@pytest.mark.slow
def test_seabed_rows_are_the_support_distances(paper_robot, paper_dyn):
    cm = CollisionModel(paper_robot)
    q = paper_robot.home_q.copy()
    q[2] = 2.0  # vehicle 2 m deep
    env = cm.layout.encode({"seabed": {"depth": 4.0}, "clearance": 0.1})
    d = cm.clearance(q, env, fine=False)
    k = cm.names.index("hull / seabed")
    assert d[k] == pytest.approx(4.0 - (2.0 + 0.5) - 0.1, abs=1e-9)  # semi-axis z = 0.5
    ends = _link_ends(paper_robot, paper_dyn, q)
    deepest = max(max(a[2], b[2]) + j.link.radius for (a, b), j in zip(ends, paper_robot.joints))
    link_rows = [v for n, v in zip(cm.names, d) if n.endswith("link / seabed")]
    assert min(link_rows) == pytest.approx(4.0 - deepest - 0.1, abs=1e-9)
    # a tilted plane by point and normal: the same as the depth form when horizontal
    env2 = cm.layout.encode({"seabed": {"point": [0, 0, 4.0], "normal": [0, 0, 2.0]}}, 0.1)
    np.testing.assert_allclose(cm.clearance(q, env2, fine=False), d, atol=1e-12)


@pytest.mark.slow
def test_box_gap_is_a_lower_bound_and_exact_on_a_face(paper_robot):
    cm = CollisionModel(paper_robot)
    q = paper_robot.home_q.copy()
    # a wall in front of the vehicle, facing it (the hull's nose at x = 1.0)
    box = {"box": {"center": [4.0, 0.0, 0.0], "half_extents": [0.5, 3.0, 3.0], "yaw": 0.0}}
    env = cm.layout.encode({"obstacles": [box]}, 0.0)
    d = cm.clearance(q, env, fine=False)
    k = cm.names.index("hull / box 0")
    # face-closest: the true distance, less at most the smooth maximum's shift log(6)/beta
    assert 2.5 - math.log(6) / distances._BETA - 1e-9 <= d[k] <= 2.5 + 1e-12


def test_inactive_slots_read_far_and_too_many_obstacles_are_refused(paper_robot):
    cm = CollisionModel(paper_robot, layout=EnvironmentLayout.of({"sphere": 1}))
    env = cm.layout.encode(None, 0.05)
    d = cm.clearance(paper_robot.home_q, env, fine=False)
    assert np.all(d[[k for k, n in enumerate(cm.names) if "sphere" in n]] >= 99.0)
    two = {"obstacles": [{"sphere": {"center": [5, 0, 0], "radius": 1.0}}] * 2}
    with pytest.raises(InvalidRequestError) as e:
        cm.layout.encode(two, 0.05)
    assert e.value.field == "environment.obstacles[1]"


def test_robot_file_collision_body(paper_robot):
    from importlib import resources

    import tomllib

    from models.geometry import hull_shape
    from models.robot_file import parse_robot

    text = (resources.files("models") / "presets" / "paper-uvms.toml").read_text()
    data = tomllib.loads(text)
    data["vehicle"]["collision"] = {"type": "box", "half_extents": [1.0, 0.5, 0.4]}
    box = parse_robot(data)
    assert hull_shape(box).kind == "box"
    assert hull_shape(paper_robot).kind == "ellipsoid"
    cm = CollisionModel(box)
    q = box.home_q.copy()
    q[2] = 1.0
    env = cm.layout.encode({"seabed": {"depth": 2.0}}, 0.0)
    k = cm.names.index("hull / seabed")
    assert cm.clearance(q, env, fine=False)[k] == pytest.approx(2.0 - 1.4, abs=1e-12)
    data["vehicle"]["collision"] = {"type": "box", "half_extents": [1.0, 0.0, 0.4]}
    with pytest.raises(RobotDescriptionError):
        parse_robot(data)

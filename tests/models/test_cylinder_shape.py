"""The cylinder obstacle (models/environment/shapes/cylinder.py) against mathematics.

Point distances against a densely sampled surface and known points; the hull's rows
against the brute-force distance between a sampled hull surface and the cylinder (the
NLP's rows never above it, the reports' close to it); the link rows exact at their
samples; the encoding, the validation, the drawing.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.spatial import cKDTree

from models.environment import SHAPES, Environment, EnvironmentLayout
from models.environment.shapes.cylinder import CylinderObstacle, cylinder_point_distance
from models.errors import InvalidRequestError
from models.geometry import CollisionModel
from models.spatial import rpy_matrix

TOL = {
    "surface": 2e-3,  # [m] vs a surface sampled every ~1 mm (error ~ spacing^2 / R)
    "grid": 1e-6,  # [m] the hull's brute force over a grid is above the true distance
    "report": 1e-3,  # [m] the reports' axis samples over the true distance (measured 0.45 mm)
    "exact": 1e-9,  # [m] closed forms against each other
}


def _reference(X: np.ndarray, c: np.ndarray, u: np.ndarray, R: float, h: float | None):
    """Signed distances (K,) of the points X (K, 3) to a cylinder (numpy, independent)."""
    D = X - c
    t = D @ u
    rho = np.linalg.norm(D - np.outer(t, u), axis=1)
    if h is None:
        return rho - R
    dr, dz = rho - R, np.abs(t) - h
    return np.hypot(np.maximum(dr, 0), np.maximum(dz, 0)) + np.minimum(np.maximum(dr, dz), 0)


def _casadi_distance(X: np.ndarray, c, u, R, h):
    """``cylinder_point_distance`` evaluated on X (K, 3); h None: infinite."""
    P = ca.SX.sym("P", 3, X.shape[0])
    p = ca.SX.sym("p", 9)
    d = cylinder_point_distance(P, p[0:3], p[3:6], p[6], p[7], p[8])
    f = ca.Function("d", [P, p], [d])
    params = [*c, *u, R, 0.0 if h is None else h, 0.0 if h is None else 1.0]
    return np.asarray(f(X.T, params)).ravel()


def _surface(c, u, R, h, n=720, m=400):
    """Points on the cylinder's surface: side, and for a finite one both end discs."""
    e1 = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2  # (n, 3)
    span = h if h is not None else 6.0
    t = np.linspace(-span, span, m)
    side = c + t[:, None, None] * u + R * ring[None, :, :]
    parts = [side.reshape(-1, 3)]
    if h is not None:
        r = np.linspace(0.0, R, m // 4)
        disc = r[:, None, None] * ring[None, :, :]
        parts += [(c + s * h * u + disc).reshape(-1, 3) for s in (-1.0, 1.0)]
    return np.vstack(parts)


@pytest.mark.parametrize("h", [0.8, None])
def test_point_distance_matches_a_sampled_surface(h):
    rng = np.random.default_rng(11)
    c, R = np.array([1.0, -2.0, 4.0]), 0.5
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    S = _surface(c, u, R, h)
    X = c + rng.normal(size=(60, 3)) * 1.2
    if h is None:  # keep the points where the sampled piece of the side is long enough
        X = X[np.abs((X - c) @ u) < 3.0]
    got = _casadi_distance(X, c, u, R, h)
    brute = cKDTree(S).query(X)[0]  # the nearest surface sample
    inside = got < 0
    assert inside.any() and (~inside).any()
    np.testing.assert_allclose(got[~inside], brute[~inside], atol=TOL["surface"])
    np.testing.assert_allclose(got[inside], -brute[inside], atol=TOL["surface"])
    np.testing.assert_allclose(got, _reference(X, c, u, R, h), atol=TOL["exact"])


def test_point_distance_at_known_points():
    c, u, R, h = np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.5, 2.0
    X = np.array(
        [
            [0.0, 0.0, 0.0],  # on the axis, at the centre: the side is nearest
            [0.0, 0.0, 1.9],  # on the axis near an end: the end face
            [1.5, 0.0, 0.3],  # beside it: radially
            [0.0, 0.0, -3.0],  # beyond an end, on the axis
            [0.5 + 0.3, 0.0, 2.0 + 0.4],  # beyond the rim: 0.3 out, 0.4 up
        ]
    )
    expect = [-0.5, -0.1, 1.0, 1.0, 0.5]
    np.testing.assert_allclose(_casadi_distance(X, c, u, R, h), expect, atol=TOL["exact"])
    # infinite: the distance to the axis less the radius, wherever along it
    np.testing.assert_allclose(
        _casadi_distance(X, c, u, R, None), [-0.5, -0.5, 1.0, -0.5, 0.3], atol=TOL["exact"]
    )


def _hull_cases(n_cases: int, seed: int):
    """Random vehicle poses (paper-uvms, 5 m deep) beside random cylinders, as (q, body)."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n_cases):
        q = np.zeros(9)
        q[2] = 5.0
        q[3:5] = rng.uniform(-0.4, 0.4, 2)
        q[5] = rng.uniform(-np.pi, np.pi)
        u = np.array([0.0, 0.0, 1.0]) if k % 3 == 0 else rng.normal(size=3)
        u /= np.linalg.norm(u)
        R = float(rng.uniform(0.1, 1.0))
        away = rng.normal(size=3)
        away -= u * (away @ u)
        away /= np.linalg.norm(away)
        point = q[:3] + (rng.uniform(0.6, 3.0) + R) * away + rng.uniform(-1.5, 1.5) * u
        body = {"point": point.tolist(), "axis": u.tolist(), "radius": R}
        if k % 2 == 0:
            body["length"] = float(rng.uniform(0.5, 3.0))
        out.append((q, body))
    return out


def _hull_points(robot, q: np.ndarray) -> np.ndarray:
    a = np.asarray(robot.vehicle.semi_axes)
    th, ph = np.meshgrid(np.linspace(0, np.pi, 201), np.linspace(0, 2 * np.pi, 401))
    S = np.stack(
        [a[0] * np.cos(th), a[1] * np.sin(th) * np.cos(ph), a[2] * np.sin(th) * np.sin(ph)]
    )
    R_nb = np.asarray(ca.DM(rpy_matrix(*q[3:6])))
    return q[:3] + S.reshape(3, -1).T @ R_nb.T


def _true_distance(robot, q, body) -> tuple[float, bool]:
    """The brute-force distance between the hull's surface and the cylinder, and whether
    the cylinder's nearest point is on its side (not an end face or the rim)."""
    cyl = CylinderObstacle.model_validate(body)
    c, u, R, h = np.asarray(cyl.encode()[:3]), cyl.unit_axis, cyl.radius, None
    if cyl.length is not None:
        h = 0.5 * cyl.length
    X = _hull_points(robot, q)
    d = _reference(X, c, u, R, h)
    k = int(np.argmin(d))
    side = h is None or abs((X[k] - c) @ u) < h
    return float(d[k]), side


def _hull_row(model: CollisionModel, q, body) -> float:
    layout = model.layout
    env = layout.encode({"obstacles": [{"cylinder": body}]}, 0.0)
    d = model.clearance(q, env, fine=False)
    return float(min(v for n, v in zip(model.names, d) if n == "hull / cylinder 0"))


@pytest.mark.slow
def test_the_nlp_rows_of_the_hull_never_exceed_the_true_distance(paper_robot):
    """The conservative-bound property the NLP's rows rely on: a row >= 0 keeps the hull
    clear. How low they are (the module docstring of the shape quotes 200 cases)."""
    layout = EnvironmentLayout.of({"cylinder": 1})
    model = CollisionModel(paper_robot, samples=5, layout=layout, fine_samples=2, exact=False)
    low = {True: [], False: []}
    for q, body in _hull_cases(60, seed=0):
        true, _ = _true_distance(paper_robot, q, body)
        if true <= 0.0:
            continue
        row = _hull_row(model, q, body)
        assert row <= true + TOL["grid"]
        low["length" in body].append(true - row)
    for finite, errs in low.items():
        assert len(errs) > 20
        assert np.median(errs) < 0.04 and np.max(errs) < 0.15, (finite, np.median(errs))


@pytest.mark.slow
def test_the_reports_of_the_hull_are_close_to_the_true_distance(paper_robot):
    """Exact (to the axis' sampling) where the cylinder's nearest point is on its side;
    conservative beyond an end or across the rim (6 cm low at worst in 200 cases)."""
    layout = EnvironmentLayout.of({"cylinder": 1})
    model = CollisionModel(paper_robot, samples=41, layout=layout, fine_samples=2, exact=True)
    beside, beyond = [], []
    for q, body in _hull_cases(40, seed=1):
        true, side = _true_distance(paper_robot, q, body)
        if true <= 0.0:
            continue
        row = _hull_row(model, q, body)
        assert row <= true + TOL["report"]
        (beside if side else beyond).append(true - row)
    assert len(beside) > 20 and len(beyond) > 3
    assert np.max(np.abs(beside)) < TOL["report"]
    assert np.max(beyond) < 0.1


def test_a_hull_centred_in_the_cylinder_reads_deep(paper_robot):
    layout = EnvironmentLayout.of({"cylinder": 1})
    q = np.array([0.0, 0.0, 5.0, 0, 0, 0, 0, 0, 0])
    for exact in (False, True):
        model = CollisionModel(paper_robot, samples=5, layout=layout, fine_samples=2, exact=exact)
        for body in (
            {"point": [0.0, 0.0, 0.0], "radius": 0.3},
            {"point": [0.0, 0.0, 4.0], "radius": 0.3, "length": 2.0},
        ):
            assert _hull_row(model, q, body) <= -0.3


def test_the_link_rows_are_exact_at_their_samples(paper_robot, paper_dyn):
    layout = EnvironmentLayout.of({"cylinder": 2})
    model = CollisionModel(paper_robot, samples=5, layout=layout, fine_samples=9, exact=False)
    bodies = [
        {"point": [2.0, 0.4, 0.0], "radius": 0.2},
        {"point": [1.5, -0.6, 5.3], "axis": [0.3, 1.0, 0.2], "radius": 0.15, "length": 1.2},
    ]
    env = Environment.parse({"obstacles": [{"cylinder": b} for b in bodies], "clearance": 0.0})
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = paper_robot.home_q + np.concatenate([rng.normal(size=6) * 0.05, rng.normal(size=3)])
        d = model.clearance(q, layout.encode(env), fine=True)
        ends = paper_dyn.link_positions(q)
        s = np.linspace(0.0, 1.0, 9)[:, None]
        for k, shape in enumerate(o.shape for o in env.obstacles):
            c, u, R = np.asarray(shape.encode()[:3]), shape.unit_axis, shape.radius
            h = None if shape.length is None else 0.5 * shape.length
            for i, joint in enumerate(paper_robot.joints):
                rows = [
                    j
                    for j, n in enumerate(model.fine_names)
                    if n == f"{joint.name} link / cylinder {k}"
                ]
                X = ends[1 + i] + s * (ends[2 + i] - ends[1 + i])
                expect = _reference(X, c, u, R, h) - joint.link.radius
                np.testing.assert_allclose(d[rows], expect, atol=TOL["exact"])


def test_encoding_and_its_place_in_the_catalogue():
    assert list(SHAPES)[-1] == "cylinder" and SHAPES["cylinder"] is CylinderObstacle
    infinite = CylinderObstacle.model_validate(
        {"point": [1, 2, 3], "axis": [0, 0, 2], "radius": 0.5}
    )
    assert infinite.encode() == [1.0, 2.0, 3.0, 0.0, 0.0, 1.0, 0.5, 0.0, 0.0]
    finite = CylinderObstacle.model_validate(
        {"point": [1, 2, 30], "axis": [0, 0, -1], "radius": 0.6, "length": 20}
    )
    assert finite.encode() == [1.0, 2.0, 20.0, 0.0, 0.0, -1.0, 0.6, 10.0, 1.0]
    env = Environment.parse(
        {
            "obstacles": [
                {"sphere": {"center": [0, 0, 9], "radius": 1}},
                {"cylinder": infinite.model_dump(exclude_none=True)},
            ]
        }
    )
    layout = EnvironmentLayout.fitting(env)
    v = layout.encode(env)
    o = layout.offsets()["cylinder"]
    assert v.size == layout.size == 6 + 5 + 10
    np.testing.assert_array_equal(v[o : o + 10], [1.0, *infinite.encode()])


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"point": [0, 0, 0], "axis": [0, 0, 0], "radius": 1.0}, "cylinder.axis"),
        ({"point": [0, 0, 0], "radius": -1.0}, "cylinder.radius"),
        ({"point": [0, 0, 0], "radius": 1.0, "length": 0.0}, "cylinder.length"),
        ({"point": [0, 0], "radius": 1.0}, "cylinder.point"),
        ({"point": [0, 0, 0]}, "cylinder.radius"),
        ({"point": [0, 0, 0], "radius": 1.0, "height": 2.0}, "cylinder.height"),
    ],
)
def test_bad_cylinders_are_refused_naming_the_field(body, field):
    with pytest.raises(InvalidRequestError) as e:
        Environment.parse({"obstacles": [{"cylinder": body}]})
    assert e.value.field == f"environment.obstacles[0].{field}"


def test_too_many_cylinders_are_refused():
    many = [{"cylinder": {"point": [k, 0, 0], "radius": 0.1}} for k in range(5)]
    with pytest.raises(InvalidRequestError) as e:
        Environment.parse({"obstacles": many})
    assert e.value.field == "environment.obstacles" and "at most 4" in str(e.value)


def test_the_drawing_lies_on_the_cylinder():
    lo, hi = np.array([-5.0, -5.0, 0.0]), np.array([5.0, 5.0, 10.0])
    finite = CylinderObstacle.model_validate(
        {"point": [1, 1, 9], "axis": [0.2, 0, -1], "radius": 0.4, "length": 5}
    )
    grid = np.stack(finite.surface(lo, hi, 12)["grid"], axis=-1).reshape(-1, 3)
    c, u = np.asarray(finite.encode()[:3]), finite.unit_axis
    assert np.max(np.abs(_reference(grid, c, u, 0.4, 2.5))) < 1e-9
    assert finite.extent()[1] == pytest.approx(np.hypot(2.5, 0.4))
    riser = CylinderObstacle.model_validate({"point": [1, 1, 0], "radius": 0.3})
    assert riser.extent() is None  # unbounded: the drawing does not grow for it
    grid = np.stack(riser.surface(lo, hi, 12)["grid"], axis=-1).reshape(-1, 3)
    assert (
        np.max(np.abs(_reference(grid, np.array([1.0, 1, 0]), riser.unit_axis, 0.3, None))) < 1e-9
    )
    assert grid[:, 2].min() == pytest.approx(0.0) and grid[:, 2].max() == pytest.approx(10.0)
    away = CylinderObstacle.model_validate({"point": [9, 9, 0], "radius": 0.3})
    assert away.surface(lo, hi, 12) == {}


def test_the_nlp_link_rows_hold_between_their_samples(paper_robot, paper_dyn):
    """Beside a riser the link rows keep s^2 / (8 R) more than their samples' distance:
    the distance along the link, sampled densely, never dips below the rows' minimum, also
    when the link passes nearest the riser between two of its samples."""
    layout = EnvironmentLayout.of({"cylinder": 1})
    model = CollisionModel(paper_robot, samples=5, layout=layout, fine_samples=2, exact=False)
    rng = np.random.default_rng(7)
    s = np.linspace(0.0, 1.0, 401)[:, None]
    for _ in range(12):
        q = paper_robot.home_q + np.concatenate([rng.normal(size=6) * 0.05, rng.normal(size=3)])
        ends = paper_dyn.link_positions(q)
        i = int(rng.integers(paper_robot.n_joints))
        a, b, r = ends[1 + i], ends[2 + i], paper_robot.joints[i].link.radius
        d = (b - a) / np.linalg.norm(b - a)
        side = np.cross(d, rng.normal(size=3))
        side /= np.linalg.norm(side)
        u = np.cross(d, side)  # the riser's axis, across the link, nearest it at s = 0.375
        R = float(rng.uniform(0.1, 0.5))
        point = a + 0.375 * (b - a) + (R + r + 0.02) * side
        body = {"point": point.tolist(), "axis": u.tolist(), "radius": R}
        env = layout.encode({"obstacles": [{"cylinder": body}]}, 0.0)
        name = f"{paper_robot.joints[i].name} link / cylinder 0"
        rows = model.clearance(q, env, fine=False)
        lowest = min(v for n, v in zip(model.names, rows) if n == name)
        dense = _reference(a + s * (b - a), point, u, R, None).min() - r
        assert dense == pytest.approx(0.02, abs=1e-9)
        assert dense >= lowest - TOL["exact"]

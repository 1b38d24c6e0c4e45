"""Task trajectories (planner.tasks) against mathematics and known answers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from models.errors import InvalidRequestError, UnknownNameError
from planner.tasks import (
    PiecewisePolynomial,
    Task,
    cubic_spline_path,
    list_tasks,
    load_task,
    parabolic_blend_path,
    task_parameters,
)

NAMES = ["square", "circle", "line", "odin-depth-sway-surge"]

# tolerances, one table
TOL = {
    "exact": 1e-12,  # identities that hold to rounding [m, m/s, ...]
    "fd_rel": 1e-5,  # central differences vs analytic derivative, relative to the peak
    "square_p30": 0.0136,  # bound on max |series(p1 = 30) - eqs. 18-19| [m] (measured 0.01350)
}


def paper_square(t: np.ndarray, k: float = 1.0, L: float = 5.0) -> np.ndarray:
    """Eqs. (18)-(19) as printed (y(t) of eq. 19: k, 3k - 4kt/L, -k, 4kt/L - 7k)."""
    t = np.mod(t, 2 * L)
    x = np.select(
        [t <= L / 2, t <= L, t <= 3 * L / 2],
        [4 * k * t / L - k, k + 0 * t, 5 * k - 4 * k * t / L],
        -k + 0 * t,
    )
    y = np.select(
        [t <= L / 2, t <= L, t <= 3 * L / 2],
        [k + 0 * t, 3 * k - 4 * k * t / L, -k + 0 * t],
        4 * k * t / L - 7 * k,
    )
    return np.column_stack([x, y, np.zeros_like(t)])


def fd_errors(curve, t: np.ndarray, h: float) -> list[float]:
    """Relative error of derivatives 1..3 vs central differences of the one below."""
    errs = []
    for d in (1, 2, 3):
        fd = (curve.evaluate(t + h, d - 1) - curve.evaluate(t - h, d - 1)) / (2 * h)
        an = curve.evaluate(t, d)
        errs.append(float(np.abs(fd - an).max() / max(np.abs(an).max(), 1e-12)))
    return errs


def joint_limits(path: PiecewisePolynomial) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Left and right limits of derivatives 0..3 at the interior joints, from the coefficients."""
    c, h = path.ppoly.c[::-1].transpose(1, 0, 2), np.diff(path.breaks)  # (n, degree + 1, m)
    left, right = [], []
    for d in range(4):
        if d >= c.shape[1]:
            left.append(np.zeros_like(c[:-1, 0, :]))
            right.append(np.zeros_like(c[1:, 0, :]))
            continue
        k = np.arange(d, c.shape[1])
        fact = np.array([math.perm(int(j), d) for j in k], dtype=float)
        dc = c[:, d:, :] * fact[None, :, None]
        powers = h[:, None] ** (k - d)[None, :]
        left.append(np.einsum("ik,ikm->im", powers, dc)[:-1])
        right.append(dc[1:, 0, :])
    return left, right


# ------------------------------------------------------------------------------- basics


def test_list_and_load_named_tasks():
    names = list_tasks()
    assert list(names) == NAMES
    assert all(isinstance(v, str) and v for v in names.values())
    for name in NAMES:
        task = load_task(name)
        assert isinstance(task, Task) and task.name == name
        assert np.abs(task.position(0.0)).max() < TOL["exact"]  # offsets from the start
        assert task.position(task.time_grid()).shape == (len(task.time_grid()), 3)
        again = load_task(task.to_spec())
        t = task.time_grid()
        assert np.abs(again.position(t) - task.position(t)).max() < TOL["exact"]
        json.dumps(task.to_spec())
        json.dumps(task.params)
    assert load_task("square").dt == 0.05 and load_task("square").duration == 10.0
    assert load_task("circle").duration == 20.0 and load_task("line").duration == 15.0
    assert load_task("odin-depth-sway-surge").duration == 400.0


def test_load_task_forms_and_params_override():
    a = load_task("square", harmonics=10)
    b = load_task({"name": "square", "params": {"harmonics": 10}})
    t = np.linspace(0, 10, 101)
    assert np.abs(a.position(t) - b.position(t)).max() == 0.0
    assert a.fourier.n_harmonics == 10 and a.params["harmonics"] == 10
    assert load_task(a) is a
    p = a.params
    p["k"] = 99.0
    assert a.params["k"] == 1.0  # params are a copy
    assert task_parameters("line")["length"] == 10.0


@pytest.mark.parametrize(
    "name,params",
    [(n, {}) for n in NAMES]
    + [("square", {"ramp": True}), ("circle", {"ramp": 3.0}), ("line", {"direction": [1, 2, 2]})],
)
def test_derivatives_match_finite_differences(name, params):
    task = load_task(name, **params)
    T = task.duration
    t = np.linspace(0.0, T, 397)[1:-1] + 1e-3 * T / 7  # off the pieces' joints
    h = 1e-5 * max(T, 1.0)
    assert max(fd_errors(task, t, h)) < TOL["fd_rel"]


def test_time_grid_and_anchoring():
    task = load_task("square")
    g = task.time_grid()
    assert g[0] == 0.0 and g[-1] == 10.0 and len(g) == 201
    g = task.time_grid(0.03)
    assert np.diff(g).max() <= 0.03 + 1e-15 and g[-1] == 10.0
    p0 = np.array([1.0, 2.0, -3.0])
    moved = task.anchored(p0)
    t = np.linspace(0, 10, 77)
    assert np.abs(moved.position(0.0)[0] - p0).max() < TOL["exact"]
    assert np.abs(moved.position(t) - task.position(t) - p0).max() < TOL["exact"]
    assert np.abs(moved.raw_position(t) - task.raw_position(t) - p0).max() < TOL["exact"]
    assert np.abs(moved.velocity(t) - task.velocity(t)).max() == 0.0
    assert np.abs(task.origin).max() == 0.0  # the original is unchanged
    with pytest.raises(InvalidRequestError) as e:
        task.anchored([0.0, np.nan, 0.0])
    assert e.value.field == "task.origin"


# ------------------------------------------------------------------------------- square


def test_square_raw_path_is_eqs_18_19():
    task = load_task("square")
    t = np.linspace(0.0, 10.0, 4001)
    shift = task.raw_position(t) - paper_square(t)
    assert np.abs(shift - shift[0]).max() < TOL["exact"]  # same path, one constant offset


def test_square_truncated_series_vs_piecewise_definition():
    """max |series - eqs. 18-19| is the series tail at a corner, (8k/pi^2) sum_{odd r > p1} 1/r^2
    (the corners are kinks); it falls with p1 and is 1.35 cm at p1 = 30."""
    t = np.linspace(0.0, 10.0, 20001)
    devs = {}
    for p1 in (10, 20, 30):
        task = load_task("square", harmonics=p1)
        offset = task.position(t) - task.raw_position(t)
        devs[p1] = float(np.linalg.norm(offset, axis=1).max() / math.sqrt(2))  # per axis
        r = np.arange(1, p1 + 1, 2)  # odd harmonics; sum over all odd r of 1/r^2 = pi^2/8
        tail = 1.0 - 8 / np.pi**2 * np.sum(1.0 / r**2)
        per_axis = float(np.abs(offset).max())
        assert per_axis == pytest.approx(tail, rel=1e-4)
    assert devs[10] > devs[20] > devs[30]
    assert (
        float(np.abs(load_task("square").position(t) - load_task("square").raw_position(t)).max())
        < TOL["square_p30"]
    )


@pytest.mark.slow
def test_square_speed_and_start_velocity():
    task = load_task("square")
    t = np.linspace(0.0, 10.0, 100001)
    raw = task.raw_position(t)
    raw_len = np.linalg.norm(np.diff(raw, axis=0), axis=1).sum()
    assert raw_len / 10.0 == pytest.approx(0.8, rel=1e-9)  # 8 m in 10 s
    smooth_len = np.linalg.norm(np.diff(task.position(t), axis=0), axis=1).sum()
    assert smooth_len / 10.0 == pytest.approx(0.8, rel=0.01)  # corners cut by the series
    # the series at the corner t = 0 gives the mean of the velocities on both sides
    assert task.start_velocity == pytest.approx([0.4, 0.4, 0.0], abs=0.01)
    assert np.abs(task.position(t)[:, 2]).max() == 0.0  # horizontal plane


def test_square_waypoints_and_parabolic_blend_version():
    task = load_task("square")
    wt, wp = task.waypoints
    assert np.allclose(wt, [0, 2.5, 5.0, 7.5, 10.0])
    assert np.allclose(wp[:, :2], [[0, 0], [2, 0], [2, -2], [0, -2], [0, 0]])
    conv = task.with_parabolic_blends()
    assert conv.duration == task.duration and not conv.periodic
    assert np.abs(conv.position(0.0)).max() == 0.0
    assert np.abs(conv.velocity([0.0, 10.0])).max() < TOL["exact"]
    # default blend 0.25 * 2.5 s; side speeds 2 / (2.5 - tb / 2) on the first and last side
    # (they start / end at rest), 0.8 m/s between; corners missed by |dv| tb / 8
    tb = 0.625
    assert conv.params["blend_time"] == pytest.approx(tb)
    ve = 2.0 / (2.5 - tb / 2)
    dv = np.array([math.hypot(ve, 0.8), 0.8 * math.sqrt(2), math.hypot(ve, 0.8)])
    miss = np.linalg.norm(conv.position(wt[1:-1]) - wp[1:-1], axis=1)
    assert miss == pytest.approx(dv * tb / 8, rel=1e-9)
    assert np.abs(conv.raw_position(wt) - wp).max() < TOL["exact"]
    tt = np.linspace(0, 10, 10001)
    a_peak = max(ve / tb, dv.max() / tb)
    assert np.linalg.norm(conv.acceleration(tt), axis=1).max() == pytest.approx(a_peak, rel=1e-9)
    with pytest.raises(InvalidRequestError):
        load_task("circle").with_parabolic_blends()


@pytest.mark.parametrize("ramp", [False, True])
def test_corner_blends_keep_the_tasks_clock(ramp):
    """The conventional path on the task's clock: the raw square's corners, 2 m per side in
    2.5 s of periodic time at 0.8 m/s, blends of tb at the three interior corners (missed
    by |dv| tb / 8 = 0.8 sqrt 2 tb / 8), the raw path itself away from the blends, and the
    task's start and stop (at rest with the ramp, moving without it)."""
    task = load_task({"name": "square", "params": {"ramp": ramp}})
    tb = 0.5
    conv = task.with_corner_blends(tb)
    assert conv.duration == task.duration and conv.time_warp is task.time_warp
    wt = np.asarray(task.waypoints[0])
    corners = task.raw_position(wt)
    np.testing.assert_allclose(conv.position(wt[[0, -1]]), corners[[0, -1]], atol=TOL["exact"])
    miss = np.linalg.norm(conv.position(wt[1:-1]) - corners[1:-1], axis=1)
    assert miss == pytest.approx(np.full(3, 0.8 * math.sqrt(2) * tb / 8), rel=1e-9)
    s = np.linspace(0.0, 10.0, 4001)  # periodic time: away from the blends, the raw path
    t = s if task.time_warp is None else task.time_warp.inverse(s)
    away = np.min(np.abs(s[:, None] - np.array([2.5, 5.0, 7.5])[None, :]), axis=1) > tb / 2
    dev = np.linalg.norm(conv.position(t[away]) - task.raw_position(t[away]), axis=1)
    assert dev.max() < 1e-9
    v_ends = np.linalg.norm(conv.velocity([0.0, task.duration]), axis=1)
    v_task = np.linalg.norm(task.raw.evaluate([1e-9, task.duration - 1e-9], 1), axis=1)
    np.testing.assert_allclose(v_ends, v_task, atol=1e-6)
    assert conv.raw is task.raw


# --------------------------------------------------------------------------- the others


@pytest.mark.slow
def test_circle_geometry():
    task = load_task("circle")
    t = np.linspace(0.0, 20.0, 2001)
    p = task.position(t)
    R = 2.65 / 2
    centre = np.array([-R, 0.0, 0.0])
    assert np.abs(np.linalg.norm(p - centre, axis=1) - R).max() < TOL["exact"]
    diam = np.linalg.norm(p[:, None, :2] - p[None, :, :2], axis=2).max()
    assert diam == pytest.approx(2.65, abs=1e-5)
    speed = np.linalg.norm(task.velocity(t), axis=1)
    assert np.abs(speed - R * 2 * np.pi / 20).max() < TOL["exact"]
    assert np.abs(p[-1]).max() < TOL["exact"] and task.periodic and task.period == 20.0


def test_line_length_profile_and_rest_ends():
    task = load_task("line")
    assert np.abs(task.position(15.0)[0] - [10.0, 0.0, 0.0]).max() < TOL["exact"]
    ends = np.array([0.0, 15.0])
    for d in (1, 2, 3):
        assert np.abs(task.evaluate(ends, d)).max() < TOL["exact"]
    vc = 10.0 / (15.0 - 3.0)  # cruise speed, ramps t_a = 0.2 * 15 s
    mid = np.linspace(3.0, 12.0, 50)
    assert np.abs(task.velocity(mid)[:, 0] - vc).max() < TOL["exact"]
    # the smooth ramps keep the raw trapezoid's timing: same position at the ramp ends
    knots = np.array([0.0, 3.0, 12.0, 15.0])
    assert np.abs(task.position(knots) - task.raw_position(knots)).max() < TOL["exact"]
    # peak acceleration of the quintic-smoothstep ramp: 15/8 v_c / t_a
    t = np.linspace(0, 15, 30001)
    assert np.abs(task.acceleration(t)).max() == pytest.approx(15 / 8 * vc / 3.0, rel=1e-6)
    # outside [0, T] the task holds its end
    assert np.abs(task.position(20.0)[0] - [10, 0, 0]).max() < TOL["exact"]
    assert np.abs(task.velocity([-1.0, 20.0])).max() == 0.0
    diag = load_task("line", direction=[0, 3, 4], length=5.0)
    assert np.abs(diag.position(15.0)[0] - [0, 3, 4]).max() < TOL["exact"]


def test_odin_depth_sway_surge_profile():
    task = load_task("odin-depth-sway-surge")
    pts = task.position([120.0, 240.0, 360.0, 400.0])
    assert np.abs(pts - [[0, 0, 2], [0, 2, 2], [2, 2, 2], [2, 2, 2]]).max() < TOL["exact"]
    stops = np.array([0.0, 120.0, 240.0, 360.0, 380.0, 400.0])
    assert np.abs(task.velocity(stops)).max() < TOL["exact"]
    t = np.linspace(0, 120, 1201)
    assert np.abs(task.position(t)[:, :2]).max() == 0.0  # first move is depth only
    assert np.abs(task.velocity(np.linspace(24, 96, 10))[:, 2] - 2.0 / 96.0).max() < TOL["exact"]
    assert np.all(np.diff(task.position(t)[:, 2]) >= 0.0)  # down (+z in NED), monotone


# ---------------------------------------------------------------------------------- ramp


@pytest.mark.parametrize("name", ["square", "circle"])
def test_ramp_starts_and_stops_at_rest_on_the_same_path(name):
    base = load_task(name)
    task = load_task(name, ramp=True)
    Tr = base.period / 4
    assert task.duration == pytest.approx(base.duration + Tr)
    assert not task.periodic and task.time_warp.ramp_time == pytest.approx(Tr)
    ends = np.array([0.0, task.duration])
    for d in (1, 2, 3):
        assert np.abs(task.evaluate(ends, d)).max() < TOL["exact"]
    assert np.abs(task.position(ends)).max() < 1e-9  # closed path, back at the start
    t = task.time_grid(0.01)
    s, s1, _, _ = task.time_warp.derivatives(t)
    assert np.abs(task.position(t) - base.position(s)).max() < TOL["exact"]
    assert np.all(np.diff(s) >= 0.0) and s1.max() == pytest.approx(1.0)
    # the warp's inverse maps the corners onto the ramped clock
    if name == "square":
        wt, _ = task.waypoints
        corners = task.position(wt) - base.position(base.waypoints[0])
        assert np.abs(corners).max() < TOL["exact"]


def test_ramp_validation():
    with pytest.raises(InvalidRequestError) as e:
        load_task("square", ramp=11.0)
    assert e.value.field == "task.params.ramp"
    with pytest.raises(InvalidRequestError) as e:
        load_task("square", ramp=-1.0)
    assert e.value.field == "task.params.ramp"
    assert load_task("square", ramp=0.0).periodic


# ------------------------------------------------------------------------ user tasks


def test_waypoint_blends_near_waypoints_c1_bounded():
    t = np.array([0.0, 2.0, 5.0, 6.0])
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 2, 0], [0, 2, 1.0]])
    tb = 0.4
    task = load_task({"waypoints": {"t": t.tolist(), "p": p.tolist(), "blend_time": tb}})
    path = task.reference
    assert isinstance(path, PiecewisePolynomial) and path.degree == 2
    # ends exact and at rest
    assert np.abs(task.position([0.0, 6.0]) - p[[0, -1]]).max() < TOL["exact"]
    assert np.abs(task.velocity([0.0, 6.0])).max() < TOL["exact"]
    # segment velocities (Craig): first and last shortened by half a blend
    v = np.array(
        [(p[1] - p[0]) / (2.0 - tb / 2), (p[2] - p[1]) / 3.0, (p[3] - p[2]) / (1 - tb / 2)]
    )
    # interior waypoints missed by |dv| tb / 8 exactly
    for k in (1, 2):
        miss = np.linalg.norm(task.position(t[k])[0] - p[k])
        assert miss == pytest.approx(np.linalg.norm(v[k] - v[k - 1]) * tb / 8, rel=1e-12)
    # C1 at every joint, the acceleration jumps (parabolic blends)
    left, right = joint_limits(path)
    for d in (0, 1):
        assert np.abs(left[d] - right[d]).max() < 1e-12
    assert np.abs(left[2] - right[2]).max() > 0.1
    # accelerations: piecewise constant, bounded by the blend accelerations
    tt = np.linspace(0, 6, 6001)
    a_max = max(
        np.linalg.norm(v[0]) / tb,
        np.linalg.norm(v[1] - v[0]) / tb,
        np.linalg.norm(v[2] - v[1]) / tb,
        np.linalg.norm(v[2]) / tb,
    )
    assert np.linalg.norm(task.acceleration(tt), axis=1).max() <= a_max * (1 + 1e-12)
    assert np.abs(task.jerk(tt)).max() == 0.0


def test_waypoints_are_offsets_and_default_blend():
    spec = {"waypoints": {"t": [0, 1, 3], "p": [[5, 5, 5], [6, 5, 5], [6, 7, 5]]}}
    task = load_task(spec)
    assert np.abs(task.position(0.0)).max() == 0.0
    assert np.abs(task.position(3.0)[0] - [1, 2, 0]).max() < TOL["exact"]
    assert task.params["blend_time"] == pytest.approx(0.25)
    assert task.dt == pytest.approx(0.03)
    direct = parabolic_blend_path([0, 1, 3], [[0, 0, 0], [1, 0, 0], [1, 2, 0]])
    tt = np.linspace(0, 3, 31)
    assert np.abs(direct.position(tt) - task.position(tt)).max() < TOL["exact"]


@pytest.mark.parametrize("boundary", ["natural", "rest"])
def test_spline_interpolates_samples_and_is_c2(boundary):
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.1, 0.5, 12))
    t -= t[0]
    p = rng.normal(size=(12, 3))
    p -= p[0]
    task = load_task({"samples": {"t": t.tolist(), "p": p.tolist(), "boundary": boundary}})
    assert np.abs(task.position(t) - p).max() < TOL["exact"]
    left, right = joint_limits(task.reference)
    for d in (0, 1, 2):
        assert np.abs(left[d] - right[d]).max() < 1e-9 * max(1.0, np.abs(right[d]).max())
    assert np.abs(left[3] - right[3]).max() > 1e-3  # the jerk jumps: C2, not C3
    ends = np.array([0.0, t[-1]])
    if boundary == "natural":
        # acceleration just inside the ends is ~0 (M_0 = M_n = 0)
        assert np.abs(task.reference.evaluate(ends, 2)).max() < 1e-10
    else:
        assert np.abs(task.reference.evaluate(ends, 1)).max() < 1e-10


def test_rest_spline_reproduces_a_cubic():
    t = np.linspace(0.0, 2.0, 9)
    c = 3 * (t / 2) ** 2 - 2 * (t / 2) ** 3  # zero slope at both ends
    p = np.column_stack([c, -c, 2 * c])
    path = cubic_spline_path(t, p, boundary="rest")
    tt = np.linspace(0, 2, 101)
    ct = 3 * (tt / 2) ** 2 - 2 * (tt / 2) ** 3
    assert np.abs(path.position(tt) - np.column_stack([ct, -ct, 2 * ct])).max() < 1e-12


# ----------------------------------------------------------------------------- errors

GOOD_T = [0.0, 1.0, 2.0, 3.0]
GOOD_P = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]


@pytest.mark.parametrize(
    "spec,error,field",
    [
        ("no-such-task", UnknownNameError, "task.name"),
        ({"name": "triangle"}, UnknownNameError, "task.name"),
        ({"name": "square", "params": {"size": 2}}, InvalidRequestError, "task.params.size"),
        ({"name": "square", "colour": "red"}, InvalidRequestError, "task.colour"),
        (
            {"name": "square", "params": {"harmonics": 0}},
            InvalidRequestError,
            "task.params.harmonics",
        ),
        (
            {"name": "square", "params": {"harmonics": 2.5}},
            InvalidRequestError,
            "task.params.harmonics",
        ),
        ({"name": "square", "params": {"k": -1}}, InvalidRequestError, "task.params.k"),
        (
            {"name": "circle", "params": {"diameter": float("nan")}},
            InvalidRequestError,
            "task.params.diameter",
        ),
        (
            {"name": "line", "params": {"direction": [0, 0, 0]}},
            InvalidRequestError,
            "task.params.direction",
        ),
        (
            {"name": "line", "params": {"direction": [1, 0]}},
            InvalidRequestError,
            "task.params.direction",
        ),
        (
            {"name": "line", "params": {"accel_fraction": 0.6}},
            InvalidRequestError,
            "task.params.accel_fraction",
        ),
        (
            {"name": "odin-depth-sway-surge", "params": {"hover_time": -1}},
            InvalidRequestError,
            "task.params.hover_time",
        ),
        (
            {"waypoints": {"t": [0, 1, 1, 2], "p": GOOD_P}},
            InvalidRequestError,
            "task.waypoints.t[2]",
        ),
        (
            {"waypoints": {"t": [0, 1, 3, 2], "p": GOOD_P}},
            InvalidRequestError,
            "task.waypoints.t[3]",
        ),
        (
            {"waypoints": {"t": [0, 1, float("nan"), 3], "p": GOOD_P}},
            InvalidRequestError,
            "task.waypoints.t[2]",
        ),
        (
            {"waypoints": {"t": [1, 2, 3, 4], "p": GOOD_P}},
            InvalidRequestError,
            "task.waypoints.t[0]",
        ),
        ({"waypoints": {"t": [0.0], "p": [[0, 0, 0]]}}, InvalidRequestError, "task.waypoints.t"),
        ({"waypoints": {"t": GOOD_T, "p": GOOD_P[:3]}}, InvalidRequestError, "task.waypoints.p"),
        (
            {"waypoints": {"t": GOOD_T, "p": [[0, 0], [1, 0], [1, 1], [0, 1]]}},
            InvalidRequestError,
            "task.waypoints.p",
        ),
        (
            {
                "waypoints": {
                    "t": GOOD_T,
                    "p": [[0, 0, 0], [1, 0, 0], [1, float("inf"), 0], [0, 1, 0]],
                }
            },
            InvalidRequestError,
            "task.waypoints.p[2]",
        ),
        (
            {"waypoints": {"t": GOOD_T, "p": [[0, 0, 0], [1, 0, "x"], [1, 1, 0], [0, 1, 0]]}},
            InvalidRequestError,
            "task.waypoints.p[1]",
        ),
        (
            {"waypoints": {"t": GOOD_T, "p": GOOD_P, "blend_time": -0.1}},
            InvalidRequestError,
            "task.waypoints.blend_time",
        ),
        (
            {"waypoints": {"t": GOOD_T, "p": GOOD_P, "blend_time": 0.0}},
            InvalidRequestError,
            "task.waypoints.blend_time",
        ),
        (
            {"waypoints": {"t": GOOD_T, "p": GOOD_P, "blend_time": 0.9}},
            InvalidRequestError,
            "task.waypoints.blend_time",
        ),
        (
            {"waypoints": {"t": GOOD_T, "p": GOOD_P, "speed": 1}},
            InvalidRequestError,
            "task.waypoints.speed",
        ),
        ({"waypoints": {"p": GOOD_P}}, InvalidRequestError, "task.waypoints.t"),
        ({"samples": {"t": [0, 2, 1, 3], "p": GOOD_P}}, InvalidRequestError, "task.samples.t[2]"),
        (
            {"samples": {"t": GOOD_T, "p": GOOD_P, "boundary": "periodic"}},
            InvalidRequestError,
            "task.samples.boundary",
        ),
        ({"samples": {"t": GOOD_T, "p": GOOD_P, "dt": 0}}, InvalidRequestError, "task.samples.dt"),
        ({"samples": {"t": GOOD_T, "p": GOOD_P}, "waypoints": {}}, InvalidRequestError, "task"),
        ({}, InvalidRequestError, "task"),
        (42, InvalidRequestError, "task"),
    ],
)
def test_bad_specs_raise_with_field(spec, error, field):
    with pytest.raises(error) as e:
        load_task(spec)
    assert e.value.field == field
    assert e.value.message  # names the field and the allowed range
    if error is UnknownNameError:
        assert "square" in e.value.message  # lists the valid names


def test_params_only_for_named_tasks_and_bad_times():
    with pytest.raises(InvalidRequestError) as e:
        load_task({"waypoints": {"t": GOOD_T, "p": GOOD_P}}, k=2)
    assert e.value.field == "task.params"
    task = load_task("line")
    with pytest.raises(InvalidRequestError) as e:
        task.position([[0.0, 1.0]])
    assert e.value.field == "t"
    with pytest.raises(InvalidRequestError) as e:
        task.position([0.0, np.inf])
    assert e.value.field == "t[1]"
    with pytest.raises(InvalidRequestError) as e:
        task.evaluate(0.0, 4)
    assert e.value.field == "derivative"


def test_acceleration_bandwidth_is_where_the_energy_share_is_reached():
    """Two harmonics of a 10 s period, 1 Hz and 4 Hz, whose accelerations carry 99.75 % and
    0.25 % of the energy: the 99 % bandwidth is the first (to the spectrum's resolution,
    0.1 Hz, widened by the Hann window), the 99.9 % one the second."""
    from planner.tasks import FourierSeries
    from planner.tasks.spectrum import acceleration_bandwidth

    P = 10.0
    w1, w4 = 2 * math.pi * 1.0, 2 * math.pi * 4.0
    b = np.zeros((40, 3))
    b[9, 0] = 1.0 / w1**2  # harmonic 10: 1 Hz, acceleration amplitude 1
    b[39, 1] = 0.05 / w4**2  # harmonic 40: 4 Hz, acceleration amplitude 0.05 (0.25 %)
    curve = FourierSeries(P, np.zeros(3), np.zeros((40, 3)), b)
    assert abs(acceleration_bandwidth(curve, 0.0, P) - 1.0) <= 0.2
    assert abs(acceleration_bandwidth(curve, 0.0, P, share=0.999) - 4.0) <= 0.2


def test_the_default_sampling_reaches_40_hz_and_agrees_with_8192_points():
    """The default sample count is the power of two that reaches 40 Hz over the span (1024
    for a 12.5 s task, at most 8192), and gives the same bandwidth as 8192 points for the
    named tasks and their re-plan windows; content just inside the reach (a 35 Hz
    harmonic as strong as a 1 Hz one) is seen."""
    from planner.tasks import FourierSeries, load_task
    from planner.tasks.spectrum import REACH_HZ, _samples, acceleration_bandwidth

    assert _samples(12.5) == 1024 and _samples(25.0) == 2048 and _samples(400.0) == 8192
    assert _samples(12.5) / (2 * 12.5) >= REACH_HZ
    for task in (load_task("square", ramp=True), load_task("circle", ramp=True)):
        T = task.duration
        for t0 in (0.0, 4.0, 8.0):
            ours = acceleration_bandwidth(task, t0, T)
            assert ours == pytest.approx(acceleration_bandwidth(task, t0, T, samples=8192))
    P = 10.0
    b = np.zeros((350, 3))
    b[9, 0] = 1.0 / (2 * math.pi) ** 2  # 1 Hz, acceleration amplitude 1
    b[349, 1] = 1.0 / (2 * math.pi * 35.0) ** 2  # 35 Hz, the same amplitude
    curve = FourierSeries(P, np.zeros(3), np.zeros((350, 3)), b)
    assert acceleration_bandwidth(curve, 0.0, P) == pytest.approx(35.0, abs=0.3)


def test_the_square_needs_five_nodes_per_period_of_its_3_hz_content():
    """The paper's square is a Fourier series to 3 Hz (30 harmonics of 10 s) whose
    acceleration is spread over all of them: the default N = 100 over the ramped 12.5 s
    puts 2.7 nodes in a period (under-resolved), 185 intervals resolve it; the circle
    (one harmonic of 20 s) is resolved by any grid in use."""
    from planner.tasks.spectrum import describe_grid, grid_resolution

    square = load_task("square", ramp=True)
    g = grid_resolution(square, np.linspace(0.0, square.duration, 101))
    assert 2.5 <= g.bandwidth <= 3.05 and not g.resolved
    assert g.nodes_per_period == pytest.approx(1.0 / (g.bandwidth * 0.125))
    assert g.intervals_to_resolve == math.ceil(5 * g.bandwidth * 12.5)
    assert "UNDER-RESOLVED" in describe_grid(g.as_dict())
    assert grid_resolution(square, np.linspace(0.0, square.duration, 201)).resolved
    circle = load_task("circle")
    c = grid_resolution(circle, np.linspace(0.0, circle.duration, 51))
    assert c.resolved and c.bandwidth <= 0.15
    assert json.loads(json.dumps(c.as_dict()))["resolved"] is True

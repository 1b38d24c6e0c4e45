"""Plans a pilot would execute (issue 12): no arm through the hull, clear of the seabed and
obstacles, a thrust reserve, a heading band, an honest status for every method.

The NLP's clearance rows use conservative distances; the checks here use an independent
numpy model of the same bodies (points sampled on the link axes against the hull
ellipsoid's implicit equation, the seabed plane, the sphere), not the planner's own.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import planner
from models.errors import InfeasibleProblemError, SolverError

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

SQUARE = {"name": "square", "params": {"ramp": True}}
FAULTS = [("T1", 6.0), ("T5", 6.0)]
TOL = {
    "clear": 1e-3,  # [m] the NLP's clearances hold to IPOPT's tolerance at the nodes
    "ee": 1e-3 + 1e-6,  # [m] the default end-effector ball radius + solver tolerance
    "reserve": 1e-6,  # peak |F| / limit may reach 1 - reserve (+ this)
}


def _link_points(robot, dyn, q: np.ndarray, n: int = 41) -> list[np.ndarray]:
    """(K, n, 3) NED points along each link axis (from models.Dynamics' kinematics)."""
    pts = dyn.link_positions(q)  # (K, n_joints + 2, 3): vehicle, joints..., end-effector
    s = np.linspace(0.0, 1.0, n)[None, :, None]
    return [
        pts[:, 1 + i][:, None] + s * (pts[:, 2 + i] - pts[:, 1 + i])[:, None]
        for i in range(robot.n_joints)
    ]


def _inside_hull(robot, q: np.ndarray, pts: np.ndarray, margin: float) -> np.ndarray:
    """True where a point lies inside the hull ellipsoid inflated by ``margin`` (uniformly
    scaled: a conservative test of the distance being below ``margin``)."""
    a = np.asarray(robot.vehicle.semi_axes)
    out = np.zeros(pts.shape[:2], bool)
    for k in range(q.shape[0]):
        phi, th, psi = q[k, 3:6]
        cz, sz, cy, sy, cx, sx = (
            math.cos(psi),
            math.sin(psi),
            math.cos(th),
            math.sin(th),
            math.cos(phi),
            math.sin(phi),
        )
        R = np.array(
            [
                [cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx],
                [sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx],
                [-sy, cy * sx, cy * cx],
            ]
        )
        x = (pts[k] - q[k, :3]) @ R  # body frame
        scale = 1.0 + margin / a.min()
        out[k] = np.sum((x / (a * scale)) ** 2, axis=1) < 1.0
    return out


@pytest.fixture(scope="module")
def square_plan(paper_robot, paper_dyn):
    ee0 = paper_dyn.ee_position(paper_robot.home_q)
    task = planner.load_task(SQUARE)
    ee_z = ee0[2] + task.position(np.linspace(0, task.duration, 501))[:, 2]
    seabed = float(np.max(ee_z)) + 0.3  # 0.3 m below the lowest end-effector point
    env = {"seabed": {"depth": seabed}, "clearance": 0.05}
    plan = planner.plan(
        paper_robot, SQUARE, "udmp-nlp", faults=FAULTS, environment=env, dynamics=paper_dyn
    )
    return plan, seabed


def _assert_clear(robot, dyn, plan, seabed: float) -> None:
    """Every link outside the hull (independent ellipsoid test) and above the seabed."""
    assert plan.stats["status"] == "ok" and plan.stats["feasible"], plan.stats["violations"]
    q = plan.q
    for i, pts in enumerate(_link_points(robot, dyn, q)):
        if i == 0:  # the part next to the mount, on the hull, is not checked
            pts = pts[:, pts.shape[1] // 2 :]
        inside = _inside_hull(robot, q, pts, margin=0.0)
        assert not inside.any(), f"link {i + 1} inside the hull at t = {plan.t[inside.any(1)]}"
        radius = robot.joints[i].link.radius
        assert np.max(pts[..., 2]) + radius <= seabed - 0.05 + TOL["clear"]
    # hull bottom: centre z + the ellipsoid's support along NED z (level within 30 deg)
    assert np.max(q[:, 2]) + 0.5 <= seabed - 0.05 + TOL["clear"] + 0.05


def test_nlp_square_keeps_links_off_the_hull_and_the_seabed(paper_robot, paper_dyn, square_plan):
    plan, seabed = square_plan
    _assert_clear(paper_robot, paper_dyn, plan, seabed)


def _helix() -> dict:
    """Two turns of radius 1 m while sinking 1.5 m in 15 s, starting and ending at rest
    (smoothstep timing): a task nobody tuned the planner for. Without the clearance rows,
    reserve and heading band the NLP plans it (T1 at 5 s, T6 at 8 s) with link 1 0.64 m
    into the hull and the vehicle yawing 1.42 rad."""
    t = np.linspace(0.0, 15.0, 151)
    u = t / 15.0
    theta = 4.0 * math.pi * u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
    p = np.stack([np.sin(theta), 1.0 - np.cos(theta), 1.5 * u], axis=1)
    return {"samples": {"t": t.tolist(), "p": p.tolist(), "boundary": "rest", "dt": 0.1}}


def test_nlp_helix_with_faults_keeps_links_off_the_hull_and_the_seabed(paper_robot, paper_dyn):
    task = planner.load_task(_helix())
    ee0 = paper_dyn.ee_position(paper_robot.home_q)
    seabed = float(ee0[2] + task.position(np.linspace(0, task.duration, 501))[:, 2].max()) + 0.3
    env = {"seabed": {"depth": seabed}, "clearance": 0.05}
    plan = planner.plan(
        paper_robot,
        _helix(),
        "udmp-nlp",
        faults=[("T3", 5.0)],
        environment=env,
        dynamics=paper_dyn,
    )
    _assert_clear(paper_robot, paper_dyn, plan, seabed)
    assert np.abs(plan.F[plan.t[:-1] >= 5.0][:, 2]).max() <= 1e-6  # T3 gives nothing


def test_nlp_plan_keeps_the_reserve_the_heading_band_and_the_ball(paper_robot, square_plan):
    plan, _ = square_plan
    lim = np.abs(paper_robot.actuator_limits).max(axis=1)
    assert np.max(np.abs(plan.F) / lim) <= 0.9 + TOL["reserve"]
    assert np.max(np.abs(plan.q[:, 5] - plan.q[0, 5])) <= math.radians(45) + 1e-6
    err = np.linalg.norm(plan.ee - plan.ee_ref, axis=1)
    assert np.max(err) <= TOL["ee"]  # Euclidean, not per axis
    for f, t_f in FAULTS:
        j = paper_robot.actuator_names.index(f)
        assert np.all(plan.F[plan.t[1:] > t_f, j] == 0.0)


def test_nlp_goes_round_a_sphere_on_the_straight_path(paper_robot, paper_dyn):
    line = {"name": "line", "params": {"length": 3.0, "duration": 12.0}}
    straight = planner.plan(paper_robot, line, "udmp-nlp", dynamics=paper_dyn)
    # on the straight plan's own path, where its hull is at t = 7.2 s (clear at the start)
    centre, radius = np.array([1.51, 0.0, 5.28]), 0.15
    assert np.min(np.linalg.norm(straight.q[:, :3] - centre, axis=1)) < 0.05  # in its way
    env = {"obstacles": [{"sphere": {"center": centre.tolist(), "radius": radius}}]}
    around = planner.plan(paper_robot, line, "udmp-nlp", environment=env, dynamics=paper_dyn)
    assert around.stats["feasible"], around.stats["violations"]
    assert np.max(np.linalg.norm(around.q[:, :3] - straight.q[:, :3], axis=1)) > 0.3
    # independent check: the hull (uniformly inflated ellipsoid) and every link axis clear
    centres = np.repeat(centre[None, None, :], around.q.shape[0], axis=0)
    assert not _inside_hull(paper_robot, around.q, centres, margin=radius).any()
    for i, pts in enumerate(_link_points(paper_robot, paper_dyn, around.q)):
        reach = radius + paper_robot.joints[i].link.radius + 0.05
        assert np.min(np.linalg.norm(pts - centre, axis=2)) >= reach - TOL["clear"]
    err = np.linalg.norm(around.ee - around.ee_ref, axis=1)
    assert np.max(err) <= TOL["ee"]  # the end-effector still follows the line


def test_closed_forms_say_what_they_produced(paper_robot, paper_dyn):
    with pytest.raises(SolverError, match=r"diverged at t ="):
        planner.plan(paper_robot, {"name": "square", "params": {"period": 2.0}}, "udmp-closed-form")
    for method in ("pseudoinverse", "udmp-closed-form"):
        with pytest.raises(InfeasibleProblemError) as e:
            planner.plan(paper_robot, "square", method, faults=[("T1", 0), ("T2", 0), ("T4", 0)])
        assert e.value.field == "faults" and "direction" in e.value.message
    plan = planner.plan(
        paper_robot, "square", "udmp-closed-form", faults=FAULTS, dynamics=paper_dyn
    )
    assert plan.stats["status"] == "violations" and not plan.stats["feasible"]
    kinds = {v["kind"] for v in plan.stats["violations"]}
    assert "thrust" in kinds
    over = [v for v in plan.stats["violations"] if v["kind"] == "thrust"]
    worst = max(over, key=lambda v: v["peak_ratio"])
    assert worst["peak_ratio"] == pytest.approx(plan.metrics["thrust_peak_ratio_max"])


def test_a_collision_of_a_closed_form_plan_is_reported(paper_robot, paper_dyn):
    # a sphere on the middle of the end-effector's first side: link 3 drives through it
    ee0 = paper_dyn.ee_position(paper_robot.home_q)
    centre = (ee0 + np.array([1.0, 0.0, 0.0])).tolist()
    env = {"obstacles": [{"sphere": {"center": centre, "radius": 0.2}}]}
    plan = planner.plan(paper_robot, "square", "pseudoinverse", environment=env, dynamics=paper_dyn)
    hits = [v for v in plan.stats["violations"] if v["kind"] == "collision"]
    assert hits and any("sphere 0" in v["pair"] for v in hits)
    assert all(v["clearance"] < 0 and v["required"] == 0.05 for v in hits)
    assert plan.environment["obstacles"][0]["sphere"]["radius"] == 0.2


def test_cli_plan_takes_an_environment_and_prints_what_the_plan_hits(
    paper_robot, paper_dyn, tmp_path, capsys
):
    from planner.cli import main

    ee0 = paper_dyn.ee_position(paper_robot.home_q)
    centre = (ee0 + np.array([1.0, 0.0, 0.0])).tolist()
    env_file = tmp_path / "env.json"
    env_file.write_text(
        json.dumps({"obstacles": [{"sphere": {"center": centre, "radius": 0.2}}]}),
        encoding="utf-8",
    )
    out = tmp_path / "p.npz"
    args = ["plan", "--method", "pseudoinverse", "--environment", str(env_file)]
    assert main([*args, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "violations" in text and "VIOLATION" in text and "sphere 0" in text
    assert planner.Plan.load(out).environment["obstacles"][0]["sphere"]["radius"] == 0.2
    # bad input names the option and the field
    assert main(["plan", "--method", "pseudoinverse", "--environment", "[1, 2]"]) == 2
    assert "--environment" in capsys.readouterr().err
    bad = '{"obstacles": [{"sphere": {"center": [0, 0, 0], "radius": -1}}]}'
    assert main(["plan", "--method", "pseudoinverse", "--environment", bad]) == 2
    assert "environment.obstacles[0].sphere.radius" in capsys.readouterr().err


def test_usage_ratio_counts_a_push_against_a_zero_limit_as_infinitely_over(paper_robot):
    from planner.requests.environment import Environment
    from planner.violations import plan_violations, usage_ratio

    limits = np.array([[-10.0, 0.0], [0.0, 20.0], [-5.0, 5.0]])
    F = np.array([[1.0, -2.0, -2.5], [0.0, 0.0, np.nan], [-5.0, 10.0, 5.0]])
    ratio = usage_ratio(F, limits)
    assert np.isinf(ratio[0, 0]) and np.isinf(ratio[0, 1])  # the side without authority
    assert ratio[0, 2] == pytest.approx(0.5) and np.isinf(ratio[1, 2])  # NaN never within
    np.testing.assert_allclose(ratio[2], [0.5, 0.5, 1.0])
    np.testing.assert_allclose(ratio[1, :2], 0.0)

    # a robot whose first actuator can only pull: a plan pushing it is over its limit
    lim = np.asarray(paper_robot.actuator_limits, dtype=float).copy()
    lim[0, 1] = 0.0
    one_sided = paper_robot.with_actuator_limits(lim)
    t = np.linspace(0.0, 1.0, 5)
    q = np.tile(np.asarray(paper_robot.home_q, dtype=float), (5, 1))
    F = np.zeros((4, lim.shape[0]))
    F[2, 0] = 1.0
    found, _ = plan_violations(one_sided, t, q, F, Environment())
    thrust = [v for v in found if v["kind"] == "thrust"]
    assert len(thrust) == 1 and thrust[0]["actuator"] == paper_robot.actuator_names[0]
    assert math.isinf(thrust[0]["peak_ratio"]) and thrust[0]["time"] == pytest.approx(0.5)
    assert thrust[0]["time_over"] == pytest.approx(0.25)

"""A cylinder in a request's environment, through every method and check: the NLP keeps
clear of it, the closed forms' plans and the between-node check report it, drawings show
it (the shape itself is tested in tests/models/test_cylinder_shape.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import planner
from models.environment import Environment
from planner.cli import main
from planner.drawing import Scene
from planner.plan_result import Plan
from planner.violations import CLEARANCE_TOL, clearance_report, plan_violations

RAMP = {"name": "square", "params": {"ramp": True}}
#: Where the ramped square's NLP plan (N = 100, no obstacle) goes: its hull passes 8 cm
#: into a riser at (2.5, -1.0) (at 6 s) and its forearm 7 cm into a pile at (3.0, -1.75)
#: (at 8.75 s), both 0.2 m in radius, with the default clearance of 0.05 m.
RISER = {"cylinder": {"point": [2.5, -1.0, 0.0], "radius": 0.2}}
PILE = {"cylinder": {"point": [3.0, -1.75, 7.0], "axis": [0, 0, -1], "radius": 0.2, "length": 2.0}}


def _cylinder_rows(report: list[dict]) -> list[dict]:
    return [r for r in report if "cylinder" in r["pair"]]


@pytest.mark.slow
def test_udmp_nlp_keeps_clear_of_a_riser_and_a_pile(paper_robot):
    env = Environment.parse({"obstacles": [RISER, PILE]})
    free = planner.plan(paper_robot, RAMP, method="udmp-nlp", options={"intervals": 100})
    hit = _cylinder_rows(clearance_report(paper_robot, free.t, free.q, env))
    assert {r["pair"] for r in hit if r["min_clearance"] < -0.05} >= {
        "hull / cylinder 0",
        "J3 link / cylinder 1",
    }
    plan = planner.plan(
        paper_robot, RAMP, method="udmp-nlp", options={"intervals": 100}, environment=env.as_dict()
    )
    assert plan.stats["status"] == "ok" and plan.stats["feasible"]
    rows = _cylinder_rows(clearance_report(paper_robot, plan.t, plan.q, env))
    assert rows and min(r["min_clearance"] for r in rows) >= -CLEARANCE_TOL
    assert plan.environment["obstacles"][1]["cylinder"]["length"] == 2.0


def test_a_closed_form_plan_through_a_riser_reports_it(paper_robot):
    env = {"obstacles": [RISER]}
    plan = planner.plan(paper_robot, "square", method="udmp-closed-form", environment=env)
    hits = [v for v in plan.stats["violations"] if v["kind"] == "collision"]
    assert plan.stats["status"] == "violations"
    assert any(v["pair"].endswith("/ cylinder 0") for v in hits)


def _crossing(robot, nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At home pose, 5 m deep, the vehicle moving sideways from y = -2 to 2 m in 2 s."""
    t = np.linspace(0.0, 2.0, nodes)
    q = np.tile(np.asarray(robot.home_q, dtype=float), (nodes, 1))
    q[:, 2] = 5.0
    q[:, 1] = np.linspace(-2.0, 2.0, nodes)
    q_dot = np.zeros_like(q)
    q_dot[:, 1] = 2.0
    return t, q, q_dot


def test_the_between_node_check_sees_a_thin_riser_between_clear_nodes(paper_robot):
    """Two nodes 2 m either side of a 5 cm riser: both clear, the path between them
    through it."""
    t, q, q_dot = _crossing(paper_robot, 2)
    env = Environment.parse({"obstacles": [{"cylinder": {"point": [0, 0, 0], "radius": 0.05}}]})
    F = np.zeros((1, paper_robot.n_actuators))
    found, _ = plan_violations(paper_robot, t, q, F, env)
    assert not any(v["kind"] == "collision" for v in found)
    nodes = _cylinder_rows(clearance_report(paper_robot, t, q, env))
    assert min(r["min_clearance"] for r in nodes) > 1.0
    found, metrics = plan_violations(paper_robot, t, q, F, env, q_dot=q_dot)
    hit = [v for v in found if v["kind"] == "collision"]
    assert [v["pair"] for v in hit] == ["hull / cylinder 0"] and hit[0]["between_nodes"]
    assert metrics["min_clearance_between_nodes"] < -0.5  # the hull's half-width, less


def test_show_draws_a_riser_and_its_contact(paper_robot, paper_dyn, tmp_path, capsys):
    t, q, _ = _crossing(paper_robot, 21)
    ee = paper_dyn.ee_position(q)
    zeros = np.zeros_like(q)
    F = np.zeros((20, paper_robot.n_actuators))
    plan = Plan(
        t=t,
        q=q,
        w=zeros,
        w_dot=zeros,
        F=F,
        ee=ee,
        ee_ref=ee,
        method="test",
        robot_name=paper_robot.name,
        task_name="crossing",
    )
    riser = dataclasses.replace(
        plan, environment={"obstacles": [{"cylinder": {"point": [0, 0, 0], "radius": 0.05}}]}
    )
    scene = Scene(paper_robot, riser)
    assert scene.contacts_at(1.0) == {"hull", "cylinder 0"} and scene.contacts_at(0.0) == set()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    counts = []
    for p in (plan, riser):
        ax = plt.figure().add_subplot(projection="3d")
        Scene(paper_robot, p).draw(ax, 1.0)
        counts.append(len(ax.collections))
    plt.close("all")
    assert counts[1] == counts[0] + 1  # the riser's surface
    path = tmp_path / "riser.npz"
    riser.save(path)
    out = tmp_path / "riser.png"
    assert main(["show", str(path), "--out", str(out), "--times", "0,1"]) == 0
    assert "cylinder 0" in capsys.readouterr().out and out.stat().st_size > 20_000

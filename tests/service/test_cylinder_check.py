"""A cylinder through the service: the ``check`` query reports the reference's contact
with it, and the shipped JSON Schema takes a request holding one (and refuses an obstacle
of two kinds, which the server refuses too)."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from models.errors import InvalidRequestError
from planner.requests import PlanRequest
from service.check import check_reference

SCHEMAS = Path(__file__).resolve().parents[2] / "service" / "schemas"
RISER = {"cylinder": {"point": [0.0, 0.0, 0.0], "radius": 0.05}}


def _crossing(robot, dyn, nodes: int = 41):
    """At home pose 5 m deep, the vehicle sliding sideways from y = -2 to 2 m in 4 s
    (constant speed; its inverse dynamics are what they are: the check is about contact)."""
    t = np.linspace(0.0, 4.0, nodes)
    q = np.tile(np.asarray(robot.home_q, dtype=float), (nodes, 1))
    q[:, 2] = 5.0
    q[:, 1] = np.linspace(-2.0, 2.0, nodes)
    w = np.zeros_like(q)
    w[:, 1] = 1.0  # level and heading north: body sway is NED east
    return t, q, w, np.zeros_like(q)


def test_the_check_query_reports_a_riser_the_reference_goes_through(paper_robot, paper_dyn):
    ref = _crossing(paper_robot, paper_dyn)
    clear = check_reference(paper_robot, *ref, dynamics=paper_dyn)
    assert clear["collision_free"]
    res = check_reference(paper_robot, *ref, dynamics=paper_dyn, environment={"obstacles": [RISER]})
    hits = {r["pair"]: r for r in res["collisions"] if "cylinder" in r["pair"]}
    assert not res["collision_free"] and not res["feasible"]
    assert hits["hull / cylinder 0"]["min_clearance"] < -0.5  # the hull's half-width through it
    assert hits["hull / cylinder 0"]["time"] == pytest.approx(2.0)


def _errors(kind: str, instance: dict) -> list[str]:
    schema = json.loads((SCHEMAS / f"{kind}.json").read_text(encoding="utf-8"))
    return [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(instance)]


def test_the_schema_and_the_server_take_a_cylinder_and_refuse_two_kinds_at_once():
    body = {
        "schema": "uvms-planner/plan-request/1",
        "robot": "paper-uvms",
        "task": {"name": "square"},
        "environment": {"obstacles": [RISER, {"cylinder": {**RISER["cylinder"], "length": 3.0}}]},
    }
    assert _errors("plan-request", body) == []
    assert PlanRequest.parse(body, "").environment.counts()["cylinder"] == 2
    both = {**RISER, "sphere": {"center": [0, 0, 0], "radius": 1.0}}
    bad = {**body, "environment": {"obstacles": [both]}}
    assert _errors("plan-request", bad)
    with pytest.raises(InvalidRequestError) as e:
        PlanRequest.parse(bad, "")
    assert e.value.field == "environment.obstacles[0]" and "'cylinder'" in str(e.value)

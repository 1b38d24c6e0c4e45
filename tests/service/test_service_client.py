"""Who answers a client: one replier, or the pinned service (issue 16, item 11).

Without access control any process on the router can declare a queryable on the
service's keys; a forged plan used to reach ``PlannerClient.plan`` 3 times out of 3.
"""

from __future__ import annotations

import logging

import pytest
import zenoh
from test_service import ROBOT, TASK, assert_same_plan, plain_session, running_server

import planner
from models.errors import InvalidRequestError
from service import AmbiguousReplyError, NoReplyError, PlannerClient, wire


@pytest.fixture(scope="module")
def genuine():
    with running_server(executor="thread", warm=False, prefix="auth/planner") as (srv, ep):
        yield srv, ep


@pytest.fixture()
def forger(genuine):
    """Another session on the router answering plan queries with a plan of its own."""
    _, endpoint = genuine
    fake = planner.plan(ROBOT, "line", method="pseudoinverse")
    body = wire.encode_plan_reply(fake)
    with plain_session(endpoint) as session:

        def answer(query: zenoh.Query) -> None:
            with query:
                query.reply(query.key_expr, body)

        queryable = session.declare_queryable("auth/planner/plan", answer)
        yield str(session.zid())
        queryable.undeclare()


@pytest.mark.slow
def test_replies_from_two_repliers_are_an_error_naming_both(genuine, forger):
    server, endpoint = genuine
    service_id = str(server.session.zid())
    with PlannerClient(endpoint, prefix="auth/planner", timeout=20.0) as c:
        with pytest.raises(AmbiguousReplyError) as info:
            c.plan(ROBOT, TASK, "pseudoinverse")
    assert service_id in info.value.message and forger in info.value.message


def test_a_pinned_client_believes_only_its_service(genuine, forger, paper_robot, caplog):
    server, endpoint = genuine
    want = planner.plan(paper_robot, TASK, method="pseudoinverse")
    with PlannerClient(endpoint, prefix="auth/planner", timeout=20.0) as probe:
        ids = probe.services()  # the liveliness tokens <prefix>/alive/<zid>
    assert ids == [str(server.session.zid())]  # the forger declared no token
    with PlannerClient(endpoint, prefix="auth/planner", timeout=20.0, service_id=ids[0]) as c:
        with caplog.at_level(logging.WARNING, logger="service.client"):
            got = c.plan(ROBOT, TASK, "pseudoinverse")
    assert_same_plan(got, want)
    assert forger in caplog.text  # the ignored replier is logged


def test_a_pinned_client_without_its_service_gets_no_reply(genuine):
    _, endpoint = genuine
    with PlannerClient(endpoint, prefix="auth/planner", timeout=1.0, service_id="abc123") as c:
        with pytest.raises(NoReplyError, match="service abc123"):
            c.status()


def test_service_id_must_be_a_zenoh_id(genuine):
    with pytest.raises(InvalidRequestError) as info:
        PlannerClient(genuine[1], prefix="auth/planner", service_id="not/an-id")
    assert info.value.field == "service_id"


def test_one_service_alone_is_believed_as_before(genuine):
    server, endpoint = genuine
    with PlannerClient(endpoint, prefix="auth/planner", timeout=20.0) as c:
        assert c.status()["zenoh_id"] == str(server.session.zid())

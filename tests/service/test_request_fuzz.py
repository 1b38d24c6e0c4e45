"""Structured fuzzing of plan requests (hypothesis), without Zenoh.

Schema-shaped requests with extreme values (:mod:`tests.request_strategies`, built from the
declared models) go through :meth:`service.processor.RequestProcessor.process`: no reply
may be ``internal``, and every ``ok`` reply must hold finite arrays and metrics. The NLP's
options are fuzzed at decode level (its solves are too slow for thousands of examples).

``UVMS_PLANNER_FUZZ_EXAMPLES`` sets the number of examples (default 2500, about 30 s on
the 2-core CI machine); a nightly run sets it higher and ``UVMS_PLANNER_FUZZ_RANDOM=1`` to
draw new examples (CI replays the same derandomised ones).
"""

from __future__ import annotations

import base64
import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from request_strategies import MAX_INTERVALS, model_values, plan_request

from models.errors import InvalidRequestError
from planner.requests import NLPMethodOptions, PlanRequest
from service.processor import RequestProcessor

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

EXAMPLES = int(os.environ.get("UVMS_PLANNER_FUZZ_EXAMPLES", "2500"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    derandomize=os.environ.get("UVMS_PLANNER_FUZZ_RANDOM") != "1",
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

# One processor for the whole run (its caches are what the service would have); grids over
# MAX_INTERVALS are refused up front, so that planned examples stay cheap.
PROCESSOR = RequestProcessor(
    default_planning_time=2.0, max_task_duration=60.0, max_intervals=MAX_INTERVALS
)


def non_finite(reply: dict) -> list[str]:
    """Names of the arrays and metrics of a plan reply that hold NaN or infinities."""
    bad = []
    for key, value in reply.items():
        if isinstance(value, dict) and set(value) == {"dtype", "shape", "data"}:
            arr = np.frombuffer(base64.b64decode(value["data"]), dtype="<f8")
            if not np.all(np.isfinite(arr)):
                bad.append(key)

    def walk(node: object, path: str) -> None:
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{path}.{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}[{i}]")
        elif node in ("NaN", "Infinity", "-Infinity"):
            bad.append(path)
        elif isinstance(node, float) and not math.isfinite(node):
            bad.append(path)

    walk(reply.get("metrics", {}), "metrics")
    return bad


@FUZZ
@given(plan_request())
def test_fuzzed_plan_requests_get_no_internal_and_no_non_finite_reply(request: dict) -> None:
    body = json.dumps(request).encode()
    outcome = PROCESSOR.process("plan", body)
    reply = json.loads(outcome.body)
    event(outcome.code)  # --hypothesis-show-statistics: how many were planned, refused, ...
    assert outcome.code != "internal", (request, reply)
    if outcome.ok:
        assert non_finite(reply) == [], request
    else:  # an error names a field, or the request as a whole
        assert set(reply) >= {"code", "message", "field"}


@FUZZ
@given(model_values(NLPMethodOptions, most=6), st.sampled_from(["paper-uvms", "odin"]))
def test_fuzzed_nlp_options_decode_or_are_refused_by_name(options: dict, robot: str) -> None:
    request = {"robot": robot, "task": "square", "method": "udmp-nlp", "options": options}
    try:
        decoded = PlanRequest.parse(request)
        NLPMethodOptions.parse(decoded.options)
    except InvalidRequestError as exc:
        assert exc.field and exc.field.startswith("options"), exc

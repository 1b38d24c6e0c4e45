"""The plans the service sent, kept for re-plans: :class:`PlanStore` and :class:`StoredPlan`.

A plan request with ``replan: {"from": ID, "t": ...}`` re-plans the rest of the task of
the plan the service sent in reply to the request ``ID``, warm-starting from it
(:func:`planner.replan`). The service therefore keeps the plans it sent, by request id:

* **What is kept**: each successful plan reply of a request that has an ``id``, as a
  :class:`StoredPlan` (the plan's arrays, options and re-plan record; no metrics, no
  stats beyond that, no task spec: a re-plan request names its task again), a few tens
  of kB (paper-uvms, 200 intervals: 75 kB). A newer plan under the same id replaces the
  older one; ids are chosen by the clients, so they should be unique (a uuid).
* **Bounds**: at most ``max_plans`` plans (default 64) and ``max_bytes`` bytes (default
  64 MiB, counted as the arrays' bytes plus 4 kB per plan); the least recently used
  (stored or re-planned from) goes first. A plan larger than ``max_bytes`` alone is not
  kept.
* **Where it lives**: in the server process, in front of the worker pool, never in the
  workers. With the default executor every request runs in one of several warm worker
  processes (:mod:`service.workers`) with its own memory, and a re-plan is rarely sent
  to the worker that made the plan; a store per worker would miss most of the time, and
  one shared between processes would need shared memory or a manager process. Instead
  the pool's slot thread that takes a request looks the named plan up here (a cheap
  look at the request body for ``replan.from``), sends it to the worker together with
  the request (pickled over the worker's pipe, like the request and the reply: ~0.1 ms),
  and keeps the plan the worker sends back with its reply. Thread pools do the same
  with their processor. One lock guards the store: every slot thread and the server's
  own thread use it.
* **Not held** (evicted, the service restarted, another service answered, no ``id``
  given): the re-plan is solved cold (``stats.replan.held`` is false), from the task
  placed at ``replan.origin`` when the request gives it.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.build_cache import BuildCache
from models.errors import InvalidRequestError
from planner.plan_file import ARRAYS
from planner.plan_result import Plan

__all__ = ["DEFAULT_MAX_BYTES", "DEFAULT_MAX_PLANS", "PlanStore", "StoredPlan", "replan_source"]

#: Plans kept by default.
DEFAULT_MAX_PLANS = 64
#: Bytes kept by default (64 MiB).
DEFAULT_MAX_BYTES = 64 << 20
#: Bytes counted per plan beyond its arrays (options, re-plan record, keys).
_OVERHEAD = 4096
#: Request bodies larger than this are not searched for ``replan.from`` [bytes] (a
#: re-plan request names a task; the big bodies are sample tasks, never re-plans).
_PEEK_LIMIT = 1 << 20


@dataclass(frozen=True)
class StoredPlan:
    """A plan as the store keeps it: ``plan`` (without metrics and most stats), the
    fingerprint of its task's spec (:meth:`planner.requests.TaskSpec.fingerprint`) and
    its size [bytes]."""

    plan: Plan
    task_key: str
    nbytes: int

    @property
    def robot(self) -> str:
        """The name of the robot the plan is for."""
        return self.plan.robot_name

    @classmethod
    def of(cls, plan: Plan, task_key: str) -> StoredPlan:
        """The compact form of ``plan`` (made for the task of ``task_key``)."""
        replan_info = plan.stats.get("replan")
        kept = Plan(
            t=plan.t,
            q=plan.q,
            w=plan.w,
            w_dot=plan.w_dot,
            F=plan.F,
            ee=plan.ee,
            ee_ref=plan.ee_ref,
            method=plan.method,
            robot_name=plan.robot_name,
            options=dict(plan.options),
            faults=plan.faults,
            stats={"replan": replan_info} if replan_info else {},
            task_name=plan.task_name,
            environment=dict(plan.environment),
            task_origin=plan.task_origin,
        )
        nbytes = sum(int(getattr(kept, name).nbytes) for name in ARRAYS) + _OVERHEAD
        return cls(kept, task_key, nbytes)

    def check(self, robot: str, task_key: str, key: str) -> None:
        """Raise when a re-plan request for ``robot`` and the task of ``task_key`` names
        this plan (under ``key``) although it was made for another robot or task.

        Raises
        ------
        InvalidRequestError
            ``field="replan.from"``.
        """
        if robot != self.robot or task_key != self.task_key:
            raise InvalidRequestError(
                f"replan.from: plan {key!r} was made for robot {self.robot!r} and another "
                "task; a re-plan names the same robot and task as the plan it replaces",
                field="replan.from",
            )


def replan_source(kind: str, payload: bytes) -> str | None:
    """``replan.from`` of a plan request body, or None (not a re-plan, not JSON, too
    large to be one: the worker reports malformed bodies)."""
    if kind != "plan" or len(payload) > _PEEK_LIMIT or b'"replan"' not in payload:
        return None
    try:
        body = json.loads(payload)
    except (ValueError, RecursionError):
        return None
    rp = body.get("replan") if isinstance(body, dict) else None
    key = rp.get("from") if isinstance(rp, dict) else None
    return key if isinstance(key, str) else None


class PlanStore:
    """The last plans sent, by request id, within a count and a byte budget (see the
    module notes); thread-safe.

    Parameters
    ----------
    max_plans
        Most plans kept, ``>= 0`` (0 keeps none).
    max_bytes
        Most bytes kept, ``>= 0``.
    """

    def __init__(self, max_plans: int = DEFAULT_MAX_PLANS, max_bytes: int = DEFAULT_MAX_BYTES):
        if isinstance(max_plans, bool) or not isinstance(max_plans, int) or max_plans < 0:
            raise InvalidRequestError(
                f"max_plans = {max_plans!r}: must be an integer >= 0", field="plan_store_size"
            )
        if not (isinstance(max_bytes, int | float) and np.isfinite(max_bytes) and max_bytes >= 0):
            raise InvalidRequestError(
                f"max_bytes = {max_bytes!r}: must be >= 0 bytes", field="plan_store_mb"
            )
        self.max_plans = int(max_plans)
        self.max_bytes = int(max_bytes)
        self._plans: BuildCache[StoredPlan] = BuildCache(
            self.max_plans, max_weight=self.max_bytes, weight=lambda entry: entry.nbytes
        )

    def __len__(self) -> int:
        return len(self._plans)

    @property
    def nbytes(self) -> int:
        """Bytes held (as counted, see the module notes)."""
        return int(self._plans.weight)

    def get(self, key: str) -> StoredPlan | None:
        """The plan kept under ``key`` (now the most recently used), or None."""
        return self._plans.find(key)

    def put(self, key: str, entry: StoredPlan) -> None:
        """Keep ``entry`` under ``key`` (replacing an older one), then drop the least
        recently used plans until both bounds hold."""
        self._plans.put(key, entry)

    def serve(self, kind: str, payload: bytes, run: Callable[[StoredPlan | None], Any]) -> Any:
        """``run(previous)`` for one request body, with the plan its ``replan.from``
        names (or None); keeps the plan of the outcome (``outcome.keep``, under the
        request id ``outcome.fields["id"]``) and returns the outcome without it."""
        key = replan_source(kind, payload)
        outcome = run(self.get(key) if key is not None else None)
        keep = getattr(outcome, "keep", None)
        if keep is not None:
            rid = outcome.fields.get("id")
            if isinstance(rid, str):
                self.put(rid, keep)
            outcome = outcome.without_keep()
        return outcome

"""Faults the plan was not told of: detection, re-planning, switching (``simulate(...,
replanning=ReplanPolicy(...))``).

Without a policy every fault is known in advance: the plan was made for it and the
controller's allocation drops the actuator at its fault time. With a
:class:`ReplanPolicy` the faults that the plan does not list are **unforeseen**:

* the plant loses the actuator at its fault time (as always);
* the controller learns of it ``detection_delay`` seconds later (default 0.2 s): until
  then its allocation still counts on the dead actuator, from then on it allocates
  around it (the fault-aware allocation);
* at detection, with ``replan=True``, it asks for a re-plan (:func:`planner.replan`)
  from its measured state (sensor noise included) at that instant (``start="measured"``,
  the default; ``"reference"``: from the state the flown plan demands at that instant,
  leaving the tracking error to the feedback), with every fault known by then; it
  keeps tracking the old plan until the answer arrives, ``latency`` seconds later (the
  re-plan's measured wall time by default, else a fixed latency), counted as simulated
  time, and then tracks the new plan (task time, so it continues where the task is at
  the switch; the controller's state carries over).

A re-plan that fails (an infeasible request, a solver error) is recorded and the old
plan flown on. Several faults detected at the same control step are one re-plan; a
re-plan asked while an earlier one is under way replans from the plan flown at that
moment, and an answer that arrives after a newer one is dropped. The rollout's metrics
list every re-plan (``replans``: fault, detection, request, latency, wall time, switch
time, outcome) and count them (``replan_count``).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from models.dynamics import Dynamics
from models.errors import UVMSPlannerError
from models.robot import Robot
from planner.plan_result import Plan
from planner.replan import replan
from planner.simulation.references import References, interp_columns
from planner.simulation.settings import ReplanPolicy

__all__ = ["ReplanPolicy", "Replanner"]


class Replanner:
    """One run's re-planning: built by the loop, asked at every control step.

    Parameters
    ----------
    policy
        The :class:`ReplanPolicy`.
    robot, dynamics
        The controller's robot and nominal model (the re-plans use them).
    plan
        The plan the run starts with.
    faults
        ``((index, time [s]), ...)`` of the run (loop time, from 0).
    t
        (K+1,) control instants [s] (loop time); task time is ``plan.t[0] + t``.
    refs
        The controller's references, rewritten in place at each switch.
    """

    def __init__(
        self,
        policy: ReplanPolicy,
        robot: Robot,
        dynamics: Dynamics,
        plan: Plan,
        faults: tuple[tuple[int, float], ...],
        t: np.ndarray,
        refs: References,
    ) -> None:
        self.policy = policy
        self.robot, self.dynamics = robot, dynamics
        self.plan = plan
        self.t, self.refs = t, refs
        self.t0 = float(plan.t[0])
        foreseen = {(i, tf - self.t0) for i, tf in robot.normalize_faults(plan.faults)}
        self.foreseen = tuple(f for f in faults if f in foreseen)  # loop time
        self.unforeseen = tuple(f for f in faults if f not in foreseen)
        self.known = [(i, tf + self.t0) for i, tf in self.foreseen]  # task time
        dtc = float(t[1] - t[0]) if len(t) > 1 else 1.0
        self._dtc = dtc
        self._detect: dict[int, list[tuple[int, float]]] = {}
        for i, tf in self.unforeseen:
            k = math.ceil((tf + policy.detection_delay) / dtc - 1e-9)
            if k < len(t) - 1:
                self._detect.setdefault(k, []).append((i, tf))
        self._pending: list[tuple[int, int, Plan]] = []  # (switch step, request step, plan)
        self._last_switched = -1
        self.events: list[dict[str, Any]] = []

    def controller_faults(self) -> list[tuple[int, float]]:
        """The faults as the controller knows them (loop time): the foreseen ones at
        their times, the unforeseen ones at their detection."""
        delay = self.policy.detection_delay
        return [*self.foreseen, *((i, tf + delay) for i, tf in self.unforeseen)]

    def step(self, k: int, y: np.ndarray) -> None:
        """Before the command of step ``k`` (measurement ``y = [q, w]``): detect, ask for
        a re-plan, switch to an answer that has arrived."""
        if k in self._detect:
            self._detected(k, y, self._detect.pop(k))
        for item in [p for p in self._pending if p[0] <= k]:
            self._pending.remove(item)
            self._switch(k, *item[1:])

    def _detected(self, k: int, y: np.ndarray, faults: list[tuple[int, float]]) -> None:
        t_task = self.t0 + float(self.t[k])
        self.known += [(i, t_task) for i, _ in faults]
        names = [self.robot.actuator_names[i] for i, _ in faults]
        event: dict[str, Any] = {
            "faults": names,
            "fault_time": min(self.t0 + tf for _, tf in faults),
            "detected": t_task,
            "requested": None,
            "latency": None,
            "wall_time": None,
            "switched": None,
            "status": "not re-planned",
        }
        self.events.append(event)
        if not self.policy.replan:
            return
        nd = self.robot.n_dof
        event["requested"] = t_task
        state = {"q": y[:nd], "w": y[nd:]}
        if self.policy.start == "reference":
            at = np.array([t_task])
            state = {k: interp_columns(self.plan.t, getattr(self.plan, k), at)[0] for k in "qw"}
        started = time.perf_counter()
        try:
            new = replan(
                self.plan,
                t_task,
                state,
                faults=list(self.known),
                method=self.policy.method,
                options=self.policy.options,
                time_budget=self.policy.time_budget,
                robot=self.robot,
                dynamics=self.dynamics,
            )
        except UVMSPlannerError as exc:
            event.update(wall_time=time.perf_counter() - started, status=f"failed: {exc}")
            return
        wall = time.perf_counter() - started
        latency = wall if self.policy.latency is None else float(self.policy.latency)
        stats = new.stats
        event.update(
            latency=latency,
            wall_time=wall,
            status="arriving",
            plan_status=stats.get("status"),
            warm_start=(stats.get("replan") or {}).get("warm_start"),
            iterations=stats.get("iterations"),
        )
        switch = k + math.ceil(latency / self._dtc - 1e-9)
        self._pending.append((switch, k, new))
        if switch <= k:
            self._pending.pop()
            self._switch(k, k, new)

    def _switch(self, k: int, asked: int, new: Plan) -> None:
        event = next(e for e in reversed(self.events) if e["requested"] == self.t0 + self.t[asked])
        if asked < self._last_switched:  # a newer answer is flown already
            event["status"] = "dropped (a newer re-plan arrived first)"
            return
        self._last_switched = asked
        self.plan = new
        t_task = self.t0 + self.t[k:]
        for name, source in (("q", new.q), ("w", new.w), ("w_dot", new.w_dot), ("ee", new.ee_ref)):
            getattr(self.refs, name)[k:] = interp_columns(new.t, source, t_task)
        event.update(switched=self.t0 + float(self.t[k]), status="switched")

    def metrics(self) -> dict[str, Any]:
        """``replans`` (the events) and ``replan_count`` for the rollout's metrics."""
        asked = sum(1 for e in self.events if e["requested"] is not None)
        return {"replans": [dict(e) for e in self.events], "replan_count": asked}

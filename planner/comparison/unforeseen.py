"""Methods that meet the scenario's faults unforeseen: plan blind, detect, re-plan.

Two keys of a scenario's ``[[methods]]`` table (registered in
:mod:`planner.comparison.scenarios`, used by :mod:`planner.comparison.run`)::

    [[methods]]
    method = "udmp-nlp"
    label = "udmp-nlp (re-planned)"
    faults_known = false      # plan without the scenario's faults (default true)
    replan = true             # or false, or a table of ReplanPolicy fields:
                              # {detection_delay = 0.2, latency = 0.5, start = "reference",
                              #  method = "...", options = {...}}

With ``faults_known = false`` the plan is made without the faults and the closed loop
meets them unforeseen (:class:`planner.simulation.ReplanPolicy`): the controller learns
of each fault after its detection delay and, with ``replan``, switches to a re-plan when
the answer arrives. ``replan`` without ``faults_known = false`` is an error (a plan told
of its faults has nothing to re-plan). The report lists every re-plan: the faults, when
they were detected, the re-plan's latency and wall time, and the switch
(:func:`replan_lines`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from models.errors import InvalidRequestError
from planner.simulation import ReplanPolicy

__all__ = ["METHOD_KEYS", "check_method", "planning_faults", "policy", "replan_lines"]

#: The method-table keys this module adds.
METHOD_KEYS = frozenset({"faults_known", "replan"})
_POLICY_KEYS = {"detection_delay", "latency", "start", "method", "options", "time_budget"}


def check_method(table: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The keys of :data:`METHOD_KEYS` in a method table, checked (``where``: its path).

    Raises
    ------
    InvalidRequestError
        A key of the wrong type, an unknown policy key, ``replan`` with faults known.
    """
    out: dict[str, Any] = {}
    known = table.get("faults_known", True)
    if not isinstance(known, bool):
        raise InvalidRequestError(
            f"{where}.faults_known: must be true or false", field=f"{where}.faults_known"
        )
    rp = table.get("replan", False)
    if isinstance(rp, Mapping):
        unknown = sorted(set(rp) - _POLICY_KEYS)
        if unknown:
            raise InvalidRequestError(
                f"{where}.replan.{unknown[0]}: unknown key; allowed: {sorted(_POLICY_KEYS)}",
                field=f"{where}.replan.{unknown[0]}",
            )
        ReplanPolicy(**rp)  # the policy's own checks
    elif not isinstance(rp, bool):
        raise InvalidRequestError(
            f"{where}.replan: must be true, false or a table", field=f"{where}.replan"
        )
    if known and rp is not False:
        raise InvalidRequestError(
            f"{where}.replan: needs faults_known = false (the plan knows its faults)",
            field=f"{where}.replan",
        )
    if "faults_known" in table:
        out["faults_known"] = known
    if "replan" in table:
        out["replan"] = dict(rp) if isinstance(rp, Mapping) else rp
    return out


def planning_faults(spec: Mapping[str, Any], faults: list) -> list:
    """The faults a method's plan is made for: the scenario's, or none when unforeseen."""
    return list(faults) if spec.get("faults_known", True) else []


def policy(spec: Mapping[str, Any]) -> ReplanPolicy | None:
    """The closed loop's policy for a method's unforeseen faults, or None (foreseen)."""
    if spec.get("faults_known", True):
        return None
    rp = spec.get("replan", False)
    if isinstance(rp, Mapping):
        return ReplanPolicy(**rp)
    return ReplanPolicy(replan=bool(rp))


def replan_lines(rows: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The report's lines on the re-plans of every method that met its faults
    unforeseen (empty when none did)."""
    lines = []
    for label, row in rows.items():
        events = (row.get("sim_metrics") or {}).get("replans")
        if events is None:
            continue
        for e in events:
            faults = "+".join(e["faults"])
            text = f"  {label}: {faults} at {e['fault_time']:.2f} s, detected {e['detected']:.2f} s"
            if e["requested"] is None:
                text += ", not re-planned"
            else:
                text += (
                    f", re-plan latency {_s(e['latency'])} (wall {_s(e['wall_time'])}), "
                    f"switched {_s(e['switched'], at=True)}: {e['status']}"
                )
            lines.append(text)
    return ["", "unforeseen faults (re-plans):", *lines] if lines else []


def _s(x: float | None, at: bool = False) -> str:
    if x is None:
        return "-"
    return f"at {x:.2f} s" if at else f"{x:.3f} s"

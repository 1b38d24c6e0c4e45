"""Comparison scenarios: one robot, task and fault case, the methods to run, the claims.

A *scenario* is a TOML file (the named ones ship in the package's ``scenarios`` folder;
``uvms-plan compare NAME --show-scenario`` prints one to copy and edit)::

    name = "square-unified"
    description = "..."
    robot = "paper-uvms"                 # preset name or robot file path
    thrusters = "healey"                 # healey | first-order | ideal
    noise = "paper"                      # or a table: position = [mean, std], ...
    model_error = 0.1
    seed = 0
    faults = [{actuator = "T1", time = 6.0}, {actuator = "T5", time = 6.0}]
    [task]                               # as planner.load_task's spec dict
    name = "square"
    params = {ramp = true}
    [actuator_limits]                    # optional overrides, name = [min, max]
    T1 = [-400.0, 400.0]
    environment = {current = [0.0, 0.3, 0.0]}   # optional: what every method plans in
    [simulation]                         # optional: dt, control_dt, duration; the true
    dt = 0.002                           # current, its error and disturbance (see
    current = [0.0, 0.3, 0.0]            # planner.simulate), default each plan's own
    [[methods]]
    method = "pseudoinverse"
    [[methods]]
    method = "udmp-closed-form"
    label = "udmp (case I)"
    options = {case = 1}
    [[methods]]                          # a method row may override, for itself only:
    method = "udmp-closed-form"          # faults, actuator_limits (merged over the
    label = "case 3, saturation law"     # scenario's), controller, gains
    actuator_limits = {T7 = [-150.0, 150.0]}
    controller = "saturation"            # computed-torque (default) | saturation
    environment = {}                     # optional: this method's own (here still water)
    [[claims]]                           # the paper's qualitative claims, checked in the run
    text = "UDMP uses less electrical energy than the pseudoinverse"
    metric = "energy"                    # a rollout metric, or "plan.<metric>"
    method = "udmp-closed-form"          # a method label
    less_than = "pseudoinverse"          # another label ... or: at_most = <number>
    why = "..."                          # optional: what we measured, for the report
    [[claims]]                           # two plans' arrays: metric "plan.F" (or q, w,
    text = "the weights change the allocation"  # w_dot; a flight's: F_cmd, F_delivered,
    metric = "plan.F"                    # q, w), holds when the largest difference
    method = "case3"                     # max |a - b| is at least at_least (or at most
                                         # at_most)
    differs_from = "case3-no-weights"
    at_least = 1.0

``start_state = {q = [...], w = [...]}`` (optional) starts every plan and flight there
(default: the robot's home pose at rest). Unknown keys are errors (the message lists the
allowed ones). Besides the files, the scenarios of
:mod:`planner.comparison.current_scenarios` (TOML text in a module) are named.
"""

from __future__ import annotations

import importlib.resources
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import tomllib

from models.errors import InvalidRequestError, UnknownNameError
from models.robot import Robot
from models.robot_file import load_robot
from planner.comparison.current_scenarios import SCENARIOS as _MODULE_SCENARIOS
from planner.comparison.unforeseen import METHOD_KEYS, check_method

__all__ = ["Scenario", "list_scenarios", "load_scenario", "method_spec", "scenario_text"]

_SCENARIO_KEYS = {
    "name",
    "description",
    "robot",
    "task",
    "faults",
    "actuator_limits",
    "noise",
    "model_error",
    "seed",
    "thrusters",
    "simulation",
    "methods",
    "claims",
    "reference",
    "start_state",
    "environment",
}
_SIM_KEYS = {"dt", "control_dt", "duration", "allocation_backend", "gains", "controller"}
_SIM_KEYS |= {"current", "current_error", "current_disturbance"}
#: Plan and flight arrays a ``differs_from`` claim may compare.
_PLAN_ARRAYS = {"plan.F", "plan.q", "plan.w", "plan.w_dot", "F_cmd", "F_delivered", "q", "w"}
_METHOD_KEYS = {
    "method",
    "label",
    "options",
    "faults",
    "actuator_limits",
    "controller",
    "gains",
    "environment",
} | METHOD_KEYS
_CLAIM_KEYS = {
    "text",
    "metric",
    "method",
    "less_than",
    "at_most",
    "at_least",
    "differs_from",
    "why",
    "factor",
}


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file (see the module docstring for the format)."""

    name: str
    description: str
    robot: str
    task: Any
    methods: tuple[dict, ...]
    faults: tuple = ()
    actuator_limits: dict | None = None
    noise: Any = None
    model_error: float = 0.0
    seed: int = 0
    thrusters: str = "healey"
    simulation: dict = field(default_factory=dict)
    claims: tuple[dict, ...] = ()
    reference: str = ""
    source: str = ""
    start_state: dict | None = None
    environment: dict | None = None

    def load_robot(self) -> Robot:
        """The robot with the scenario's actuator-limit overrides."""
        robot = load_robot(self.robot)
        if self.actuator_limits:
            robot = robot.with_actuator_limits(self.actuator_limits)
        return robot


def _scenario_dir() -> Path:
    """The named scenarios' folder inside the installed package."""
    return Path(str(importlib.resources.files("planner") / "scenarios"))


def list_scenarios() -> dict[str, str]:
    """Named scenarios -> one-line description."""
    out = {}
    for p in sorted(_scenario_dir().glob("*.toml")):
        with open(p, "rb") as fh:
            lines = tomllib.load(fh).get("description", "").strip().splitlines()
        out[p.stem] = lines[0] if lines else ""
    for name, text in _MODULE_SCENARIOS.items():
        out[name] = tomllib.loads(text).get("description", "").strip().splitlines()[0]
    return dict(sorted(out.items()))


def scenario_text(scn: Scenario) -> str:
    """The TOML text a scenario was read from (to copy and edit)."""
    name = scn.source.partition(":")[2] if scn.source.startswith("module:") else None
    return _MODULE_SCENARIOS[name] if name in _MODULE_SCENARIOS else Path(scn.source).read_text()


def _check_keys(d: Mapping, allowed: set, where: str) -> None:
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise InvalidRequestError(
            f"{where}.{unknown[0]}: unknown key; allowed: {sorted(allowed)}",
            field=f"{where}.{unknown[0]}",
        )


def load_scenario(name_or_path: str | os.PathLike | Mapping) -> Scenario:
    """A scenario by name (see :func:`list_scenarios`), from a TOML path, or from a dict.

    Raises
    ------
    UnknownNameError
        Unknown name (the message lists the named scenarios).
    InvalidRequestError
        Unknown keys, missing ``robot``/``task``/``methods``, bad values.
    """
    if isinstance(name_or_path, Mapping):
        data, source = dict(name_or_path), "<dict>"
    else:
        data, source = _read(os.fspath(name_or_path))
    _check_keys(data, _SCENARIO_KEYS, "scenario")
    for key in ("robot", "task", "methods"):
        if key not in data:
            raise InvalidRequestError(f"scenario.{key}: is required", field=f"scenario.{key}")
    methods = _methods(data["methods"])
    sim = dict(data.get("simulation", {}))
    _check_keys(sim, _SIM_KEYS, "scenario.simulation")
    claims = _claims(data.get("claims", []))
    me = data.get("model_error", 0.0)
    if not isinstance(me, int | float) or not 0 <= me <= 0.9:
        raise InvalidRequestError(
            f"scenario.model_error: must be in [0, 0.9], got {me!r}", field="scenario.model_error"
        )
    noise = data.get("noise")
    if isinstance(noise, Mapping):
        noise = {k: tuple(v) for k, v in noise.items()}
    return Scenario(
        name=str(data["name"]),
        description=str(data.get("description", "")).strip(),
        robot=str(data["robot"]),
        task=data["task"],
        methods=tuple(methods),
        faults=_faults(data.get("faults", [])),
        actuator_limits=dict(data["actuator_limits"]) if data.get("actuator_limits") else None,
        noise=noise,
        model_error=float(me),
        seed=int(data.get("seed", 0)),
        thrusters=str(data.get("thrusters", "healey")),
        simulation=sim,
        claims=tuple(claims),
        reference=str(data.get("reference", "")),
        source=source,
        start_state=dict(data["start_state"]) if data.get("start_state") else None,
        environment=dict(data["environment"]) if "environment" in data else None,
    )


def _read(s: str) -> tuple[dict, str]:
    """The TOML table of a scenario name or path, and the file it came from."""
    if s in _MODULE_SCENARIOS:
        data = tomllib.loads(_MODULE_SCENARIOS[s])
        data.setdefault("name", s)
        return data, f"module:{s}"
    path = Path(s)
    if not (path.suffix == ".toml" or path.exists()):
        path = _scenario_dir() / f"{s}.toml"
        if not path.exists():
            raise UnknownNameError(
                f"scenario: unknown scenario {s!r}; available: {sorted(list_scenarios())} "
                "or a path to a .toml file",
                field="scenario",
            )
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise InvalidRequestError(f"scenario: no file {s!r}", field="scenario") from None
    except tomllib.TOMLDecodeError as e:
        raise InvalidRequestError(f"scenario: {s}: invalid TOML: {e}", field="scenario") from e
    data.setdefault("name", path.stem)
    return data, str(path)


def _faults(entries: Any) -> tuple:
    """``[{actuator, time}, ...]`` (or pairs) as ``((actuator, time [s]), ...)``."""
    return tuple(
        (f["actuator"], float(f["time"])) if isinstance(f, Mapping) else tuple(f) for f in entries
    )


def method_spec(method: str, **overrides: Any) -> dict:
    """A method row: ``{"method", "label", "options", "faults", "actuator_limits",
    "controller", "gains"}``; the last four None mean the scenario's."""
    spec = {
        "method": method,
        "label": method,
        "options": {},
        "faults": None,
        "actuator_limits": None,
        "controller": None,
        "gains": None,
    }
    spec.update(overrides)
    return spec


def _methods(tables: Any) -> list[dict]:
    """``[[methods]]`` as :func:`method_spec` dicts with unique labels."""
    methods = []
    for i, m in enumerate(tables):
        if not isinstance(m, Mapping) or "method" not in m:
            raise InvalidRequestError(
                f"scenario.methods[{i}]: must be a table with 'method'",
                field=f"scenario.methods[{i}]",
            )
        _check_keys(m, _METHOD_KEYS, f"scenario.methods[{i}]")
        methods.append(
            method_spec(
                m["method"],
                label=m.get("label", m["method"]),
                options=dict(m.get("options", {})),
                faults=_faults(m["faults"]) if "faults" in m else None,
                actuator_limits=dict(m["actuator_limits"]) if "actuator_limits" in m else None,
                controller=m.get("controller"),
                gains=dict(m["gains"]) if "gains" in m else None,
                **check_method(m, f"scenario.methods[{i}]"),
                **({"environment": dict(m["environment"])} if "environment" in m else {}),
            )
        )
    labels = [m["label"] for m in methods]
    if len(set(labels)) != len(labels):
        raise InvalidRequestError(
            f"scenario.methods: labels must be unique, got {labels}", field="scenario.methods"
        )
    return methods


def _claims(tables: Any) -> list[dict]:
    """``[[claims]]``, each with text, metric, method and one comparison."""
    claims = []
    for i, c in enumerate(tables):
        _check_keys(c, _CLAIM_KEYS, f"scenario.claims[{i}]")
        if not {"text", "metric", "method"} <= set(c) or not (
            {"less_than", "at_most", "at_least"} & set(c)
        ):
            raise InvalidRequestError(
                f"scenario.claims[{i}]: needs text, metric, method and one of less_than, "
                "at_most, at_least",
                field=f"scenario.claims[{i}]",
            )
        if "differs_from" in c and c["metric"] not in _PLAN_ARRAYS:
            raise InvalidRequestError(
                f"scenario.claims[{i}].metric: a differs_from claim compares arrays, "
                f"one of {sorted(_PLAN_ARRAYS)}; got {c['metric']!r}",
                field=f"scenario.claims[{i}].metric",
            )
        claims.append(dict(c))
    return claims

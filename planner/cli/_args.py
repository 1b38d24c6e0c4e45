"""Arguments that several subcommands share: faults ``T1@6``, method options ``KEY=VALUE``
and a task given as ``--task`` / ``--task-params``.

The parsers raise :class:`models.errors.InvalidRequestError` naming the option, which
:func:`planner.cli.main` prints as ``uvms-plan <command>: error: ...`` (exit code 2).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from typing import Any

from models.errors import InvalidRequestError

__all__ = [
    "add_current_argument",
    "add_environment_argument",
    "add_fault_argument",
    "add_option_arguments",
    "add_task_arguments",
    "environment_spec",
    "method_options",
    "parse_current",
    "parse_faults",
    "task_spec",
]


def add_task_arguments(parser: argparse.ArgumentParser) -> None:
    """``--task NAME|FILE.json`` and ``--task-params JSON``."""
    parser.add_argument(
        "--task",
        default="square",
        help="task name (see `uvms-plan tasks`), or a task spec file (FILE.json or @FILE)",
    )
    parser.add_argument(
        "--task-params", default=None, help="task parameters as JSON, e.g. '{\"ramp\": true}'"
    )


def task_spec(task: str, task_params: str | None) -> Any:
    """The task for :func:`planner.plan`: a ``.json`` file's spec (``FILE.json`` or
    ``@FILE``), ``{"name", "params"}`` when parameters are given, or the bare name."""
    params = json.loads(task_params) if task_params else {}
    if _names_file(task):
        return _read_json_file(task)
    return {"name": task, "params": params} if params else task


def _names_file(value: str) -> bool:
    """Whether an argument names a JSON file (``FILE.json`` or ``@FILE``)."""
    return value.endswith(".json") or value.startswith("@")


def _read_json_file(value: str) -> Any:
    """The JSON document of the file ``FILE.json`` or ``@FILE`` names."""
    with open(value.removeprefix("@"), encoding="utf-8") as fh:
        return json.load(fh)


def add_environment_argument(parser: argparse.ArgumentParser) -> None:
    """``--environment JSON|FILE.json|@FILE``: seabed, obstacles and clearance."""
    parser.add_argument(
        "--environment",
        default=None,
        metavar="JSON|FILE.json",
        help="seabed, obstacles and clearance (NED, m) as JSON or a .json file, e.g. "
        '\'{"seabed": {"depth": 8}, "obstacles": [{"sphere": {"center": [2, 0, 1], '
        '"radius": 0.3}}]}\'',
    )


def environment_spec(value: str | None, current: str | None = None) -> dict[str, Any] | None:
    """The ``--environment`` value as a dict (a ``.json`` file or ``@FILE`` is read), with
    ``--current VN,VE,VD`` (when given) as its ``current``; None when neither is given."""
    if value is None:
        return None if current is None else {"current": parse_current(current)}
    try:
        data = _read_json_file(value) if _names_file(value) else json.loads(value)
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidRequestError(
            f"--environment: not a JSON object or a readable .json file ({exc})",
            field="environment",
        ) from None
    if not isinstance(data, dict):
        raise InvalidRequestError(
            f"--environment: must be a JSON object, got {type(data).__name__}",
            field="environment",
        )
    if current is not None:
        if "current" in data:
            raise InvalidRequestError(
                "--current: the --environment already names a current; give one of them",
                field="environment.current",
            )
        data["current"] = parse_current(current)
    return data


def add_fault_argument(parser: argparse.ArgumentParser) -> None:
    """``--fault ACTUATOR@TIME`` (repeatable)."""
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="ACTUATOR@TIME",
        help="failed actuator from TIME s on, e.g. T1@6 (repeatable)",
    )


def parse_faults(items: Sequence[str]) -> list[tuple[str | int, float]]:
    """``["T1@6", "4:6.5"]`` -> ``[("T1", 6.0), (4, 6.5)]`` (an all-digit actuator is an
    index; ``ACTUATOR:TIME`` is accepted too)."""
    faults = []
    for item in items or ():
        act, _, time = item.partition("@" if "@" in item else ":")
        if not time:
            raise InvalidRequestError(
                f"--fault {item!r}: expected ACTUATOR@TIME (or ACTUATOR:TIME), e.g. T1@6.0",
                field="faults",
            )
        try:
            t = float(time)
        except ValueError:
            raise InvalidRequestError(
                f"--fault {item!r}: time {time!r} is not a number", field="faults"
            ) from None
        faults.append((int(act) if act.isdigit() else act, t))
    return faults


def add_option_arguments(parser: argparse.ArgumentParser) -> None:
    """``--options JSON`` and ``--option KEY=VALUE`` (repeatable)."""
    parser.add_argument("--options", default=None, help="method options as one JSON object")
    parser.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="one method option (value parsed as JSON if it can be); repeatable",
    )


def method_options(options_json: str | None, items: Sequence[str]) -> dict | None:
    """``--options`` updated by each ``--option KEY=VALUE`` (value as JSON if it parses,
    else the string); ``None`` when empty."""
    options = json.loads(options_json) if options_json else {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise InvalidRequestError(f"--option {item!r}: expected KEY=VALUE", field="options")
        try:
            options[key] = json.loads(value)
        except json.JSONDecodeError:
            options[key] = value
    return options or None


def add_current_argument(parser: argparse.ArgumentParser, what: str) -> None:
    """``--current VN,VE,VD``: an ocean current, NED [m/s]; ``what`` says whose."""
    parser.add_argument("--current", default=None, metavar="VN,VE,VD", help=what)


def parse_current(text: str | None) -> list[float] | None:
    """``"0,0.3,0"`` -> ``[0.0, 0.3, 0.0]`` (None stays None); ranges are checked where the
    current is used."""
    if text is None:
        return None
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 3:
        raise InvalidRequestError(
            f"--current {text!r}: expected three numbers VN,VE,VD [m/s], e.g. 0,0.3,0",
            field="current",
        )
    return values

"""``uvms-plan serve`` and ``uvms-plan request``: argument parsers and runners.

The lead's ``planner/cli.py`` wires them in::

    p = sub.add_parser("serve", help="run the Zenoh planning service")
    service.add_serve_arguments(p); p.set_defaults(func=service.run_serve)
    p = sub.add_parser("request", help="ask a running service for a plan")
    service.add_request_arguments(p); p.set_defaults(func=service.run_request)

Both runners return a process exit code (0 ok, 1 error reply, 2 bad arguments).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np

from models.errors import InvalidRequestError, UVMSPlannerError
from planner.methods import method_names
from service import wire
from service.server import DEFAULT_PREFIX, PlannerServer
from service.zconfig import DEFAULT_ENDPOINT

__all__ = [
    "add_request_arguments",
    "add_serve_arguments",
    "request_main",
    "run_request",
    "run_serve",
    "serve_main",
]

log = logging.getLogger(__name__)


def add_serve_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``serve`` options to a parser."""
    parser.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help="join an existing Zenoh router (e.g. tcp/10.0.0.2:7447); repeatable",
    )
    parser.add_argument(
        "--listen",
        action="append",
        metavar="ENDPOINT",
        help=f"listen endpoint (default {DEFAULT_ENDPOINT} as an embedded router); repeatable",
    )
    parser.add_argument(
        "--config",
        metavar="FILE",
        help="Zenoh JSON5 config (TLS, transport/auth/usrpwd, access_control)",
    )
    parser.add_argument("--prefix", default=DEFAULT_PREFIX, help="key-space prefix")
    parser.add_argument("--workers", type=int, default=2, help="planning worker threads")
    parser.add_argument(
        "--queue-size",
        type=int,
        default=8,
        help="requests that may wait for a worker before 'busy' replies",
    )
    parser.add_argument(
        "--executor",
        choices=["thread", "process"],
        default="thread",
        help="worker pool: threads (IPOPT releases the GIL) or processes (parallel "
        "closed-form planning; ~1-2 s start-up per worker)",
    )
    parser.add_argument(
        "--default-planning-time",
        type=float,
        default=60.0,
        metavar="S",
        help="time budget [s] of requests without allowed_planning_time",
    )
    parser.add_argument(
        "--robot",
        action="append",
        dest="robots",
        metavar="NAME_OR_TOML",
        help="robots to serve (preset names or TOML files); default all presets",
    )
    parser.add_argument(
        "--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"]
    )
    return parser


def run_serve(args: argparse.Namespace, stop: threading.Event | None = None) -> int:
    """Run the service until SIGINT/SIGTERM (or ``stop`` is set), then close cleanly."""
    logging.basicConfig(
        level=getattr(logging, args.log_level),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    stop = stop or threading.Event()
    try:
        server = PlannerServer(
            args.config,
            connect=args.connect,
            listen=args.listen,
            prefix=args.prefix,
            workers=args.workers,
            queue_size=args.queue_size,
            executor=args.executor,
            robots=args.robots,
            default_planning_time=args.default_planning_time,
        )
        server.start()
    except UVMSPlannerError as exc:
        print(f"uvms-plan serve: {exc}", file=sys.stderr)
        return 2
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, lambda *_: stop.set())
    try:
        print(
            f"uvms-plan serve: ready on {server.prefix}/{{plan,check,robots,tasks,status}}",
            flush=True,
        )
        while not stop.wait(0.5):
            pass
    finally:
        server.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return 0


def serve_main(argv: list[str] | None = None) -> int:
    """Entry point of ``uvms-plan serve`` as a standalone function."""
    parser = add_serve_arguments(argparse.ArgumentParser(prog="uvms-plan serve"))
    return run_serve(parser.parse_args(argv))


# --------------------------------------------------------------------------- request


def _parse_fault(text: str) -> tuple[int | str, float]:
    sep_char = "@" if "@" in text else ":"  # T1@6 (as in `uvms-plan plan`) or T1:6
    actuator, sep, time_s = text.partition(sep_char)
    if not sep:
        raise argparse.ArgumentTypeError(
            f"--fault {text!r}: expected ACTUATOR@TIME or ACTUATOR:TIME, e.g. T1@6.0"
        )
    try:
        t = float(time_s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--fault {text!r}: TIME must be a number") from None
    return (int(actuator) if actuator.isdigit() else actuator, t)


def _parse_option(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--option {text!r}: expected KEY=VALUE")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def add_request_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``request`` options to a parser."""
    parser.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"service router endpoint (default {DEFAULT_ENDPOINT})",
    )
    parser.add_argument(
        "--config", metavar="FILE", help="Zenoh JSON5 client config (credentials, TLS)"
    )
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--robot", default="paper-uvms")
    parser.add_argument(
        "--task", default="square", help="task name, or @FILE.json with a task object"
    )
    parser.add_argument("--method", default="udmp-closed-form", choices=list(method_names()))
    parser.add_argument(
        "--fault",
        action="append",
        type=_parse_fault,
        default=[],
        metavar="ACTUATOR:TIME",
        help="e.g. 0:6.0 or T1:6.0; repeatable",
    )
    parser.add_argument(
        "--option",
        action="append",
        type=_parse_option,
        default=[],
        metavar="KEY=VALUE",
        help="planner option (JSON value); repeatable",
    )
    parser.add_argument(
        "--options", default=None, metavar="JSON", help="method options as one JSON object"
    )
    parser.add_argument(
        "--task-params",
        default=None,
        metavar="JSON",
        help="task parameters, e.g. '{\"ramp\": true}'",
    )
    parser.add_argument("--allowed-planning-time", type=float, default=None, metavar="S")
    parser.add_argument("--timeout", type=float, default=60.0, metavar="S")
    parser.add_argument("--id", default=None)
    parser.add_argument("--out", metavar="PLAN.npz", help="save the plan here")
    return parser


def run_request(args: argparse.Namespace) -> int:
    """Ask the service for one plan; print a JSON summary; save it with ``--out``."""
    from service.client import PlannerClient

    task: Any = args.task
    try:
        if task.startswith("@"):
            task = json.loads(Path(task[1:]).read_text(encoding="utf-8"))
        elif args.task_params:
            task = {"name": task, "params": json.loads(args.task_params)}
        options = dict(args.option)
        if args.options:
            options.update(json.loads(args.options))
        with PlannerClient(
            args.connect, prefix=args.prefix, timeout=args.timeout, config=args.config
        ) as client:
            plan = client.plan(
                args.robot,
                task,
                args.method,
                faults=args.fault,
                options=options or None,
                allowed_planning_time=args.allowed_planning_time,
                id=args.id,
            )
    except (OSError, json.JSONDecodeError) as exc:
        print(f"uvms-plan request: --task {args.task}: {exc}", file=sys.stderr)
        return 2
    except UVMSPlannerError as exc:
        print(json.dumps({"error": exc.to_dict()}), file=sys.stderr)
        return 1
    if args.out:
        try:
            plan.save(args.out)
        except (OSError, InvalidRequestError) as exc:
            print(f"uvms-plan request: --out {args.out}: {exc}", file=sys.stderr)
            return 2
    summary = {
        "robot": plan.robot_name,
        "method": plan.method,
        "samples": int(np.asarray(plan.t).size),
        "duration": float(plan.t[-1] - plan.t[0]),
        "metrics": wire.to_jsonable(plan.metrics),
        "out": args.out,
    }
    print(json.dumps(summary, indent=2))
    return 0


def request_main(argv: list[str] | None = None) -> int:
    """Entry point of ``uvms-plan request`` as a standalone function."""
    parser = add_request_arguments(argparse.ArgumentParser(prog="uvms-plan request"))
    return run_request(parser.parse_args(argv))


if __name__ == "__main__":  # python -m service.cli serve|request ...
    if len(sys.argv) > 1 and sys.argv[1] == "request":
        sys.exit(request_main(sys.argv[2:]))
    sys.exit(serve_main(sys.argv[2:] if len(sys.argv) > 1 and sys.argv[1] == "serve" else None))

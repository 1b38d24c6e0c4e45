"""``uvms-plan serve`` and ``uvms-plan request``: argument parsers and runners.

They are subcommands of ``uvms-plan`` (:mod:`planner.cli`), registered through the
``uvms_planner.commands`` entry points of this distribution (:data:`SERVE`,
:data:`REQUEST`), so that the planner's command line never imports the service (nor
Zenoh) itself. Both runners return a process exit code (0 ok, 1 error reply, 2 bad
arguments). ``request`` takes the task, faults and options as ``uvms-plan plan`` does.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading

import numpy as np

from models import json_codec
from models.errors import InvalidRequestError, UVMSPlannerError
from planner.cli import Subcommand
from planner.cli._args import (
    add_environment_argument,
    add_fault_argument,
    add_option_arguments,
    add_task_arguments,
    environment_spec,
    method_options,
    parse_faults,
    task_spec,
)
from planner.methods import method_names
from service.plan_store import DEFAULT_MAX_BYTES, DEFAULT_MAX_PLANS
from service.server import PlannerServer
from service.zconfig import DEFAULT_ENDPOINT, DEFAULT_PREFIX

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
    parser.add_argument("--workers", type=int, default=2, help="requests planned at once")
    parser.add_argument(
        "--queue-size",
        type=int,
        default=8,
        help="requests that may wait for a worker before 'busy' replies",
    )
    parser.add_argument(
        "--executor",
        choices=["process", "thread"],
        default="process",
        help="worker pool: warm worker processes (default; everything in parallel) or "
        "threads (less memory; closed forms run side by side, their compiled calls "
        "release the GIL, while IPOPT serialises MUMPS)",
    )
    parser.add_argument(
        "--no-warm",
        dest="warm",
        action="store_false",
        help="do not load robots, dynamics and default NLP builds into the workers at start",
    )
    parser.add_argument(
        "--shutdown-grace",
        type=float,
        default=2.0,
        metavar="S",
        help="seconds [s] running requests may finish at SIGTERM before they are stopped",
    )
    parser.add_argument(
        "--default-planning-time",
        type=float,
        default=60.0,
        metavar="S",
        help="time budget [s] of requests without allowed_planning_time",
    )
    parser.add_argument(
        "--plan-store-size",
        type=int,
        default=DEFAULT_MAX_PLANS,
        metavar="N",
        help=f"plans kept for re-plans (replan.from; default {DEFAULT_MAX_PLANS}, 0: none)",
    )
    parser.add_argument(
        "--plan-store-mb",
        type=float,
        default=DEFAULT_MAX_BYTES / 2**20,
        metavar="MIB",
        help=f"memory [MiB] of the plans kept (default {DEFAULT_MAX_BYTES >> 20})",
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
            warm=args.warm,
            shutdown_grace=args.shutdown_grace,
            robots=args.robots,
            default_planning_time=args.default_planning_time,
            plan_store_size=args.plan_store_size,
            plan_store_mb=args.plan_store_mb,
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
    parser.add_argument(
        "--service-id",
        metavar="ZID",
        help="believe only this service (the <zid> of its <prefix>/alive/<zid> token)",
    )
    parser.add_argument("--robot", default="paper-uvms")
    add_task_arguments(parser)
    parser.add_argument("--method", default="udmp-closed-form", choices=list(method_names()))
    add_fault_argument(parser)
    add_option_arguments(parser)
    add_environment_argument(parser)
    parser.add_argument("--allowed-planning-time", type=float, default=None, metavar="S")
    parser.add_argument("--timeout", type=float, default=60.0, metavar="S")
    parser.add_argument("--id", default=None)
    parser.add_argument("--out", metavar="PLAN.npz", help="save the plan here")
    parser.add_argument(
        "--start-state",
        metavar="JSON|@FILE",
        help='measured state {"q": [...], "w": [...]} [m, rad, m/s, rad/s], as JSON or '
        "@file.json (required with --replan-from)",
    )
    parser.add_argument(
        "--replan-from",
        metavar="ID",
        help="re-plan the rest of the task of the earlier plan request ID (warm from the "
        "plan the service still holds; cold otherwise) from --start-state at --t",
    )
    parser.add_argument("--t", type=float, metavar="S", help="task time [s] of the re-plan")
    parser.add_argument(
        "--origin",
        metavar="X,Y,Z",
        help="NED position [m] the task was placed at (a cold re-plan uses it)",
    )
    return parser


def _replan_fields(args: argparse.Namespace) -> dict:
    """``start_state`` and ``replan`` of the request from ``--start-state``,
    ``--replan-from``, ``--t``, ``--origin`` (InvalidRequestError naming the option)."""
    fields: dict = {}
    if args.start_state:
        text = args.start_state
        if text.startswith("@"):
            with open(text[1:], encoding="utf-8") as fh:
                text = fh.read()
        fields["start_state"] = json.loads(text)
    if args.replan_from is None:
        if args.t is not None or args.origin is not None:
            raise InvalidRequestError("--t and --origin need --replan-from", field="replan")
        return fields
    if args.t is None or "start_state" not in fields:
        raise InvalidRequestError(
            "--replan-from needs --t (task time [s]) and --start-state", field="replan"
        )
    fields["replan"] = {"from": args.replan_from, "t": args.t}
    if args.origin is not None:
        try:
            fields["replan"]["origin"] = [float(x) for x in args.origin.split(",")]
        except ValueError:
            raise InvalidRequestError(
                f"--origin {args.origin!r}: expected X,Y,Z in metres", field="replan.origin"
            ) from None
    return fields


def run_request(args: argparse.Namespace) -> int:
    """Ask the service for one plan; print a JSON summary; save it with ``--out``."""
    from service.client import PlannerClient

    try:
        task = task_spec(args.task, args.task_params)
        options = method_options(args.options, args.option)
        faults = parse_faults(args.fault)
        environment = environment_spec(args.environment)
        extra = _replan_fields(args)
    except (OSError, json.JSONDecodeError, UVMSPlannerError) as exc:
        print(f"uvms-plan request: {exc}", file=sys.stderr)
        return 2
    try:
        with PlannerClient(
            args.connect,
            prefix=args.prefix,
            timeout=args.timeout,
            config=args.config,
            service_id=args.service_id,
        ) as client:
            request = client.plan_request(
                args.robot,
                task,
                args.method,
                faults=faults,
                options=options,
                allowed_planning_time=args.allowed_planning_time,
                id=args.id,
                environment=environment,
                **extra,
            )
            plan = client.plan_reply(request).plan
    except UVMSPlannerError as exc:
        print(json_codec.dumps({"error": exc.to_dict()}), file=sys.stderr)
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
        "status": plan.stats.get("status"),
        "feasible": plan.stats.get("feasible"),
        "violations": plan.stats.get("violations", []),
        "metrics": plan.metrics,
        "out": args.out,
    }
    for key in ("grid", "replan"):
        if key in plan.stats:
            summary[key] = plan.stats[key]
    print(json_codec.dumps(summary, indent=2))
    return 0


#: The subcommands this module adds to ``uvms-plan`` (entry points in ``pyproject.toml``).
SERVE = Subcommand("run the Zenoh planning service", add_serve_arguments, run_serve)
REQUEST = Subcommand("ask a running service for a plan", add_request_arguments, run_request)


def request_main(argv: list[str] | None = None) -> int:
    """Entry point of ``uvms-plan request`` as a standalone function."""
    parser = add_request_arguments(argparse.ArgumentParser(prog="uvms-plan request"))
    return run_request(parser.parse_args(argv))


if __name__ == "__main__":  # python -m service.cli serve|request ...
    if len(sys.argv) > 1 and sys.argv[1] == "request":
        sys.exit(request_main(sys.argv[2:]))
    sys.exit(serve_main(sys.argv[2:] if len(sys.argv) > 1 and sys.argv[1] == "serve" else None))

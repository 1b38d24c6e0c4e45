"""Benchmark of the Zenoh planning service: round-trip overhead and requests per second.

Starts ``uvms-plan serve`` in a subprocess (an embedded router on a free loopback port,
2 workers), warms it up (robot, dynamics and task loaded once: the "cached" problem),
then measures from this process:

* ``status_round_trip_ms``: a tiny query (no planning): transport + JSON;
* ``plan_overhead_ms``: reply time at the client minus the server's planning time
  (``timing.plan`` of the reply): decode, queue, encode, transfer, client decode;
* ``local_plan_ms``: ``planner.plan`` in this process with a prebuilt ``Dynamics``;
* ``requests_per_s``: sequential requests with 1 client, and 4 clients (threads, one
  session each) at once.

Prints one JSON object (medians; ``--requests`` per measurement)::

    python benchmarks/service.py [--method pseudoinverse] [--task square] [--requests 20]
                                 [--executor thread|process]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import socket
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

# This file is named like the package it measures: run as a script, its own folder is
# sys.path[0] and would shadow ``service``. Drop it before importing.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]

import models  # noqa: E402
import planner  # noqa: E402
from planner.methods import method_names  # noqa: E402
from service import PlannerClient, wire  # noqa: E402


def _free_port() -> int:
    for _ in range(100):
        port = random.randint(20000, 60000)
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        return port
    raise RuntimeError("no free port")


def _start_server(endpoint: str, workers: int, executor: str) -> subprocess.Popen:
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    code = "import sys, service; sys.exit(service.serve_main(sys.argv[1:]))"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            code,
            "--listen",
            endpoint,
            "--workers",
            str(workers),
            "--queue-size",
            "16",
            "--executor",
            executor,
            "--log-level",
            "WARNING",
        ],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    line = proc.stdout.readline()
    if "ready" not in line:
        proc.kill()
        raise RuntimeError(f"server did not start: {line!r}")
    return proc


def _rps(endpoint: str, request: wire.PlanRequest, clients: int, per_client: int) -> float:
    barrier = threading.Barrier(clients + 1)
    errors: list[BaseException] = []

    def run() -> None:
        try:
            with PlannerClient(endpoint, timeout=120.0) as c:
                barrier.wait()
                for _ in range(per_client):
                    c.plan_reply(request)
        except BaseException as exc:
            errors.append(exc)

    threads = [threading.Thread(target=run) for _ in range(clients)]
    for th in threads:
        th.start()
    barrier.wait()
    t0 = time.perf_counter()
    for th in threads:
        th.join()
    elapsed = time.perf_counter() - t0
    if errors:
        raise errors[0]
    return clients * per_client / elapsed


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="paper-uvms")
    ap.add_argument("--task", default="square")
    ap.add_argument("--method", default="pseudoinverse", choices=list(method_names()))
    ap.add_argument("--requests", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--executor", choices=["thread", "process"], default="thread")
    args = ap.parse_args(argv)

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    request = wire.PlanRequest(robot=args.robot, task=args.task, method=args.method)
    robot = models.load_robot(args.robot)
    dyn = models.Dynamics(robot)
    local = []
    for _ in range(max(3, args.requests // 4)):
        t0 = time.perf_counter()
        planner.plan(robot, args.task, method=args.method, dynamics=dyn)
        local.append(time.perf_counter() - t0)

    proc = _start_server(endpoint, args.workers, args.executor)
    try:
        with PlannerClient(endpoint, timeout=120.0) as c:
            data = c.plan_reply(request)  # warm-up: loads robot, dynamics, task
            reply_bytes = len(wire.encode_plan_reply(data.plan))
            status_rt, overhead, plan_s = [], [], []
            for _ in range(args.requests):
                t0 = time.perf_counter()
                c.status()
                status_rt.append(time.perf_counter() - t0)
            for _ in range(args.requests):
                t0 = time.perf_counter()
                d = c.plan_reply(request)
                total = time.perf_counter() - t0
                plan_s.append(d.timing["plan"])
                overhead.append(total - d.timing["plan"])
        rps1 = _rps(endpoint, request, 1, args.requests)
        rps4 = _rps(endpoint, request, 4, max(1, args.requests // 2))
    finally:
        proc.terminate()
        proc.wait(timeout=30)

    ms = 1e3
    result = {
        "benchmark": "service",
        "robot": args.robot,
        "task": args.task,
        "method": args.method,
        "workers": args.workers,
        "executor": args.executor,
        "cpus": os.cpu_count(),
        "reply_bytes": reply_bytes,
        "local_plan_ms": statistics.median(local) * ms,
        "server_plan_ms": statistics.median(plan_s) * ms,
        "status_round_trip_ms": statistics.median(status_rt) * ms,
        "plan_overhead_ms": statistics.median(overhead) * ms,
        "plan_overhead_ms_p90": sorted(overhead)[int(0.9 * (len(overhead) - 1))] * ms,
        "requests_per_s": {"1_client": rps1, "4_clients": rps4},
        "speedup_4_vs_1": rps4 / rps1,
    }
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()

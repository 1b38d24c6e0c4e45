"""Benchmark of the Zenoh planning service: both worker pools side by side, under load.

For each executor (``process``, the default, and ``thread``) starts ``uvms-plan serve`` in
a subprocess (an embedded router on a free loopback port, ``--workers`` workers, the
default queue of 8) and measures from this process:

* ``startup_s``: from the start of the process to "ready" (workers started and warmed);
* ``first_plan_ms``: the very first request (with a warm pool it pays no build);
* ``status_round_trip_ms``: a tiny query (no planning): transport + JSON;
* ``plan_overhead_ms``: reply time at the client minus the server's planning time
  (``timing.plan`` of the reply): decode, queue, encode, transfer, client decode;
* ``load``: 1, 2, 4 and 16 clients at once (threads, one session each), each sending
  ``--requests`` requests back to back: ``ok`` and ``busy`` replies (busy when all
  workers and the 8 queue slots are taken), ``plans_per_s`` (ok replies per second) and
  the median / 90th-percentile latency of the ok replies;
* ``memory_mb`` (first executor only): resident memory of the server and its worker
  processes before and after ``--memory-plans`` plans (4 clients).

All servers are started first and each load level runs on each pool in turn, so that the
ratios compare figures taken under the same load of the (shared) machine.

``local_plan_ms`` is ``planner.plan`` in this process with a prebuilt ``Dynamics``.
Prints one JSON object::

    python benchmarks/service.py [--method pseudoinverse] [--task square] [--requests 4]
                                 [--executor process thread] [--memory-plans 1000]
"""

from __future__ import annotations

import argparse
import json
import math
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
from service import PlannerClient, ServiceBusyError, wire  # noqa: E402

CLIENTS = (1, 2, 4, 16)
MS = 1e3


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


def _start_server(endpoint: str, workers: int, executor: str) -> tuple[subprocess.Popen, float]:
    root = Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(root)}
    code = "import sys, service; sys.exit(service.serve_main(sys.argv[1:]))"
    args = ["--listen", endpoint, "--workers", str(workers), "--executor", executor]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args, "--log-level", "WARNING"],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )
    line = proc.stdout.readline()
    if "ready" not in line:
        proc.kill()
        raise RuntimeError(f"server did not start: {line!r}")
    return proc, time.perf_counter() - t0


def _rss_mb(pid: int) -> float:
    """Resident memory of ``pid`` and all its descendants [MB] (Linux ``/proc``)."""
    parents: dict[int, int] = {}
    rss: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            status = Path(f"/proc/{entry}/status").read_text()
        except OSError:
            continue
        fields = dict(line.split(":", 1) for line in status.splitlines() if ":" in line)
        parents[int(entry)] = int(fields["PPid"])
        rss[int(entry)] = int(fields.get("VmRSS", "0 kB").split()[0])
    tree, frontier = {pid}, [pid]
    while frontier:
        p = frontier.pop()
        kids = [c for c, parent in parents.items() if parent == p and c not in tree]
        tree.update(kids)
        frontier.extend(kids)
    return sum(rss.get(p, 0) for p in tree) / 1024


def _load(endpoint: str, request: wire.PlanRequest, clients: int, per_client: int) -> dict:
    barrier = threading.Barrier(clients + 1)
    latencies: list[float] = []
    busy = [0]
    errors: list[BaseException] = []
    lock = threading.Lock()

    def run() -> None:
        try:
            with PlannerClient(endpoint, timeout=300.0) as c:
                barrier.wait()
                for _ in range(per_client):
                    t0 = time.perf_counter()
                    try:
                        c.plan_reply(request)
                    except ServiceBusyError:
                        with lock:
                            busy[0] += 1
                        continue
                    with lock:
                        latencies.append(time.perf_counter() - t0)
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
    lat = sorted(latencies)
    return {
        "clients": clients,
        "ok": len(lat),
        "busy": busy[0],
        "plans_per_s": len(lat) / elapsed,
        "latency_ms_median": statistics.median(lat) * MS if lat else None,
        "latency_ms_p90": lat[math.ceil(0.9 * len(lat)) - 1] * MS if lat else None,
    }


def _basics(endpoint: str, request: wire.PlanRequest, requests: int) -> dict:
    out: dict = {}
    with PlannerClient(endpoint, timeout=300.0) as c:
        t0 = time.perf_counter()
        data = c.plan_reply(request)
        out["first_plan_ms"] = (time.perf_counter() - t0) * MS
        out["reply_bytes"] = len(wire.encode_plan_reply(data.plan))
        status_rt, overhead, plan_s = [], [], []
        for _ in range(10):
            t0 = time.perf_counter()
            c.status()
            status_rt.append(time.perf_counter() - t0)
        for _ in range(max(3, requests)):
            t0 = time.perf_counter()
            d = c.plan_reply(request)
            overhead.append(time.perf_counter() - t0 - d.timing["plan"])
            plan_s.append(d.timing["plan"])
    out["server_plan_ms"] = statistics.median(plan_s) * MS
    out["status_round_trip_ms"] = statistics.median(status_rt) * MS
    out["plan_overhead_ms"] = statistics.median(overhead) * MS
    return out


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="paper-uvms")
    ap.add_argument("--task", default="square")
    ap.add_argument("--method", default="pseudoinverse", choices=list(method_names()))
    ap.add_argument("--requests", type=int, default=4, help="requests per client and level")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--executor", nargs="+", choices=["process", "thread"], default=["process", "thread"]
    )
    ap.add_argument("--memory-plans", type=int, default=1000, help="0: no memory figure")
    args = ap.parse_args(argv)

    task = {"name": args.task, "params": {"ramp": True}} if args.method == "udmp-nlp" else None
    args.task = task or args.task
    robot = models.load_robot(args.robot)
    dyn = models.Dynamics(robot)
    local = []
    for _ in range(3):
        t0 = time.perf_counter()
        planner.plan(robot, args.task, method=args.method, dynamics=dyn)
        local.append(time.perf_counter() - t0)

    result = {
        "benchmark": "service",
        "load_average_1min": os.getloadavg()[0],  # of the (shared) machine, at the start
        "robot": args.robot,
        "task": args.task,
        "method": args.method,
        "workers": args.workers,
        "cpus": os.cpu_count(),
        "local_plan_ms": statistics.median(local) * MS,
        "executors": {},
    }
    request = wire.PlanRequest(
        robot=args.robot, task=args.task, method=args.method, allowed_planning_time=250.0
    )
    servers = {}
    try:
        for executor in args.executor:  # all started first, then measured turn by turn
            endpoint = f"tcp/127.0.0.1:{_free_port()}"
            proc, startup = _start_server(endpoint, args.workers, executor)
            servers[executor] = (proc, endpoint)
            result["executors"][executor] = {"startup_s": startup}
        for executor, (_, endpoint) in servers.items():
            result["executors"][executor].update(_basics(endpoint, request, args.requests))
        for n in CLIENTS:  # side by side: each level on each pool in turn
            for executor, (_, endpoint) in servers.items():
                level = _load(endpoint, request, n, args.requests)
                result["executors"][executor].setdefault("load", []).append(level)
        if args.memory_plans > 0:
            executor = args.executor[0]
            proc, endpoint = servers[executor]
            before = _rss_mb(proc.pid)
            done = _load(endpoint, request, 4, -(-args.memory_plans // 4))
            result["memory_mb"] = {
                "executor": executor,
                "plans": done["ok"],
                "busy": done["busy"],
                "before": before,
                "after": _rss_mb(proc.pid),
            }
    finally:
        for proc, _ in servers.values():
            proc.terminate()
            proc.wait(timeout=60)
    if {"process", "thread"} <= set(result["executors"]):
        p, t = (result["executors"][e]["load"] for e in ("process", "thread"))
        result["process_vs_thread_plans_per_s"] = {
            f"{a['clients']}_clients": a["plans_per_s"] / b["plans_per_s"] for a, b in zip(p, t)
        }
    result["load_average_1min_end"] = os.getloadavg()[0]
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    main()

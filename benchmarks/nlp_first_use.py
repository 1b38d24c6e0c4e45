"""First use of a new robot file, end to end (a section of ``benchmarks/nlp.py``).

A copy of ``examples/custom_robot.toml`` with changed parameters (vehicle mass +2 %, its
own name) is planned with ``udmp-nlp`` on the README's example task (a 1 m line) in fresh
processes, each with an empty solver cache, so that every build (the NLP's stage functions
and the closed form's step functions) misses:

* ``background`` (the default): the first plan runs on the interpreted Functions while a
  separate process compiles them; then the process waits for the compile
  (``default_cache().wait_compiles()``) and plans again (compiled, as today's cached
  plan), and once more;
* ``wait`` (``UVMS_PLANNER_COMPILE=wait``, the behaviour before): the first plan compiles
  before it solves;
* ``cached``: a third fresh process on the background run's cache (the compiled code on
  disk: today's first plan of a known robot).

Prints per process the wall time of each plan (from the call, robot file loading
included), its IPOPT iterations, time and whether it ran compiled.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TASK = {"name": "line", "params": {"length": 1.0}}
_ROOT = Path(__file__).resolve().parents[1]


def robot_file(folder: Path) -> Path:
    """The example robot with changed parameters (a robot no cache has seen)."""
    text = (_ROOT / "examples" / "custom_robot.toml").read_text()
    text = text.replace('name = "small-rov"', f'name = "small-rov-bench-{os.getpid()}"', 1)
    text = text.replace("mass = 11.5", "mass = 11.73", 1)
    path = folder / "new_robot.toml"
    path.write_text(text)
    return path


def worker(path: str, plans: int, wait: bool) -> dict:
    """Plan ``plans`` times in this process (waiting for the compile after the first when
    ``wait``); the figures of each plan."""
    import planner
    from problems.trajectory.cache import default_cache

    out: dict = {"plans": []}
    for i in range(plans):
        t0 = time.perf_counter()
        plan = planner.plan(path, TASK, method="udmp-nlp")
        wall = time.perf_counter() - t0
        s = plan.stats
        out["plans"].append(
            {
                "wall_s": wall,
                "iterations": s["iterations"],
                "ipopt_s": s["ipopt_time"],
                "compiled": s["compiled"],
                "cache": s["cache"],
                "status": s["status"],
                "objective": s["objective"],
            }
        )
        if i == 0 and wait:  # the compile runs meanwhile; its wait is what is left of it
            t1 = time.perf_counter()
            done = default_cache().wait_compiles(900)
            out["compile_left_after_first_plan_s"] = time.perf_counter() - t1 if done else None
    out["load"] = os.getloadavg()[0]
    return out


def _run(cache: Path, path: Path, plans: int, wait: bool, mode: str) -> dict:
    env = {**os.environ, "UVMS_PLANNER_CACHE": str(cache), "UVMS_PLANNER_COMPILE": mode}
    cmd = [sys.executable, __file__, "--worker", str(path), str(plans), "1" if wait else "0"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if proc.returncode != 0:
        return {"error": (proc.stderr.strip().splitlines() or ["failed"])[-1]}
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["process_s"] = time.perf_counter() - t0
    return out


def section_first_use() -> dict:
    """The three processes of the module docstring."""
    with tempfile.TemporaryDirectory(prefix="uvms-first-use-") as tmp:
        folder = Path(tmp)
        path = robot_file(folder)
        background = _run(folder / "bg", path, 3, True, "background")
        wait = _run(folder / "wait", path, 1, False, "wait")
        cached = _run(folder / "bg", path, 1, False, "background")
    out = {"robot": "examples/custom_robot.toml, mass 11.73 kg", "task": TASK}
    out.update(background=background, wait=wait, cached=cached)
    try:
        first, after = background["plans"][0], background["plans"][1]
        out["first_plan_background_over_wait"] = first["wall_s"] / wait["plans"][0]["wall_s"]
        out["interpreted_over_compiled_ipopt"] = first["ipopt_s"] / after["ipopt_s"]
        out["after_compile_over_cached"] = after["wall_s"] / cached["plans"][0]["wall_s"]
    except (KeyError, IndexError, ZeroDivisionError):
        pass
    return out


if __name__ == "__main__" and len(sys.argv) == 5 and sys.argv[1] == "--worker":
    sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).parent]
    print(json.dumps(worker(sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1"), default=float))

"""Compiling solver-cache entries in the background: served interpreted at once, swapped
for the compiled code when it is published, one compile per key across processes, none
lost when a compiling process dies.

The Functions here are tiny (``f(x) = sin(x) x + 2``): what is measured is the mechanism.
A wrapper compiler (``sh`` script on a path: the solver cache's own API takes any) counts
its runs in a file and can be slowed down, so that two processes overlap.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import casadi as ca
import pytest

from problems.trajectory.background import lock_path
from problems.trajectory.cache import SolverCache
from problems.trajectory.compile import compiler_available
from problems.trajectory.stage_functions import load_stage_functions

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not compiler_available("gcc") or os.name != "posix", reason="needs gcc and flock"
    ),
]

WAIT = 120.0  # s: longest a tiny compile may take on a loaded machine


def _make(name: str = "uvms_bg_f"):
    def make() -> list[ca.Function]:
        x = ca.SX.sym("x")
        return [ca.Function(name, [x], [ca.sin(x) * x + 2.0])]

    return make


def _compiler(tmp_path: Path, delay: float = 0.0) -> tuple[str, Path]:
    """A compiler command that counts its runs in ``count`` and waits ``delay`` s."""
    count = tmp_path / "count"
    script = tmp_path / "counting-cc"
    script.write_text(f'#!/bin/sh\necho run >> "{count}"\nsleep {delay}\nexec gcc "$@"\n')
    script.chmod(0o755)
    return str(script), count


def _runs(count: Path) -> int:
    return len(count.read_text().split()) if count.exists() else 0


def test_a_miss_is_served_interpreted_then_swapped_for_compiled_code(tmp_path: Path) -> None:
    cache = SolverCache(tmp_path / "c", compile_mode="background")
    cc, count = _compiler(tmp_path)
    stage = load_stage_functions(cache, "k1", _make(), compile=True, compiler=cc, meta={"a": 1})
    assert stage.hit == "miss" and not stage.compiled
    fn = stage.functions["uvms_bg_f"]
    assert float(fn(0.5)) == pytest.approx(0.5 * ca.sin(0.5) + 2.0)  # the interpreter runs it

    class Subscriber:
        calls = 0

        def swapped(self, _stage) -> None:
            type(self).calls += 1

    keep = Subscriber()
    stage.subscribe(keep.swapped, 0)
    assert cache.wait_compiles(WAIT) and stage.compiled and stage.error is None
    assert Subscriber.calls == 1  # told once, after the swap
    compiled = stage.functions["uvms_bg_f"]
    assert compiled is not fn and float(compiled(0.5)) == float(fn(0.5))
    folder, meta = cache.entry("k1")
    assert meta["compiled"] and meta["a"] == 1 and meta["files"] == {"uvms_bg_f": "uvms_bg_f.so"}
    assert (folder / "uvms_bg_f.so").exists() and _runs(count) == 1
    # a second process (a fresh cache object) loads the published code
    again = load_stage_functions(SolverCache(tmp_path / "c"), "k1", _make(), compile=True)
    assert again.hit == "disk" and again.compiled
    # nothing left behind but the entry and its lock file
    assert sorted(p.name for p in (tmp_path / "c").iterdir()) == sorted(
        ["k1", lock_path(tmp_path / "c", "k1").name]
    )
    # a subscriber that comes late is told at once
    late = Subscriber()
    stage.subscribe(late.swapped, 0)
    assert Subscriber.calls == 2


def test_wait_mode_compiles_before_returning(tmp_path: Path) -> None:
    cache = SolverCache(tmp_path / "c", compile_mode="wait")
    stage = load_stage_functions(cache, "k2", _make(), compile=True)
    assert stage.compiled and not stage.pending and cache.entry("k2") is not None


_PROCESS = textwrap.dedent(
    """
    import json, sys, casadi as ca
    from problems.trajectory.cache import SolverCache
    from problems.trajectory.stage_functions import load_stage_functions
    root, cc = sys.argv[1], sys.argv[2]
    def make():
        x = ca.SX.sym("x")
        return [ca.Function("uvms_bg_g", [x], [ca.cos(x) * x])]
    cache = SolverCache(root, compile_mode="background")
    stage = load_stage_functions(cache, "shared", make, compile=True, compiler=cc)
    first = stage.compiled
    ok = cache.wait_compiles(120)
    print(json.dumps({"first": first, "ok": ok, "compiled": stage.compiled,
                      "value": float(stage.functions["uvms_bg_g"](0.3))}))
    """
)


def test_two_processes_missing_one_key_compile_it_once(tmp_path: Path) -> None:
    cc, count = _compiler(tmp_path, delay=2.0)  # long enough for both to miss
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _PROCESS, str(tmp_path / "c"), cc],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=WAIT) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
    results = [json.loads(out.strip().splitlines()[-1]) for out, _ in outs]
    assert all(r["ok"] and r["compiled"] for r in results)
    assert results[0]["value"] == results[1]["value"]
    assert _runs(count) == 1  # one compile for the two processes


def test_a_compile_killed_midway_is_taken_up_by_the_next_process(tmp_path: Path) -> None:
    (tmp_path / "slow").mkdir()
    slow_cc, slow_count = _compiler(tmp_path / "slow", delay=60.0)
    cache = SolverCache(tmp_path / "c", compile_mode="background")
    stage = load_stage_functions(cache, "k3", _make(), compile=True, compiler=slow_cc)
    deadline = time.monotonic() + 30.0
    while _runs(slow_count) == 0 and time.monotonic() < deadline:  # the job holds the lock
        time.sleep(0.05)
    ((_, job),) = cache._jobs
    os.killpg(job.pid, signal.SIGKILL)  # the job's session: the job and its compiler
    assert stage.wait(WAIT)  # the watcher saw the job die (and warned)
    assert not stage.compiled and "failed" in stage.error  # still served, interpreted
    assert float(stage.functions["uvms_bg_f"](1.0)) == pytest.approx(ca.sin(1.0) + 2.0)
    cc, count = _compiler(tmp_path)
    other = SolverCache(tmp_path / "c", compile_mode="background")  # the next process
    taken = load_stage_functions(other, "k3", _make(), compile=True, compiler=cc)
    assert other.wait_compiles(WAIT) and taken.compiled and _runs(count) == 1


def test_an_nlp_build_that_misses_solves_interpreted_then_compiled_alike(paper_robot, tmp_path):
    """The real stage functions (a full compile, tens of seconds): the interpreted first
    solve and the compiled one after the swap take the same iterations to the same point."""
    import numpy as np

    from planner.tasks import load_task
    from problems.trajectory import TrajectoryNLP, interval_masks

    cache = SolverCache(tmp_path / "c", compile_mode="background")
    N = 40
    nlp = TrajectoryNLP.build(paper_robot, N, cache=cache)
    assert nlp.cache_hit == "miss" and not nlp.compiled and cache.pending_compiles()
    task = load_task("square", ramp=True)
    t = np.linspace(0.0, task.duration, N + 1)
    q0 = np.array(paper_robot.home_q)
    ee_ref = nlp.dynamics.ee_position(q0) + task.position(t)
    masks = interval_masks(paper_robot, [(0, 6.0), (4, 6.0)], t)
    first = nlp.solve(t, ee_ref, q0, masks=masks)
    assert cache.wait_compiles(900) and nlp.compiled  # swapped into the same object
    again = nlp.solve(t, ee_ref, q0, masks=masks)
    assert again.iterations == first.iterations
    np.testing.assert_allclose(again.z, first.z, rtol=0, atol=1e-9)
    other = TrajectoryNLP.build(paper_robot, N + 10, cache=SolverCache(tmp_path / "c"))
    assert other.cache_hit == "disk" and other.compiled

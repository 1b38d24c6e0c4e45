"""The on-disk solver cache's size cap: least-recently-used eviction, safe across processes.

Entries here are synthetic (a file of known size per entry): what is measured is the
eviction order and the folder's size, not a build.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from models.errors import InvalidRequestError
from problems.trajectory.cache import DEFAULT_MAX_MB, MAX_MB_ENV_VAR, SolverCache

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

KB = 1024


def _builder(size: int):
    def build(folder: Path) -> dict:
        (folder / "code.so").write_bytes(b"\0" * size)
        return {"files": {"code": "code.so"}}

    return build


def _disk_bytes(root: Path) -> int:
    return sum(f.stat().st_size for d in root.iterdir() if d.is_dir() for f in d.iterdir())


def _age(cache: SolverCache, key: str, seconds_ago: float) -> None:
    meta = cache.directory / key / "meta.json"
    stamp = time.time() - seconds_ago
    os.utime(meta, (stamp, stamp))


def test_least_recently_used_entries_are_evicted_over_the_cap(tmp_path: Path) -> None:
    cache = SolverCache(tmp_path, max_disk_mb=250 / 1024, eviction_grace=0.0)  # 250 KiB
    assert cache.max_disk_bytes == 250 * KB
    for key, age in (("a", 30.0), ("b", 20.0)):
        cache.publish(key, _builder(100 * KB))
        _age(cache, key, age)
    assert cache.entry("a") is not None  # "a" is used now: "b" is the least recently used
    folder, _ = cache.publish("c", _builder(100 * KB))
    assert (folder / "code.so").stat().st_size == 100 * KB
    assert cache.entry("b") is None and cache.entry("a") and cache.entry("c")
    assert _disk_bytes(tmp_path) <= 250 * KB
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["a", "c"]


def test_recent_and_just_published_entries_are_kept(tmp_path: Path) -> None:
    cache = SolverCache(tmp_path, max_disk_mb=150 / 1024, eviction_grace=60.0)
    cache.publish("a", _builder(100 * KB))
    cache.publish("b", _builder(100 * KB))  # over the cap, but "a" was used a moment ago
    assert cache.entry("a") and cache.entry("b")
    _age(cache, "a", 120.0)
    assert cache.evict() == ["a"]
    tiny = SolverCache(tmp_path / "tiny", max_disk_mb=1 / 1024, eviction_grace=0.0)
    folder, _ = tiny.publish("big", _builder(10 * KB))  # larger than the cap on its own
    assert (folder / "code.so").exists()


def test_size_cap_setting(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(MAX_MB_ENV_VAR, raising=False)
    assert SolverCache(tmp_path).max_disk_bytes == DEFAULT_MAX_MB * 2**20 == 512 * 2**20
    monkeypatch.setenv(MAX_MB_ENV_VAR, "1.5")
    assert SolverCache(tmp_path).max_disk_bytes == int(1.5 * 2**20)
    assert SolverCache(tmp_path, max_disk_mb=2).max_disk_bytes == 2 * 2**20  # argument wins
    for bad in ("lots", "0", "-3", "nan", "inf"):
        monkeypatch.setenv(MAX_MB_ENV_VAR, bad)
        with pytest.raises(InvalidRequestError) as info:
            SolverCache(tmp_path)
        assert info.value.field == MAX_MB_ENV_VAR


_PUBLISHER = """
import json, sys
from problems.trajectory.cache import SolverCache
root, name = sys.argv[1], sys.argv[2]
cache = SolverCache(root, max_disk_mb=200 / 1024, eviction_grace=0.0)
def build(folder):
    (folder / "code.so").write_bytes(b"x" * 40 * 1024)
    return {"files": {"code": "code.so"}}
for i in range(12):
    folder, meta = cache.publish(f"{name}-{i}", build)
    assert meta["key"] == f"{name}-{i}"
print(json.dumps("ok"))
"""


def test_concurrent_processes_publish_and_evict_safely(tmp_path: Path) -> None:
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _PUBLISHER, str(tmp_path), f"p{i}"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(4)
    ]
    outputs = [p.communicate(timeout=120) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [err for _, err in outputs]
    folders = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert [p.name for p in folders if p.name.startswith(".")] == []  # nothing left behind
    for folder in folders:  # every entry left is complete
        meta = json.loads((folder / "meta.json").read_text())
        assert meta["key"] == folder.name
        assert (folder / "code.so").stat().st_size == 40 * KB
    # the cap, plus at most the entry each process published last (always kept)
    assert _disk_bytes(tmp_path) <= 200 * KB + 4 * 41 * KB
    assert len(folders) < 4 * 12


def test_compile_mode_setting(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from problems.trajectory.cache import COMPILE_MODE_ENV

    monkeypatch.delenv(COMPILE_MODE_ENV, raising=False)
    expected = "background" if os.name == "posix" else "wait"
    assert SolverCache(tmp_path).compile_mode == expected
    assert SolverCache(persistent=False).compile_mode == "wait"  # nothing outlives it
    monkeypatch.setenv(COMPILE_MODE_ENV, "wait")
    assert SolverCache(tmp_path).compile_mode == "wait"
    assert SolverCache(tmp_path, compile_mode=expected).compile_mode == expected
    monkeypatch.setenv(COMPILE_MODE_ENV, "later")
    with pytest.raises(InvalidRequestError) as info:
        SolverCache(tmp_path)
    assert info.value.field == COMPILE_MODE_ENV and "background" in str(info.value)
    with pytest.raises(InvalidRequestError) as info:
        SolverCache(tmp_path, compile_mode="soon")
    assert info.value.field == "compile_mode"

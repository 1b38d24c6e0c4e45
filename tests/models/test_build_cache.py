"""The project's one cache (:class:`models.build_cache.BuildCache`)."""

from __future__ import annotations

import threading
import time

from models.build_cache import BuildCache


def test_least_recently_used_goes_first():
    cache: BuildCache[int] = BuildCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.find("a") == 1  # a is now the most recent
    cache.put("c", 3)
    assert cache.find("b") is None and cache.find("a") == 1 and len(cache) == 2


def test_weights_bound_the_total_and_a_too_heavy_object_is_not_kept():
    cache: BuildCache[bytes] = BuildCache(10, max_weight=10, weight=len)
    cache.put("a", b"xxxx")
    cache.put("b", b"yyyy")
    cache.put("c", b"zzzz")  # 12 > 10: a goes
    assert cache.find("a") is None and cache.weight == 8
    cache.put("b", b"q")  # a replacement counts once
    assert cache.weight == 5
    cache.put("huge", b"h" * 11)
    assert cache.find("huge") is None and len(cache) == 2


def test_a_key_is_built_once_when_threads_miss_it_at_once():
    cache: BuildCache[object] = BuildCache(4)
    builds = []

    def build():
        builds.append(1)
        time.sleep(0.05)
        return object()

    got = []
    threads = [threading.Thread(target=lambda: got.append(cache.get("k", build))) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(builds) == 1 and len({id(g) for g in got}) == 1


def test_a_failed_build_leaves_nothing_behind():
    cache: BuildCache[int] = BuildCache(4)

    def fail():
        raise RuntimeError("no")

    try:
        cache.get("k", fail)
    except RuntimeError:
        pass
    assert cache.get("k", lambda: 5) == 5 and cache._building == {}


def test_size_zero_keeps_nothing():
    cache: BuildCache[int] = BuildCache(0)
    assert cache.get("k", lambda: 1) == 1 and len(cache) == 0

"""The shape of the test suite: one folder per layer, lanes by marker, no benchmark imports.

The README's test command runs the default lane in parallel and then the ``timing`` lane
alone (``-n 0``); ``pytest -m "not slow and not timing"`` is the edit-loop lane. These
checks keep that true as tests are added: a wall-clock assertion outside the ``timing``
lane fails on a loaded machine, and a test that imports ``benchmarks/`` ties the suite to
scripts that are free to change.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
LAYERS = ("models", "problems", "planner", "service")
#: A clock read: a test that compares one with ``<`` or ``>`` asserts on wall-clock time.
CLOCK = re.compile(r"\b(perf_counter|monotonic|time\.time)\(")
#: Wall-clock figures the product reports: an upper bound on one is a wall-clock assertion.
WALL_FIGURE = re.compile(r"\b(build_time|wall_time\w*|elapsed)\b")


def _test_files() -> list[Path]:
    return sorted(p for p in TESTS.rglob("test_*.py") if "__pycache__" not in p.parts)


def _segment(lines: list[str], node: ast.AST) -> str:
    """The source lines of ``node`` (whole lines: cheaper than ``ast.get_source_segment``)."""
    return "\n".join(lines[node.lineno - 1 : node.end_lineno])


def _marks(decorators: list[ast.expr], lines: list[str]) -> set[str]:
    found = set()
    for d in decorators:
        found |= set(re.findall(r"mark\.(\w+)", _segment(lines, d)))
    return found


def _module_marks(tree: ast.Module, lines: list[str]) -> set[str]:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "pytestmark" for t in node.targets
        ):
            return set(re.findall(r"mark\.(\w+)", _segment(lines, node)))
    return set()


def _timed_tests_without_the_marker(path: Path) -> list[str]:
    src = path.read_text(encoding="utf-8")
    tree = ast.parse(src)
    lines = src.splitlines()
    module = _module_marks(tree, lines)
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.FunctionDef) or not node.name.startswith("test"):
            continue
        body = _segment(lines, node)
        compares = [  # every ordering comparison inside an assert
            c
            for a in ast.walk(node)
            if isinstance(a, ast.Assert)
            for c in ast.walk(a.test)
            if isinstance(c, ast.Compare)
            and any(isinstance(op, ast.Lt | ast.LtE | ast.Gt | ast.GtE) for op in c.ops)
        ]
        bounds_a_figure = any(
            WALL_FIGURE.search(_segment(lines, c))
            and any(isinstance(op, ast.Lt | ast.LtE) for op in c.ops)
            for c in compares
        )
        asserts_time = (CLOCK.search(body) and compares) or bounds_a_figure
        if asserts_time and "timing" not in module | _marks(node.decorator_list, lines):
            out.append(f"{path.relative_to(TESTS)}::{node.name}")
    return out


def test_test_files_live_in_their_layer_folder():
    misplaced = [
        str(p.relative_to(TESTS))
        for p in _test_files()
        if p.parent != TESTS and p.relative_to(TESTS).parts[0] not in LAYERS
    ]
    top = [p.name for p in _test_files() if p.parent == TESTS]
    assert misplaced == []
    assert set(top) <= {"test_structure.py", "test_suite_shape.py"}, top


def test_test_file_names_are_unique():
    names = [p.name for p in _test_files()]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


@pytest.mark.parametrize("path", _test_files(), ids=lambda p: str(p.relative_to(TESTS)))
def test_tests_do_not_import_benchmarks(path):
    src = path.read_text(encoding="utf-8")
    tree = ast.parse(src)
    imported = [
        alias.name for n in ast.walk(tree) if isinstance(n, ast.Import) for alias in n.names
    ] + [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert not any(name.split(".")[0] == "benchmarks" for name in imported)
    assert not re.search(r"spec_from_file_location\([^)]*benchmarks", src)


def test_wall_clock_assertions_are_in_the_timing_lane():
    missing = [name for p in _test_files() for name in _timed_tests_without_the_marker(p)]
    assert missing == [], "mark these @pytest.mark.timing: " + ", ".join(missing)


def test_the_lane_checker_finds_an_unmarked_wall_clock_assertion(tmp_path):
    sample = tmp_path / "test_sample.py"
    sample.write_text(
        "import time\n"
        "import pytest\n\n"
        "def test_fast():\n    t0 = time.perf_counter()\n"
        "    assert time.perf_counter() - t0 < 1\n\n"
        "@pytest.mark.timing\n"
        "def test_marked():\n    t0 = time.perf_counter()\n"
        "    assert time.perf_counter() - t0 < 1\n\n"
        "def test_clock_without_a_comparison():\n    assert time.monotonic()\n\n"
        "def test_reported_build_time(nlp):\n    assert nlp.hit and nlp.build_time < 0.5\n",
        encoding="utf-8",
    )
    global TESTS
    saved, TESTS = TESTS, tmp_path
    try:
        assert _timed_tests_without_the_marker(sample) == [
            "test_sample.py::test_fast",
            "test_sample.py::test_reported_build_time",
        ]
    finally:
        TESTS = saved

"""The shape of the code: imports run downward, no cycles, small modules, no outside refs.

The import graph is built from the sources (``ast``), every ``import`` statement counted,
also those inside functions: a cycle through a function-level import is still a cycle of
concepts. An edge goes to the module named (``from a.b import c`` -> ``a.b.c`` when that is a
module, else ``a.b``), not to its parent packages.
"""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("models", "problems", "planner", "service")
#: Layer of each package: a module may import its own layer or lower ones only.
LAYER = {"models": 0, "problems": 1, "planner": 2, "service": 3}
MAX_LINES = 400
#: Modules over :data:`MAX_LINES` that other issues own and split (the lead lowers these
#: when their branches land); a module of this list may not grow.
LINE_ALLOWANCE = {
    "models.dynamics": 475,  # issue 26, kernel part (one kinematic chain)
    "models.geometry": 480,  # issue 26, environment part (shapes into models/)
    "models.thrusters.healey": 490,
    "problems.allocation.qp": 493,
    "planner.simulation.loop": 403,  # issue 26, closed-loop builder part
    "planner.batch.fault_pairs": 477,
}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            targets = [
                f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                for alias in node.names
            ]
        else:
            continue
        for target in targets:
            while target and target not in modules:  # `import a.b.c` of a non-module name
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_import_graph_has_no_cycle():
    cycles = _cycles(_graph())
    assert cycles == [], "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def test_imports_run_downward_service_planner_problems_models():
    bad = []
    for module, targets in _graph().items():
        layer = LAYER[module.split(".")[0]]
        for target in targets:
            if LAYER[target.split(".")[0]] > layer:
                bad.append(f"{module} -> {target}")
    assert bad == [], "imports from a lower layer up: " + ", ".join(sorted(bad))


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_import_planner_does_not_import_zenoh():
    code = "import sys, planner, planner.batch, problems, models; print('zenoh' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("module", sorted(_modules()))
def test_modules_stay_small(module):
    lines = _modules()[module].read_text(encoding="utf-8").count("\n")
    cap = LINE_ALLOWANCE.get(module, MAX_LINES)
    assert lines <= cap, f"{module}: {lines} lines (at most {cap}: split it where it parts)"


def _trees() -> dict[str, ast.Module]:
    return {m: ast.parse(p.read_text(encoding="utf-8")) for m, p in _modules().items()}


#: The one JSON encoder (``models.json_codec``): nothing else calls ``json.dump(s)``.
ENCODER = "models.json_codec"


def test_json_text_is_written_by_the_one_encoder():
    calls = []
    for module, tree in _trees().items():
        if module == ENCODER:
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr in ("dump", "dumps"):
                if isinstance(node.value, ast.Name) and node.value.id == "json":
                    calls.append(f"{module}:{node.lineno}")
            if isinstance(node, ast.ImportFrom) and node.module == "json":
                if any(a.name in ("dump", "dumps") for a in node.names):
                    calls.append(f"{module}:{node.lineno}")
    assert calls == [], f"json.dump(s) outside {ENCODER} (use models.json_codec): {calls}"


def _docstrings(tree: ast.Module) -> set[int]:
    """ids of the docstring constants of a module and its classes and functions."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                out.add(id(body[0].value))
    return out


SCHEMA_ID = re.compile(r"uvms-planner/[a-z0-9-]+/[0-9]+")


def test_each_schema_id_is_written_in_one_module():
    """A wire or file schema id (``uvms-planner/plan-request/1``) is declared once
    (:mod:`planner.requests.schema_ids`); everything else imports the constant."""
    where: dict[str, set[str]] = defaultdict(set)
    for module, tree in _trees().items():
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                if id(node) not in docs:
                    for found in SCHEMA_ID.findall(node.value):
                        where[found].add(module)
    repeated = {k: sorted(v) for k, v in where.items() if len(v) > 1}
    assert repeated == {}, f"schema ids written in more than one module: {repeated}"
    assert where, "the schema ids are no longer found (the test would pass vacuously)"


#: Modules that may build a cache by hand instead of :class:`models.build_cache.BuildCache`
#: (owned by issue 31, which reworks them).
CACHE_ALLOWANCE = {"problems.trajectory.built", "problems.trajectory.cache"}


def test_one_cache_class():
    """Least-recently-used stores of objects are :class:`models.build_cache.BuildCache`: no
    ``OrderedDict`` elsewhere (``functools.lru_cache`` memoises pure functions only)."""
    found = []
    for module, tree in _trees().items():
        if module == "models.build_cache" or module in CACHE_ALLOWANCE:
            continue
        for node in ast.walk(tree):
            name = node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", None)
            if name == "OrderedDict":
                found.append(f"{module}:{node.lineno}")
    assert found == [], f"hand-written caches (use BuildCache): {found}"


def test_the_product_refers_to_no_file_outside_the_repository():
    outside = ("DESIGN.md", "NOTES.md", "STYLE.md", "seed-paper", "../shared")
    files = [p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")]
    files += [ROOT / "README.md", *sorted((ROOT / "examples").glob("*"))]
    hits = [
        f"{p.relative_to(ROOT)}: {word}"
        for p in files
        if p.is_file()
        for word in outside
        if word in p.read_text(encoding="utf-8", errors="replace")
    ]
    assert hits == []

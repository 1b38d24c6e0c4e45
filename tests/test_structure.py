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


# ------------------------------------------------------------------ one shared kernel
def _sources() -> dict[str, tuple[Path, ast.Module]]:
    return {
        name: (path, ast.parse(path.read_text(encoding="utf-8")))
        for name, path in _modules().items()
    }


def _dotted(node: ast.AST) -> str:
    """``np.interp`` for the expression ``np.interp`` (attributes and names), else ``""``."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        inner = _dotted(node.value)
        return f"{inner}.{node.attr}" if inner else ""
    return ""


#: Modules with an OrderedDict: the cache itself (every other cache is a BuildCache).
_ORDERED_DICT_ELSEWHERE = {
    "models.build_cache": "the cache itself",
}


def test_one_cache_class_builds_cached_objects():
    """Caches of built objects are models.build_cache.BuildCache: no hand-written
    OrderedDict LRU elsewhere, and no Dynamics cached outside models/dynamics_cache.py
    (planner builds none of its own: shared_dynamics)."""
    bad = []
    for name, (_, tree) in _sources().items():
        for node in ast.walk(tree):
            if _dotted(node).endswith("OrderedDict") and name not in _ORDERED_DICT_ELSEWHERE:
                bad.append(f"{name}: OrderedDict (use models.build_cache.BuildCache)")
            if (
                isinstance(node, ast.Call)
                and _dotted(node.func).rpartition(".")[2] == "Dynamics"
                and name.startswith("planner")
            ):
                bad.append(f"{name}:{node.lineno}: Dynamics(...) (use shared_dynamics)")
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and any(
                _dotted(d.func if isinstance(d, ast.Call) else d).endswith(("lru_cache", "cache"))
                for d in node.decorator_list
            ):
                calls = [_dotted(c.func) for c in ast.walk(node) if isinstance(c, ast.Call)]
                if any(c.rpartition(".")[2] == "Dynamics" for c in calls):
                    bad.append(f"{name}.{node.name}: a cached Dynamics (use shared_dynamics)")
    assert sorted(set(bad)) == []


def test_one_kinematic_chain():
    """Forward kinematics lives in models/kinematics.py only: no other module composes the
    joint rotations (``axis_rotation``) or reads the joints' fixed rotations."""
    allowed = {"models.kinematics", "models.spatial", "models.robot"}
    bad = []
    for name, (_, tree) in _sources().items():
        if name in allowed:
            continue
        for node in ast.walk(tree):
            used = _dotted(node) if isinstance(node, ast.Name | ast.Attribute) else ""
            if used.rpartition(".")[2] in ("axis_rotation", "R_parent_to_joint"):
                bad.append(f"{name}:{node.lineno}: {used} (use models.kinematics.KinematicChain)")
            if isinstance(node, ast.ImportFrom) and any(
                a.name == "axis_rotation" for a in node.names
            ):
                bad.append(f"{name}:{node.lineno}: imports axis_rotation")
    assert sorted(set(bad)) == []


def test_one_interp_columns():
    """Column-by-column linear interpolation is models.interpolation.interp_columns: no
    ``np.interp`` in a comprehension or loop elsewhere, no second definition."""
    bad = []
    for name, (_, tree) in _sources().items():
        if name == "models.interpolation":
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and node.name in ("interp_columns", "_interp"):
                bad.append(f"{name}: defines {node.name}")
            if isinstance(node, ast.ListComp | ast.GeneratorExp | ast.For | ast.While):
                for inner in ast.walk(node):
                    if isinstance(inner, ast.Call) and _dotted(inner.func).endswith(".interp"):
                        bad.append(f"{name}:{inner.lineno}: np.interp per column (interp_columns)")
    assert sorted(set(bad)) == []


def _listings(strings: set[str], at_least: int) -> list[str]:
    """Modules holding a literal tuple, list, set or dict (keys) with ``at_least`` of
    ``strings``: a list of names written out again."""
    out = []
    for name, (_, tree) in _sources().items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Tuple | ast.List | ast.Set):
                items = node.elts
            elif isinstance(node, ast.Dict):
                items = [k for k in node.keys if k is not None]
            else:
                continue
            found = {i.value for i in items if isinstance(i, ast.Constant)} & strings
            if len(found) >= at_least:
                out.append(f"{name}:{node.lineno}: {sorted(found)}")
    return out


def test_the_thruster_kinds_are_listed_once():
    """The kinds are the models' own ``kind`` names (models.thrusters.THRUSTER_MODEL_KINDS);
    nothing writes the list out again."""
    from models.thrusters import THRUSTER_MODEL_KINDS

    assert _listings(set(THRUSTER_MODEL_KINDS), 2) == []


def test_the_obstacle_shapes_are_listed_once():
    """Obstacle kinds come from the catalogue (models.environment.SHAPES): a new shape is
    one module of models/environment/shapes/, so nothing lists the kinds."""
    from models.environment import SHAPES

    # the hull's [vehicle.collision] types, not obstacles
    hull_kinds = ("models.robot_file:", "models.robot_spec.vehicle:")
    assert [x for x in _listings(set(SHAPES), 2) if not x.startswith(hull_kinds)] == []

"""The layers of docs/architecture.md, checked statically: every import of every module (ast, no import run).

A module may import only from its own layer and the layers listed below it in ``MAY_IMPORT``; every
import counts, also one inside a function or under ``TYPE_CHECKING`` (a function-level import hides a
cycle at import time, not in the design). ``kinematics`` and the layers of ``jaxpne`` below the
planner never import each other. A module's layer is its folder (jaxpne/<layer>/), so a new module gets one by where it lives.
"""

from __future__ import annotations

import ast
import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("jaxpne", "kinematics")

# The layer of a module is its folder: jaxpne/<layer>/..., and kinematics/ is one layer of its own.
# jaxpne/__init__.py (the package face) sits in the bottom layer, jaxpne/cli.py (the entry shim) in apps.
LAYERS = ("core", "pddl", "search", "problems", "kinematics", "planning", "apps")  # lowest first
# layer -> the layers it may import from (besides itself): downward only
MAY_IMPORT: dict[str, set[str]] = {
    "core": set(),
    "pddl": {"core"},
    "search": {"core"},
    "problems": {"core", "pddl"},
    "kinematics": set(),
    "planning": {"core", "pddl", "search", "problems", "kinematics"},
    "apps": {"core", "pddl", "search", "problems", "kinematics", "planning"},
}
TOP_LEVEL = {"jaxpne": "core", "jaxpne.cli": "apps"}  # the only modules directly in jaxpne/


def module_files() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def imported_modules(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules ``name`` imports anywhere in its body (``from pkg import mod`` names the module)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative import
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        else:
            continue
        for target in targets:
            # `import a.b.c` of a name that is not a module: its longest module prefix
            while target and target not in known:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def layer_of(module: str) -> str | None:
    """The layer of ``module``: its folder under ``jaxpne/`` (or ``kinematics``), ``None`` if it has none."""
    if module in TOP_LEVEL:
        return TOP_LEVEL[module]
    package, _, rest = module.partition(".")
    if package == "kinematics":
        return "kinematics"
    layer = rest.split(".")[0]
    return layer if package == "jaxpne" and layer in LAYERS else None


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    files = module_files()
    return {name: imported_modules(name, path, set(files)) for name, path in files.items()}


def find_cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the directed graph as a node list (first node repeated at the end), or ``None``."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(edges):
        if start not in state and (cycle := visit(start)):
            return cycle
    return None


def test_the_walk_sees_the_imports_it_must():
    # the checker itself: a module-level, a function-level and a TYPE_CHECKING import are all found
    files = module_files()
    known = set(files)
    assert "jaxpne.search.common" in imported_modules("jaxpne.search.reference", files["jaxpne.search.reference"], known)
    assert "jaxpne.pddl.grounding" in imported_modules("jaxpne.problems.bearing", files["jaxpne.problems.bearing"], known)  # in a function
    assert "jaxpne.core.task" in imported_modules("jaxpne.problems.bearing", files["jaxpne.problems.bearing"], known)  # TYPE_CHECKING
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_every_module_has_a_layer(graph):
    missing = sorted(m for m in graph if layer_of(m) is None)
    assert not missing, f"modules outside the layer folders of docs/architecture.md: {missing}"


def test_no_two_modules_share_a_name():
    by_name: dict[str, list[str]] = {}
    for module in module_files():
        if module not in PACKAGES and module != "kinematics.__main__":
            by_name.setdefault(module.rpartition(".")[2], []).append(module)
    shared = {name: mods for name, mods in by_name.items() if len(mods) > 1}
    assert not shared, f"modules with the same name: {shared}"


def test_the_layers_themselves_form_no_cycle():
    assert set(MAY_IMPORT) == set(LAYERS)
    assert all(LAYERS.index(below) < LAYERS.index(layer) for layer, belows in MAY_IMPORT.items() for below in belows)
    assert find_cycle({layer: set(below) for layer, below in MAY_IMPORT.items()}) is None


def test_imports_go_only_downward(graph):
    bad = []
    for module, targets in sorted(graph.items()):
        layer = layer_of(module)
        for target in sorted(targets):
            other = layer_of(target)
            if other != layer and other not in MAY_IMPORT[layer]:
                bad.append(f"{module} ({layer}) imports {target} ({other})")
    assert not bad, "imports against the layers of docs/architecture.md:\n" + "\n".join(bad)


def test_kinematics_and_jaxpne_below_the_planner_never_meet(graph):
    below_planner = {"core", "pddl", "search", "problems"}
    bad = [f"{m} imports {t}" for m, ts in graph.items() for t in ts
           if (m.startswith("kinematics") and t.startswith("jaxpne"))
           or (layer_of(m) in below_planner and t.startswith("kinematics"))]
    assert not bad, "\n".join(sorted(bad))


def test_no_import_cycle_between_modules_or_packages(graph):
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)
    packages: dict[str, set[str]] = {}
    for module, targets in graph.items():
        packages.setdefault(module.split(".")[0], set()).update(t.split(".")[0] for t in targets)
    packages = {p: {t for t in ts if t != p} for p, ts in packages.items()}
    cycle = find_cycle(packages)
    assert cycle is None, "package cycle: " + " -> ".join(cycle)


def test_the_architecture_doc_names_every_module():
    # docs/architecture.md is how a newcomer finds their way: each module is named there (by file
    # name, in its folder's line of the tree or in the module list)
    doc = (ROOT / "docs" / "architecture.md").read_text()
    missing = sorted(name for name in module_files()
                     if name not in PACKAGES and not name.endswith("__main__")
                     and name.rpartition(".")[2] not in doc)
    assert not missing, f"modules docs/architecture.md does not name: {missing}"

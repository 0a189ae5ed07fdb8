"""The layers of docs/architecture.md, checked statically: every import of every module (ast, no import run).

A module may import only from its own layer and the layers listed below it in ``MAY_IMPORT``; every
import counts, also one inside a function or under ``TYPE_CHECKING`` (a function-level import hides a
cycle at import time, not in the design). ``kinematics`` and the layers of ``jaxpne`` below the
planner never import each other. A new module must be given a layer here (and in the docs).
"""

from __future__ import annotations

import ast
import fnmatch
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("jaxpne", "kinematics")

# layer -> module patterns (fnmatch; a package's pattern covers its modules too); lowest layers first
LAYERS: dict[str, tuple[str, ...]] = {
    "task": ("jaxpne", "jaxpne.errors", "jaxpne.inputs", "jaxpne.limits", "jaxpne.bits", "jaxpne.task", "jaxpne.validate",
             "jaxpne.reduction", "jaxpne.shorten"),
    "search": ("jaxpne.search",),
    "frontend": ("jaxpne.pddl_*", "jaxpne.grounding", "jaxpne.grounding_adl", "jaxpne.ground_formulas", "jaxpne.bearing", "jaxpne.plans", "jaxpne.stats",
                 "jaxpne.export", "jaxpne.domains", "jaxpne.generators", "jaxpne.task_cache"),
    "kinematics": ("kinematics",),
    "planner": ("jaxpne.planner", "jaxpne.kinematic_reduction", "jaxpne.execute"),
    "apps": ("jaxpne.cli", "jaxpne.cli_args", "jaxpne.table", "jaxpne.report", "jaxpne.peers", "jaxpne.playback",
             "jaxpne.motion_plan", "jaxpne.localize_cli", "jaxpne.plan_cli", "jaxpne.cli_task", "jaxpne.sweep", "jaxpne.stochastic_cli", "jaxpne.tree_plot",
             "jaxpne.stochastic_table", "jaxpne.upf"),
}
# layer -> the layers it may import from (besides itself): downward only
MAY_IMPORT: dict[str, set[str]] = {
    "task": set(),
    "search": {"task"},
    "frontend": {"task"},
    "kinematics": set(),
    "planner": {"task", "search", "frontend", "kinematics"},
    "apps": {"task", "search", "frontend", "kinematics", "planner"},
}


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
    """The layer of the most specific pattern that covers ``module`` (``jaxpne`` alone is the package file)."""
    best, best_len = None, -1
    for layer, patterns in LAYERS.items():
        for pattern in patterns:
            covers = fnmatch.fnmatchcase(module, pattern) or (
                pattern != "jaxpne" and fnmatch.fnmatchcase(module, pattern + ".*"))
            if covers and len(pattern) > best_len:
                best, best_len = layer, len(pattern)
    return best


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
    assert "jaxpne.grounding" in imported_modules("jaxpne.bearing", files["jaxpne.bearing"], known)  # in a function
    assert "jaxpne.task" in imported_modules("jaxpne.bearing", files["jaxpne.bearing"], known)  # TYPE_CHECKING
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_every_module_has_a_layer(graph):
    missing = sorted(m for m in graph if layer_of(m) is None)
    assert not missing, f"give these modules a layer in tests/test_architecture.py and docs/architecture.md: {missing}"


def test_the_layers_themselves_form_no_cycle():
    assert set(MAY_IMPORT) == set(LAYERS)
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
    below_planner = {"task", "search", "frontend"}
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


OVER_400_FOR_NOW: set[str] = set()


def test_no_module_over_400_lines():
    long = {name: n for name, path in module_files().items()
            if (n := len(path.read_text().splitlines())) > 400 and name not in OVER_400_FOR_NOW}
    assert not long, f"modules over 400 lines: {long}"

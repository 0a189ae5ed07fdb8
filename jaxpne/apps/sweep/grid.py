"""Grid files: problems x settings x planners, expanded into cells with a stable key each.

A grid is a TOML (or YAML) file::

    timeout_s = 30                      # per run, whole process (killed beyond it)
    planners = ["paper", "fd-lama-first", "bfws"]

    [settings]                          # jaxpne flags; every list is one axis of the product
    max_nodes = [1000000]
    beta = [5]

    [[problems]]                        # PDDL files: a glob relative to the grid file
    set = "ipc"
    domain = "domain.pddl"              # per folder of the glob's matches
    glob = "../../../shared/benchmarks/*/*.pddl"

    [[problems]]                        # a generated bearing reading, b = 1..16
    set = "reach"
    reading = "reach"
    bearings = [1, 16]                  # [first, last], inclusive
    action_reduction = false

Settings apply to jaxpne planners only (peers have none), so a peer cell appears once per problem.
The cell key ``set/problem|planner|settings`` names a cell in the rows file: a finished key is never
run again.
"""

from __future__ import annotations

import glob
import itertools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from jaxpne.core.errors import PlanningInputError
from jaxpne.apps.sweep.planners import JAXPNE_SETTINGS, PEERS

GRID_KEYS = {"timeout_s", "planners", "settings", "problems", "description"}
PROBLEM_KEYS = {"set", "glob", "domain", "reading", "bearings", "action_reduction"}


@dataclass(frozen=True)
class ProblemSpec:
    """One planning problem: PDDL files, or a bearing reading generated in the worker."""

    set: str
    name: str  # unique within the set
    domain: str | None = None  # absolute paths for file problems
    problem: str | None = None
    reading: str | None = None
    bearings: int | None = None
    action_reduction: bool = False  # bearing readings only (jaxpne planners)

    @property
    def id(self) -> str:
        return f"{self.set}/{self.name}"


@dataclass(frozen=True)
class Cell:
    problem: ProblemSpec
    planner: str
    settings: tuple[tuple[str, object], ...] = ()  # sorted (flag, value) pairs; () for peers
    timeout_s: float = 30.0

    @property
    def settings_label(self) -> str:
        return ",".join(f"{k}={v}" for k, v in self.settings) or "-"

    @property
    def key(self) -> str:
        return f"{self.problem.id}|{self.planner}|{self.settings_label}"


@dataclass
class Grid:
    source: str
    timeout_s: float
    planners: list[str]
    settings: list[tuple[tuple[str, object], ...]]
    problems: list[ProblemSpec] = field(default_factory=list)

    def cells(self, planners: list[str] | None = None, sets: list[str] | None = None) -> list[Cell]:
        """Every cell, in grid order; ``planners`` / ``sets`` keep only those named."""
        chosen = self.planners if planners is None else planners
        for p in chosen:
            if p not in self.planners:
                raise PlanningInputError(f"--planners: {p!r} is not a planner of this grid "
                                         f"({', '.join(self.planners)})", self.source)
        names = {spec.set for spec in self.problems}
        for s in sets or ():
            if s not in names:
                raise PlanningInputError(f"--sets: {s!r} is not a problem set of this grid ({', '.join(sorted(names))})",
                                         self.source)
        out = []
        for spec in self.problems:
            if sets is not None and spec.set not in sets:
                continue
            for planner in chosen:
                combos = [()] if planner in PEERS else self.settings
                out += [Cell(spec, planner, s, self.timeout_s) for s in combos]
        return out


def _check_planner(name: str, source: str, where: str) -> None:
    if not isinstance(name, str) or not name or not all(ch.isalnum() or ch in "-_" for ch in name):
        raise PlanningInputError(f"{where}: planner name {name!r} must be a non-empty word "
                                 f"(peers: {', '.join(PEERS)}; any other name is a jaxpne --mode)", source)


def _read(path: Path) -> dict:
    if not path.is_file():
        raise PlanningInputError("no such grid file", str(path))
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise PlanningInputError(f"grid file is not UTF-8 text (byte {e.start})", str(path)) from None
    if path.suffix in (".yaml", ".yml"):
        import yaml

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            raise PlanningInputError(f"invalid YAML: {getattr(e, 'problem', e)}", str(path),
                                     mark.line + 1 if mark else None) from None
    else:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise PlanningInputError(f"invalid TOML: {e}", str(path)) from None
    if not isinstance(data, dict):
        raise PlanningInputError("a grid file must be a table of keys (timeout_s, planners, settings, problems)",
                                 str(path))
    return data


def _problems(entry: dict, base: Path, source: str, index: int) -> list[ProblemSpec]:
    where = f"problems[{index}]"
    unknown = set(entry) - PROBLEM_KEYS
    if unknown:
        raise PlanningInputError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} "
                                 f"(known: {', '.join(sorted(PROBLEM_KEYS))})", source)
    name = entry.get("set")
    if not isinstance(name, str) or not name:
        raise PlanningInputError(f"{where}: 'set' must name the problem set", source)
    if "reading" in entry:
        from jaxpne.problems.domains.readings import READINGS

        reading, span = entry["reading"], entry.get("bearings")
        if reading not in READINGS:
            raise PlanningInputError(f"{where}: unknown reading {reading!r} (known: {', '.join(READINGS)})", source)
        if not (isinstance(span, list) and len(span) == 2 and all(type(v) is int and v >= 1 for v in span)
                and span[0] <= span[1]):
            raise PlanningInputError(f"{where}: 'bearings' must be [first, last] with 1 <= first <= last, "
                                     f"got {span!r}", source)
        ar = entry.get("action_reduction", False)
        if not isinstance(ar, bool):
            raise PlanningInputError(f"{where}: 'action_reduction' must be true or false", source)
        return [ProblemSpec(name, f"b{b:02d}", reading=reading, bearings=b, action_reduction=ar)
                for b in range(span[0], span[1] + 1)]
    patterns, domain_name = entry.get("glob"), entry.get("domain", "domain.pddl")
    patterns = [patterns] if isinstance(patterns, str) else patterns
    if (not isinstance(patterns, list) or not patterns or not all(isinstance(p, str) for p in patterns)
            or not isinstance(domain_name, str)):
        raise PlanningInputError(f"{where}: give 'reading' + 'bearings', or 'glob' (+ 'domain')", source)
    matches = []
    for pattern in patterns:  # alternatives: the first that matches anything wins
        matches = sorted(p for p in map(Path, glob.glob(str(base / pattern))) if p.name != domain_name)
        if matches:
            break
    if not matches:
        raise PlanningInputError(f"{where}: glob {' or '.join(map(repr, patterns))} matches no problem file "
                                 f"below {base} (is ../shared/benchmarks there?)", source)
    out = []
    for prob in matches:
        domain = prob.parent / domain_name
        if not domain.is_file():
            raise PlanningInputError(f"{where}: no domain file {domain_name} beside {prob}", source)
        out.append(ProblemSpec(name, f"{prob.parent.name}/{prob.stem}", str(domain.resolve()), str(prob.resolve())))
    return out


def load_grid(path: str | Path) -> Grid:
    """Read and check a grid file; every error names the file and the key."""
    path = Path(path)
    source = str(path)
    data = _read(path)
    unknown = set(data) - GRID_KEYS
    if unknown:
        raise PlanningInputError(f"unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(GRID_KEYS))})",
                                 source)
    timeout = data.get("timeout_s", 30)
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float)) or not 0 < timeout < float("inf"):
        raise PlanningInputError(f"timeout_s must be a positive number of seconds, got {timeout!r}", source)
    planners = data.get("planners")
    if not isinstance(planners, list) or not planners:
        raise PlanningInputError("planners must be a non-empty list of planner names", source)
    for p in planners:
        _check_planner(p, source, "planners")
    settings = data.get("settings", {})
    if not isinstance(settings, dict):
        raise PlanningInputError("[settings] must be a table of jaxpne flags", source)
    axes = []
    for key, values in sorted(settings.items()):
        if key not in JAXPNE_SETTINGS:
            raise PlanningInputError(f"settings.{key}: unknown setting (known: {', '.join(sorted(JAXPNE_SETTINGS))})",
                                     source)
        values = values if isinstance(values, list) else [values]
        kind = JAXPNE_SETTINGS[key]
        for v in values:
            if not _fits(key, v, kind):
                raise PlanningInputError(f"settings.{key}: {v!r} is not a valid {kind.__name__} for this setting "
                                         "(in the bounds `jaxpne plan` accepts)", source)
        axes.append([(key, v) for v in values])
    combos = [tuple(c) for c in itertools.product(*axes)] if axes else [()]
    entries = data.get("problems")
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        raise PlanningInputError("give at least one [[problems]] table", source)
    problems = []
    for i, entry in enumerate(entries):
        problems += _problems(entry, path.parent, source, i)
    ids = [p.id for p in problems]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise PlanningInputError(f"problem(s) listed twice: {', '.join(dup[:5])}", source)
    return Grid(source, float(timeout), list(planners), combos, problems)


def _upper_bounds() -> dict:
    """The library's own bounds (what ``jaxpne plan`` would refuse), so a grid fails before it runs."""
    from jaxpne.search.config import MAX_BETA, MAX_C, MAX_KAPPA, MAX_NODES

    return {"beta": MAX_BETA, "c": MAX_C, "kappa": MAX_KAPPA, "max_nodes": MAX_NODES, "seed": 2**32 - 1}


def _fits(key: str, value, kind) -> bool:
    import math

    if kind is bool:
        return isinstance(value, bool)
    top = _upper_bounds().get(key, math.inf)
    low = 1 if key == "max_nodes" else 0
    if kind is int:
        return type(value) is int and low <= value <= top
    if kind is float:
        return (not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
                and 0 <= value <= top)
    return False

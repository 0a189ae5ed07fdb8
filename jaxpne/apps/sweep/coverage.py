"""The coverage gate's fixed sample and how one item of it is planned (``pytest -m coverage``).

The sample (``tests/data/coverage_sample.toml``) names two problems per domain of the ``../shared``
sets and b = 8 and 16 of every bearing reading; each item is planned by the command line itself
(``jaxpne plan ... --json``, in this process) with the sample's node limit, so the outcome depends on
the algorithm, not on the machine. ``scripts/record_coverage.py`` runs the same items and writes the
recorded values (``tests/data/coverage_recorded.json``) that ``tests/test_coverage_gate.py`` holds the
shipped algorithm to: every item solved, with D at most ``D_FACTOR`` times its recorded D.
"""

from __future__ import annotations

import contextlib
import io
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path

from jaxpne.core.errors import PlanningInputError

D_FACTOR = 1.5  # the gate fails an item whose tree grew beyond this factor of its recorded D
SAMPLE_KEYS = {"max_nodes", "sets", "readings"}


@dataclass(frozen=True)
class Item:
    """One planning problem of the sample: a problem file of a ../shared set, or a generated reading."""

    key: str  # "wide/grid/prob01" or "reading/free/b08": the name in the recorded file
    folder: str | None = None  # the ../shared set folder (benchmarks, benchmarks-wide, ...)
    problem: str | None = None  # "domain-folder/problem.pddl" inside it
    reading: str | None = None
    bearings: int | None = None


@dataclass(frozen=True)
class Sample:
    max_nodes: int
    items: tuple[Item, ...]
    folders: tuple[str, ...]  # every ../shared folder the sample reads
    not_grounded: dict  # (folder, domain folder) -> why jaxpne does not ground it yet (out of the sample)
    too_slow: dict  # (folder, domain folder) -> which of its problems ground but are left out, and why


def load_sample(path: str | Path) -> Sample:
    """Read and check the sample file; an error names the file and the key."""
    from jaxpne.problems.domains.readings import READINGS

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise PlanningInputError(f"cannot read the coverage sample: {e}", str(path)) from None
    unknown = set(data) - SAMPLE_KEYS
    if unknown:
        raise PlanningInputError(f"unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(SAMPLE_KEYS))})",
                                 str(path))
    limit = data.get("max_nodes")
    if type(limit) is not int or limit < 1:
        raise PlanningInputError(f"max_nodes must be a positive integer, got {limit!r}", str(path))
    items, folders, not_grounded, too_slow = [], [], {}, {}
    for name, entry in data.get("sets", {}).items():
        folder, problems, out = entry.get("folder"), entry.get("problems"), entry.get("not_grounded", {})
        if not isinstance(folder, str) or not isinstance(problems, list) or not all(isinstance(p, str) for p in problems):
            raise PlanningInputError(f"sets.{name}: give folder = \"...\" and problems = [\"domain/problem.pddl\", ...]",
                                     str(path))
        if not isinstance(out, dict) or not all(isinstance(v, str) and v for v in out.values()):
            raise PlanningInputError(f"sets.{name}.not_grounded: give domain = \"why it does not ground\"", str(path))
        if set(out) & {p.split("/")[0] for p in problems}:
            raise PlanningInputError(f"sets.{name}: a domain is both sampled and not grounded", str(path))
        slow = entry.get("too_slow", {})
        if not isinstance(slow, dict) or not all(isinstance(v, str) and v for v in slow.values()):
            raise PlanningInputError(f"sets.{name}.too_slow: give domain = \"what was measured\"", str(path))
        if set(slow) & set(out):
            raise PlanningInputError(f"sets.{name}: a domain is both too slow and not grounded", str(path))
        not_grounded |= {(folder, domain): why for domain, why in out.items()}
        too_slow |= {(folder, domain): why for domain, why in slow.items()}
        folders.append(folder)
        for p in problems:
            if p.count("/") != 1 or not p.endswith(".pddl"):
                raise PlanningInputError(f"sets.{name}: {p!r} is not \"domain-folder/problem.pddl\"", str(path))
            items.append(Item(f"{name}/{p.removesuffix('.pddl')}", folder=folder, problem=p))
    for reading, counts in data.get("readings", {}).items():
        if reading not in READINGS:
            raise PlanningInputError(f"readings.{reading}: unknown reading (known: {', '.join(READINGS)})", str(path))
        if not isinstance(counts, list) or not all(type(b) is int and b >= 1 for b in counts):
            raise PlanningInputError(f"readings.{reading}: give a list of bearing counts >= 1", str(path))
        items += [Item(f"reading/{reading}/b{b:02d}", reading=reading, bearings=b) for b in counts]
    keys = [i.key for i in items]
    if len(set(keys)) != len(keys):
        raise PlanningInputError("an item is named twice", str(path))
    return Sample(limit, tuple(items), tuple(folders), not_grounded, too_slow)


def item_files(item: Item, shared: Path, work: Path) -> tuple[Path, Path]:
    """(domain, problem) of ``item``: the set's files under ``shared``, or the reading written into ``work``."""
    if item.reading is not None:
        from jaxpne.problems.domains.readings import write_reading

        return write_reading(item.reading, item.bearings, work)
    problem = shared / item.folder / item.problem
    return problem.parent / "domain.pddl", problem


def plan_item(item: Item, shared: Path, work: Path, max_nodes: int, mode: str | None = None) -> dict:
    """Plan ``item`` with ``jaxpne plan --json`` (in this process) and the node limit; ``mode``
    ``None``: the command line's default. Returns solved, D, L, expansions and the search's reason.
    Readings are planned without action reduction, as everywhere else."""
    from jaxpne.cli import main
    from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK

    domain, problem = item_files(item, shared, work)
    argv = ["plan", str(domain), str(problem), "--json", "--max-nodes", str(max_nodes)]
    argv += ["--mode", mode] if mode is not None else []
    argv += ["--no-ar"] if item.reading is not None else []
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    if code not in (EXIT_OK, EXIT_NO_PLAN):
        raise RuntimeError(f"{item.key}: jaxpne plan exited {code}: {err.getvalue().strip()[-400:]}")
    try:
        data = json.loads(out.getvalue())
    except json.JSONDecodeError:  # "no plan" proved before the search (exit 3, no JSON)
        return {"solved": False, "D": None, "L": None, "expansions": None,
                "reason": (err.getvalue().strip().splitlines() or ["no plan"])[-1][:200]}
    return {"solved": bool(data["solved"]), "D": data["D"], "L": data["L"] if data["solved"] else None,
            "expansions": data.get("num_expansions"), "reason": data["reason"]}


def read_recorded(path: str | Path) -> dict:
    """The recorded file: ``{"mode", "max_nodes", "commit", "recorded_at", "results": {key: outcome}}``."""
    return json.loads(Path(path).read_text())


__all__ = ["D_FACTOR", "Item", "Sample", "item_files", "load_sample", "plan_item", "read_recorded"]

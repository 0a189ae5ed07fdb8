"""The paper's bearing-inspection task (Sec. II and IV) as PDDL, for any number of bearings ``b``.

The domain is a shipped file (``jaxpne/problems/domains/bearing-domain.pddl``, or ``bearing-domain-hi1.pddl``
where the human-inspection table holds one bearing at a time); the problem is generated:

* robots ``r1`` (small gripper, top grasp only) and ``r2`` (big gripper, top and side grasp);
* tables ``t1`` and ``t2`` with ``b`` spots each, named ``t1-s1 .. t1-sb`` and ``t2-s1 .. t2-sb``;
* cameras ``cam1`` and ``cam2``; bearings ``be1 .. beb``;
* default initial placement as in the paper's experiment: bearings alternate between the tables,
  ``be1`` on ``t1-s1``, ``be2`` on ``t2-s1``, ``be3`` on ``t1-s2``, ...;
* goal: for every bearing its four faces presented, placed for human inspection, discarded (6 b atoms).

Object names are part of the contract with the scene file ``kinematics/data/bearing_cell.toml``
(it names the same robots, cameras and places, and its tables' ``spot_names`` patterns give the spot
names of :func:`spot_name`; ``tests/test_bearing_domains.py`` checks both agree), so change them in
both places or not at all.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from jaxpne.core.task import Task

ROBOTS = {"r1": ("grasps-top",), "r2": ("grasps-top", "grasps-side")}
TABLES = ("t1", "t2")
CAMERAS = ("cam1", "cam2")
FACES = ("top", "bottom", "side1", "side2")
SUBGOALS_PER_BEARING = len(FACES) + 2

DOMAIN_FILES = {False: "bearing-domain.pddl", True: "bearing-domain-hi1.pddl"}  # by hi_capacity_one
# The readings of the task the command line offers, by name -> hi_capacity_one. ``cell``: what the
# shipped cell can hold at once (one bearing on the inspection place; a handover is one action with
# both grippers on the bearing and a discard takes the bearing off the cell on the belt, so those
# places never hold two), the default of ``--bearings B``. ``paper``: the paper's reading behind
# Table I (any number of bearings on the inspection table), kept for its reproduction.
READINGS = {"cell": True, "paper": False}
DEFAULT_READING = "cell"
TABLE_I_READING = "paper"
_SPOT = re.compile(r"^(?P<table>.+)-s(?P<k>\d+)$")
_PROBLEM = re.compile(r"^bearing-inspection-(?P<b>\d+)$")


def reading_capacity_one(reading: str) -> bool:
    """``hi_capacity_one`` of a reading name of :data:`READINGS` (``ValueError`` for another name)."""
    if reading not in READINGS:
        raise ValueError(f"unknown bearing reading {reading!r} (known: {', '.join(READINGS)})")
    return READINGS[reading]


def domain_path(hi_capacity_one: bool = False) -> Path:
    """Path of a shipped bearing-inspection domain file.

    ``hi_capacity_one``: the variant whose human-inspection table holds one bearing at a time
    (``bearing-domain-hi1.pddl``; how it differs from the default is tested in
    ``tests/test_bearing_domains.py``).
    """
    return Path(str(resources.files("jaxpne.problems.domains") / DOMAIN_FILES[bool(hi_capacity_one)]))


def domain_text(hi_capacity_one: bool = False) -> str:
    """The domain as PDDL text; ``hi_capacity_one``: the inspection table holds one bearing at a time."""
    return domain_path(hi_capacity_one).read_text()


def spot_name(table: str, k: int) -> str:
    """Name of spot ``k`` (1-based) of ``table``; the scene file names its spots the same way."""
    return f"{table}-s{k}"


def parse_spot(name: str) -> tuple[str, int] | None:
    """``"t1-s3"`` -> ``("t1", 3)``; ``None`` for a name that is not a spot name."""
    m = _SPOT.match(name.lower())
    return (m.group("table"), int(m.group("k"))) if m else None


def spots_per_table(object_names: Iterable[str], tables: Iterable[str] = TABLES) -> int:
    """The largest spot index among the spot names of ``tables`` in ``object_names`` (at least 1)."""
    tables = set(tables)
    indices = [spot[1] for name in object_names if (spot := parse_spot(name)) and spot[0] in tables]
    return max(indices, default=1)


def problem_name(num_bearings: int) -> str:
    """The PDDL name of the generated problem (what ``jaxpne plan --json`` reports as ``task``)."""
    return f"bearing-inspection-{num_bearings}"


def parse_problem_name(name: str) -> int | None:
    """``"bearing-inspection-2"`` -> ``2``; ``None`` for any other name."""
    m = _PROBLEM.match(name)
    return int(m.group("b")) if m else None


def default_placement(num_bearings: int) -> dict[str, str]:
    """Bearing -> spot: bearings alternate between the tables, filling spots from the first one."""
    placement = {}
    for i in range(num_bearings):
        table = TABLES[i % len(TABLES)]
        placement[f"be{i + 1}"] = spot_name(table, i // len(TABLES) + 1)
    return placement


@dataclass(frozen=True)
class BearingProblem:
    num_bearings: int
    placement: dict[str, str]
    hi_capacity_one: bool = False  # the inspection table holds one bearing at a time

    @property
    def bearings(self) -> list[str]:
        return [f"be{i + 1}" for i in range(self.num_bearings)]

    @property
    def spots(self) -> list[str]:
        return [spot_name(t, k + 1) for t in TABLES for k in range(self.num_bearings)]

    def goal_atoms(self) -> list[str]:
        atoms = []
        for be in self.bearings:
            atoms += [f"(presented {be} {f})" for f in FACES]
            atoms += [f"(placed-hi {be})", f"(discarded {be})"]
        return atoms

    def problem_text(self) -> str:
        occupied = set(self.placement.values())
        init = [f"({cap} {r})" for r, caps in ROBOTS.items() for cap in caps]
        init += [f"(free {r})" for r in ROBOTS]
        init += [f"(on {be} {sp})" for be, sp in self.placement.items()]
        init += [f"(clear {sp})" for sp in self.spots if sp not in occupied]
        if self.hi_capacity_one:
            init.append("(hi-clear)")
        return problem_pddl(problem_name(self.num_bearings), "bearing-inspection",
                            [("robot", ROBOTS), ("bearing", self.bearings), ("spot", self.spots), ("camera", CAMERAS)],
                            init, self.goal_atoms())


def problem_pddl(name: str, domain: str, objects, init, goal) -> str:
    """A problem file's text in the layout every bearing problem is written in: ``objects`` as
    ``(type, names)`` pairs, ``init`` and ``goal`` as atom strings."""
    lines = [f"(define (problem {name})", f"  (:domain {domain})", "  (:objects"]
    lines += [f"    {' '.join(names)} - {kind}" for kind, names in objects]
    lines[-1] += ")"
    lines += ["  (:init", *[f"    {a}" for a in init], "  )", "  (:goal (and", *[f"    {a}" for a in goal], "  )))"]
    return "\n".join(lines) + "\n"


def bearing_problem(num_bearings: int, placement: dict[str, str] | None = None,
                    hi_capacity_one: bool = False) -> BearingProblem:
    """The bearing task for ``num_bearings`` bearings (default placement unless one is given)."""
    if num_bearings < 1:
        raise ValueError(f"number of bearings must be >= 1, got {num_bearings}")
    placement = dict(placement or default_placement(num_bearings))
    problem = BearingProblem(num_bearings, placement, hi_capacity_one)
    spots = set(problem.spots)
    if sorted(placement) != sorted(problem.bearings):
        raise ValueError(f"placement must name every bearing be1..be{num_bearings} once: {placement}")
    for be, sp in placement.items():
        if sp not in spots:
            raise ValueError(f"placement of {be}: unknown spot {sp!r} (spots are {sorted(spots)})")
    if len(set(placement.values())) != len(placement):
        raise ValueError(f"placement puts two bearings on one spot: {placement}")
    return problem


def write_bearing_task(num_bearings: int, out_dir: str | Path, hi_capacity_one: bool = False) -> tuple[Path, Path]:
    """Write ``bearing-domain.pddl`` and ``bearing-b{B}.pddl`` into ``out_dir``; return both paths."""
    from jaxpne.core.inputs import OutputFiles

    out = Path(out_dir)
    suffix = "-hi1" if hi_capacity_one else ""
    domain = out / f"bearing-domain{suffix}.pddl"
    problem = out / f"bearing-b{num_bearings}{suffix}.pddl"
    with OutputFiles() as files:
        files.write_text(domain, domain_text(hi_capacity_one), "--out")
        files.write_text(problem, bearing_problem(num_bearings, hi_capacity_one=hi_capacity_one).problem_text(), "--out")
    return domain, problem


_TASKS: dict[tuple[int, bool], Task] = {}  # the default placement's tasks built in this process


def bearing_task(num_bearings: int, placement: dict[str, str] | None = None, hi_capacity_one: bool = False) -> Task:
    """The ground bearing task for ``num_bearings`` bearings (the shipped domain, a generated problem).

    With the default placement the task is built once per process (``jaxpne cell`` asks for it in
    its plan, motion and playback stages, half a second of parsing and grounding each time at b = 9);
    a :class:`Task` is never changed once built, so every caller may share it."""
    if placement is None:
        key = (num_bearings, hi_capacity_one)
        if key not in _TASKS:
            _TASKS[key] = _build_bearing_task(num_bearings, None, hi_capacity_one)
        return _TASKS[key]
    return _build_bearing_task(num_bearings, placement, hi_capacity_one)


def _build_bearing_task(num_bearings: int, placement: dict[str, str] | None, hi_capacity_one: bool) -> Task:
    import tempfile

    from jaxpne.pddl.grounding import load_task

    problem = bearing_problem(num_bearings, placement, hi_capacity_one)
    with tempfile.TemporaryDirectory(prefix="jaxpne-bearing-") as tmp:
        problem_file = Path(tmp) / f"bearing-b{num_bearings}.pddl"
        problem_file.write_text(problem.problem_text())
        task = load_task(domain_path(hi_capacity_one), problem_file)
    # The problem file was temporary: name what it was instead of a deleted path.
    variant = ", inspection table of capacity one" if hi_capacity_one else ""
    return replace(task, problem_file=f"<bearing task b={num_bearings}{variant}, jaxpne.problems.bearing>")

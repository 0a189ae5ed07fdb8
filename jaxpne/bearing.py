"""The paper's bearing-inspection task (Sec. II and IV) as PDDL, for any number of bearings ``b``.

The domain is a fixed file (``jaxpne/domains/bearing-domain.pddl``); the problem is generated:

* robots ``r1`` (small gripper, top grasp only) and ``r2`` (big gripper, top and side grasp);
* tables ``t1`` and ``t2`` with ``b`` spots each, named ``t1-s1 .. t1-sb`` and ``t2-s1 .. t2-sb``;
* cameras ``cam1`` and ``cam2``; bearings ``be1 .. beb``;
* default initial placement as in the paper's experiment: bearings alternate between the tables,
  ``be1`` on ``t1-s1``, ``be2`` on ``t2-s1``, ``be3`` on ``t1-s2``, ...;
* goal: for every bearing its four faces presented, placed for human inspection, discarded (6 b atoms).

Object names are part of the contract with ``kinematics/`` (the scene names the same spots, cameras
and robots), so change them in both places or not at all.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

ROBOTS = {"r1": ("grasps-top",), "r2": ("grasps-top", "grasps-side")}
TABLES = ("t1", "t2")
CAMERAS = ("cam1", "cam2")
FACES = ("top", "bottom", "side1", "side2")
SUBGOALS_PER_BEARING = len(FACES) + 2


def domain_path() -> Path:
    """Path of the shipped bearing-inspection domain file."""
    return Path(str(resources.files("jaxpne") / "domains" / "bearing-domain.pddl"))


# The capacity-one reading of the human-inspection table: (anchor in the shipped domain, replacement).
# Each anchor must occur exactly as often as given, so a change of the domain file cannot silently
# leave the variant half-applied.
_HI_CAPACITY_ONE_EDITS = (
    ("    (on-hi ?b - bearing)", "    (hi-clear)                              ; human-inspection table is empty\n"
     "    (on-hi ?b - bearing)", 1),
    ("(and (holding-top ?r ?b)\n                       (presented", "(and (holding-top ?r ?b) (hi-clear)\n"
     "                       (presented", 1),
    ("(and (holding-side ?r ?b)\n                       (presented", "(and (holding-side ?r ?b) (hi-clear)\n"
     "                       (presented", 1),
    ("(placed-hi ?b) (free ?r) (not", "(placed-hi ?b) (free ?r) (not (hi-clear)) (not", 2),
    ("(not (free ?r)) (not (on-hi ?b))", "(hi-clear) (not (free ?r)) (not (on-hi ?b))", 2),
)


def domain_text(hi_capacity_one: bool = False) -> str:
    """The domain as PDDL text; ``hi_capacity_one``: the inspection table holds one bearing at a time."""
    text = domain_path().read_text()
    if hi_capacity_one:
        for anchor, replacement, count in _HI_CAPACITY_ONE_EDITS:
            if text.count(anchor) != count:
                raise AssertionError(f"bearing domain changed: {anchor!r} occurs {text.count(anchor)} times, "
                                     f"expected {count}")
            text = text.replace(anchor, replacement)
    return text


def spot_name(table: str, k: int) -> str:
    """Name of spot ``k`` (1-based) of ``table``."""
    return f"{table}-s{k}"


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
        lines = [
            f"(define (problem bearing-inspection-{self.num_bearings})",
            "  (:domain bearing-inspection)",
            "  (:objects",
            f"    {' '.join(ROBOTS)} - robot",
            f"    {' '.join(self.bearings)} - bearing",
            f"    {' '.join(self.spots)} - spot",
            f"    {' '.join(CAMERAS)} - camera)",
            "  (:init",
            *[f"    {a}" for a in init],
            "  )",
            "  (:goal (and",
            *[f"    {a}" for a in self.goal_atoms()],
            "  )))",
        ]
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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    suffix = "-hi1" if hi_capacity_one else ""
    domain = out / f"bearing-domain{suffix}.pddl"
    problem = out / f"bearing-b{num_bearings}{suffix}.pddl"
    domain.write_text(domain_text(hi_capacity_one))
    problem.write_text(bearing_problem(num_bearings, hi_capacity_one=hi_capacity_one).problem_text())
    return domain, problem


def bearing_task(num_bearings: int, placement: dict[str, str] | None = None, hi_capacity_one: bool = False):
    """The ground bearing task (a :class:`jaxpne.task.Task`) for ``num_bearings`` bearings."""
    import tempfile

    from jaxpne.grounding import load_task

    bearing_problem(num_bearings, placement, hi_capacity_one)  # argument checks before any file is written
    with tempfile.TemporaryDirectory(prefix="jaxpne-bearing-") as tmp:
        domain, problem = write_bearing_task(num_bearings, tmp, hi_capacity_one)
        if placement is not None:
            problem.write_text(bearing_problem(num_bearings, placement, hi_capacity_one).problem_text())
        task = load_task(domain_path() if not hi_capacity_one else domain, problem)
    # The problem file was temporary: name what it was instead of a deleted path.
    if not hi_capacity_one:
        return replace(task, problem_file=f"<bearing task b={num_bearings}, jaxpne.bearing>")
    label = "<bearing task b={}, inspection table of capacity one, jaxpne.bearing>".format(num_bearings)
    return replace(task, domain_file=label, problem_file=label)

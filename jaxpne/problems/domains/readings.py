"""Further readings of the paper's bearing task, each a domain file beside ``bearing-domain.pddl`` and a
problem generator for any number of bearings ``b``. They are planned WITHOUT action reduction.

Each reading changes one thing of the default domain that the paper's text leaves open or states
only in words (docs/bearing-domain.md, "Further readings"):

* ``reach``: Sec. IV says "the bearings can only be placed on a table reachable by one of the two
  robots" and "each of the two inspection cameras can only be reached by one of the robots". The
  reachability that action reduction finds from IK is written as static facts: r1 reaches table t1,
  camera cam1 and the conveyor; r2 reaches table t2, camera cam2 and the human-inspection table;
  both reach the handover pose (as in the shipped cell, docs/kinematics.md).
* ``one-camera``: the ``reach`` domain in a cell with a single inspection camera, reached by r2 only
  (the robot that can grasp both ways, so it can show every face; r1 must hand each bearing over).
* ``return``: after human inspection a bearing goes back to its own slot before the conveyor
  takes it (the default domain plus ``return-top`` / ``return-side`` and ``(returned ?b)``).
* ``hi1``: the inspection table of capacity one (``bearing-domain-hi1.pddl``, shipped with
  :mod:`jaxpne.problems.bearing`); this module only names it so sweeps can use it.

Object names, the initial placement and the goal (6 b sub-goals) are those of :mod:`jaxpne.problems.bearing`.

Two readings with FREE placement (``bearing-free-domain.pddl``, ``bearing-turn-domain.pddl``) replace the
spots and the inspection table by places of one type: the b spots of each table, the handover stand
``ho`` and the human-inspection place ``hi``, each holding one bearing. A robot puts the bearing it
holds on any clear place it reaches, so the branching grows with b x places:

* ``free``: Sec. II and IV as written; a handover goes through the stand (put down, picked up by the
  other robot with either grasp). r1 reaches t1, cam1, the conveyor and the stand; r2 reaches t2,
  cam2, the inspection place and the stand.
* ``turn``: ``free`` plus a turning station ``tu`` (both robots reach it) and cameras that look from
  below: the top face can be shown only after the bearing was turned over (put on the station,
  clamp, turn, unclamp, pick up: five steps that reach no sub-goal).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from jaxpne.problems.bearing import CAMERAS, ROBOTS, TABLES, bearing_problem, problem_pddl

# reading -> domain file shipped in jaxpne/problems/domains
READING_DOMAINS = {
    "default": "bearing-domain.pddl",
    "hi1": "bearing-domain-hi1.pddl",
    "reach": "bearing-reach-domain.pddl",
    "one-camera": "bearing-reach-domain.pddl",
    "return": "bearing-return-domain.pddl",
    "free": "bearing-free-domain.pddl",
    "turn": "bearing-turn-domain.pddl",
}
READINGS = tuple(READING_DOMAINS)
FREE_PLACEMENT = ("free", "turn")  # readings whose places are not bound to bearings

# The places of the free-placement readings besides the table spots, and who reaches what there.
HANDOVER_STAND, INSPECTION_PLACE, TURNING_STATION = "ho", "hi", "tu"
FREE_REACH_PLACES = {"r1": ("t1", HANDOVER_STAND), "r2": ("t2", HANDOVER_STAND, INSPECTION_PLACE)}

# Who reaches what in the reach readings (static facts of the problem).
REACH_TABLE = {"r1": "t1", "r2": "t2"}
REACH_CAMERA = {"r1": "cam1", "r2": "cam2"}
REACH_HI = ("r2",)
REACH_CONVEYOR = ("r1",)
ONE_CAMERA = {"cam1": ("r2",)}  # the single camera and the robots that reach it


def _check(reading: str, num_bearings: int) -> None:
    if reading not in READING_DOMAINS:
        raise ValueError(f"unknown bearing reading {reading!r} (known: {', '.join(READINGS)})")
    if not isinstance(num_bearings, int) or num_bearings < 1:
        raise ValueError(f"number of bearings must be an integer >= 1, got {num_bearings!r}")


def reading_domain_text(reading: str) -> str:
    """The PDDL domain of ``reading``."""
    _check(reading, 1)
    return (resources.files("jaxpne.problems.domains") / READING_DOMAINS[reading]).read_text()


def reading_problem_text(reading: str, num_bearings: int) -> str:
    """The PDDL problem of ``reading`` for ``num_bearings`` bearings (default placement)."""
    _check(reading, num_bearings)
    if reading in FREE_PLACEMENT:
        return _free_problem_text(reading, num_bearings)
    base = bearing_problem(num_bearings, hi_capacity_one=(reading == "hi1"))
    text = base.problem_text()
    if reading in ("default", "hi1"):
        return text
    extra, cameras = [], CAMERAS
    if reading in ("reach", "one-camera"):
        for robot, table in REACH_TABLE.items():
            extra += [f"(reaches-spot {robot} {sp})" for sp in base.spots if sp.startswith(table + "-")]
        if reading == "reach":
            extra += [f"(reaches-camera {r} {c})" for r, c in REACH_CAMERA.items()]
        else:
            cameras = tuple(ONE_CAMERA)
            extra += [f"(reaches-camera {r} {c})" for c, robots in ONE_CAMERA.items() for r in robots]
        extra += [f"(reaches-hi {r})" for r in REACH_HI] + [f"(reaches-conveyor {r})" for r in REACH_CONVEYOR]
    else:  # return
        extra += [f"(home {be} {sp})" for be, sp in base.placement.items()]
    domain = {"reach": "bearing-inspection-reach", "one-camera": "bearing-inspection-reach",
              "return": "bearing-inspection-return"}[reading]
    text = text.replace("(:domain bearing-inspection)", f"(:domain {domain})")
    text = text.replace(f"(define (problem bearing-inspection-{num_bearings})",
                        f"(define (problem bearing-{reading}-{num_bearings})")
    text = text.replace(f"    {' '.join(CAMERAS)} - camera)", f"    {' '.join(cameras)} - camera)")
    return text.replace("  (:init\n", "  (:init\n" + "".join(f"    {a}\n" for a in extra), 1)


def _free_problem_text(reading: str, num_bearings: int) -> str:
    """The problem of a free-placement reading: the default's bearings, spots and initial placement
    (b spots per table, bearings alternating between the tables), the other places, static reach."""
    base = bearing_problem(num_bearings)
    extra_places = [HANDOVER_STAND, INSPECTION_PLACE] + ([TURNING_STATION] if reading == "turn" else [])
    places = base.spots + extra_places
    storage = base.spots + [HANDOVER_STAND] + ([TURNING_STATION] if reading == "turn" else [])
    occupied = set(base.placement.values())
    init = [f"({cap} {r})" for r, caps in ROBOTS.items() for cap in caps]
    init += [f"(free {r})" for r in ROBOTS]
    for robot, reached in FREE_REACH_PLACES.items():
        for where in reached:
            init += [f"(reaches-place {robot} {p})" for p in places if p == where or p.startswith(where + "-")]
        if reading == "turn":  # the turning station stands between the robots
            init.append(f"(reaches-place {robot} {TURNING_STATION})")
    init += [f"(reaches-camera {r} {c})" for r, c in REACH_CAMERA.items()]
    init += [f"(reaches-conveyor {r})" for r in REACH_CONVEYOR]
    init += [f"(storage {p})" for p in storage] + [f"(inspection-place {INSPECTION_PLACE})"]
    init += [f"(on {be} {sp})" for be, sp in base.placement.items()]
    init += [f"(clear {p})" for p in places if p not in occupied]
    if reading == "turn":
        init.append(f"(turner {TURNING_STATION})")
        init += [f"(upright {be})" for be in base.bearings] + [f"(unclamped {be})" for be in base.bearings]
    return problem_pddl(f"bearing-{reading}-{num_bearings}", f"bearing-inspection-{reading}",
                        [("robot", ROBOTS), ("bearing", base.bearings), ("place", places), ("camera", CAMERAS)],
                        init, base.goal_atoms())


def write_reading(reading: str, num_bearings: int, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``bearing-{reading}-domain.pddl`` and ``bearing-{reading}-b{B}.pddl``; return both paths."""
    _check(reading, num_bearings)
    from jaxpne.core.inputs import OutputFiles

    out = Path(out_dir)
    domain, problem = out / f"bearing-{reading}-domain.pddl", out / f"bearing-{reading}-b{num_bearings}.pddl"
    with OutputFiles() as files:
        files.write_text(domain, reading_domain_text(reading), "--out")
        files.write_text(problem, reading_problem_text(reading, num_bearings), "--out")
    return domain, problem


__all__ = ["FREE_PLACEMENT", "READINGS", "reading_domain_text", "reading_problem_text", "write_reading", "ROBOTS", "TABLES"]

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
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from jaxpne.problems.bearing import CAMERAS, ROBOTS, TABLES, bearing_problem

# reading -> domain file shipped in jaxpne/problems/domains
READING_DOMAINS = {
    "default": "bearing-domain.pddl",
    "hi1": "bearing-domain-hi1.pddl",
    "reach": "bearing-reach-domain.pddl",
    "one-camera": "bearing-reach-domain.pddl",
    "return": "bearing-return-domain.pddl",
}
READINGS = tuple(READING_DOMAINS)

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


__all__ = ["READINGS", "reading_domain_text", "reading_problem_text", "write_reading", "ROBOTS", "TABLES"]

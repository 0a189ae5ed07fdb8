"""Visitall: a robot on a grid must visit every cell (the IPC "full" variant).

Sizes: ``width`` and ``height`` (1+, at least two cells). Cells are 4-connected both ways; the robot
starts on a random cell, which counts as visited.
"""

from __future__ import annotations

from jaxpne.problems.generators.instance import check_size, problem_text, rng_for

DOMAIN = """\
(define (domain visitall)
  (:requirements :strips :typing)
  (:types place)
  (:predicates (connected ?x - place ?y - place)
               (at-robot ?x - place)
               (visited ?x - place))
  (:action move
    :parameters (?from - place ?to - place)
    :precondition (and (at-robot ?from) (connected ?from ?to))
    :effect (and (at-robot ?to) (not (at-robot ?from)) (visited ?to))))
"""

SIZES = {"width": 3, "height": 3}


def cell(x: int, y: int) -> str:
    return f"cell-{x}-{y}"


def problem(width: int = 3, height: int = 3, seed: int = 0) -> str:
    check_size("width", width, 1, 200)
    check_size("height", height, 1, 200)
    if width * height < 2:
        from jaxpne.core.errors import PlanningInputError

        raise PlanningInputError("sizes width x height must give at least 2 cells, got 1 x 1")
    rng = rng_for(seed)
    cells = [cell(x, y) for y in range(height) for x in range(width)]
    start = rng.choice(cells)
    init = [f"(at-robot {start})", f"(visited {start})"]
    for y in range(height):
        for x in range(width):
            for nx, ny in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
                if 0 <= nx < width and 0 <= ny < height:
                    init.append(f"(connected {cell(x, y)} {cell(nx, ny)})")
    goal = [f"(visited {c})" for c in cells]
    return problem_text(f"visitall-{width}x{height}-s{seed}", "visitall", {"place": cells}, init, goal)

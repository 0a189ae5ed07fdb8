"""What every generator shares: checked sizes, a seeded random source and the problem's PDDL layout."""

from __future__ import annotations

import random

from jaxpne.core.errors import PlanningInputError


def check_size(name: str, value, minimum: int, maximum: int = 10_000) -> int:
    """``value`` as an int in ``[minimum, maximum]``, else a :class:`PlanningInputError` naming ``name``.

    The upper bound keeps a mistyped size from writing a file of gigabytes.
    """
    if isinstance(value, bool) or not isinstance(value, int):
        raise PlanningInputError(f"size {name} must be an integer, got {value!r}")
    if not minimum <= value <= maximum:
        raise PlanningInputError(f"size {name} must be in [{minimum}, {maximum}], got {value}")
    return value


def rng_for(seed) -> random.Random:
    """Python's Mersenne Twister: the same seed gives the same instance on every platform."""
    check_size("seed", seed, 0, 2**32 - 1)
    return random.Random(seed)


def problem_text(name: str, domain: str, objects: dict[str, list[str]], init: list[str],
                 goal: list[str]) -> str:
    """A typed STRIPS problem, one object type and one atom per line (diffs stay readable)."""
    lines = [f"(define (problem {name})", f"  (:domain {domain})", "  (:objects"]
    lines += [f"    {' '.join(names)} - {kind}" for kind, names in objects.items() if names]
    lines += ["  )", "  (:init"]
    lines += [f"    {atom}" for atom in init]
    lines += ["  )", "  (:goal (and"]
    lines += [f"    {atom}" for atom in goal]
    lines += ["  ))", ")"]
    return "\n".join(lines) + "\n"

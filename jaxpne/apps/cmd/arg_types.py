"""Checked command-line values: argparse ``type=`` functions and the checks that need a file first.

A bad value is refused by argparse (exit code 2, ``argument --beta: ...``) before any work starts;
the bounds are the library's (:mod:`jaxpne.search.config`, the scene's spots per table), so the
command line and the Python API refuse the same things.
"""

from __future__ import annotations

import argparse
import math

from jaxpne.core.errors import PlanningInputError
from jaxpne.search.config import MAX_BETA, MAX_C, MAX_KAPPA, MAX_NODES

# The generated PDDL (``jaxpne bearings`` / ``ground --bearings``) has no scene to bound it; its
# grounding grows with b**2, and beyond this it takes minutes.
MAX_PDDL_BEARINGS = 200
MAX_BRANCHING_STATES = 10**7
MAX_FPS = 240
MAX_GROUND_ACTIONS_LIMIT = 10**9


def integer(lo: int, hi: int | None = None, what: str = "an integer"):
    """``type=`` for an integer in ``[lo, hi]``."""
    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if value < lo or (hi is not None and value > hi):
            bound = f"from {lo:,} to {hi:,}" if hi is not None else f">= {lo:,}"
            raise argparse.ArgumentTypeError(f"must be {what} {bound}, got {text}")
        return value
    return parse


def real(lo: float, hi: float):
    """``type=`` for a finite number in ``[lo, hi]`` (``nan`` and ``inf`` refused)."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text}")
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo:g} to {hi:g}, got {text}")
        return value
    return parse


beta = integer(0, MAX_BETA)
max_nodes = integer(1, MAX_NODES)
seed = integer(0, 2**32 - 1)
c = real(0.0, MAX_C)
kappa = real(0.0, MAX_KAPPA)
bearings = integer(1, None, "a bearing count")  # the upper bound comes from the scene: check_bearings
pddl_bearings = integer(1, MAX_PDDL_BEARINGS, "a bearing count")
branching_states = integer(0, MAX_BRANCHING_STATES)
fps = integer(1, MAX_FPS)
ground_actions = integer(1, MAX_GROUND_ACTIONS_LIMIT)


def load_scene_checked(path):
    """The scene of ``--scene`` (the shipped cell for ``None``); a broken file exits 2 naming it."""
    from kinematics.cell.scene import SceneError, load_scene

    try:
        return load_scene(path)
    except SceneError as err:
        raise PlanningInputError(f"--scene: {err.detail}", err.file) from None


def check_bearings(num_bearings: int | None, scene, parameter: str = "--bearings") -> None:
    """A bearing count the scene holds (spots per table that fit on every table)."""
    from kinematics.cell.scene import max_bearings

    if num_bearings is None:
        return
    limit = max_bearings(scene)
    if num_bearings > limit:
        raise PlanningInputError(
            f"{num_bearings} bearings do not fit: scene {scene.name} holds at most {limit} (spots per table "
            f"that fit on its tables); give another --scene for more", parameter)

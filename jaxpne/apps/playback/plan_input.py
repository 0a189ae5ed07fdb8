"""What the playback replays: a plan from ``jaxpne plan --json`` output or an IPC plan file.

The file is read by the one plan reader, :mod:`jaxpne.core.plans` (IPC, or JSON with action names).
The bearing count comes from the JSON
(``num_subgoals`` = 6 b, or a task name like ``bearing-inspection-2``) or from ``--bearings``; where
both are given they must agree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from jaxpne.problems.bearing import SUBGOALS_PER_BEARING, parse_problem_name
from jaxpne.core.errors import PlanningInputError, quote
from jaxpne.core.inputs import read_input_text
from jaxpne.core.plans import parse_plan_text, plan_indices, plan_json
from jaxpne.core.task import Task
from jaxpne.core.validate import validate_plan


@dataclass(frozen=True)
class LoadedPlan:
    names: tuple[str, ...]  # canonical ground-action names
    num_bearings: int
    source: str


def _bearings_from_json(data: dict, source: str) -> int | None:
    found = []
    if isinstance(data.get("num_subgoals"), int):
        n = data["num_subgoals"]
        if n % SUBGOALS_PER_BEARING or n <= 0:
            raise PlanningInputError(f"num_subgoals = {n} is not 6 b: not a bearing-inspection plan", source)
        found.append(n // SUBGOALS_PER_BEARING)
    if isinstance(data.get("task"), str):
        b = parse_problem_name(data["task"])
        if b is None:
            raise PlanningInputError(f"task {quote(str(data['task']))} is not a bearing-inspection task", source)
        found.append(b)
    if len(set(found)) > 1:
        raise PlanningInputError(f"num_subgoals and task disagree on the bearing count ({found})", source)
    return found[0] if found else None


def parse_plan(text: str, num_bearings: int | None = None, source: str = "<plan>",
               max_bearings: int | None = None) -> LoadedPlan:
    """The plan in ``text``; ``max_bearings``: refuse a bearing count above it (the scene's spots)."""
    data = plan_json(text, source)
    from_file = _bearings_from_json(data, source) if isinstance(data, dict) else None
    if from_file is not None and num_bearings is not None and from_file != num_bearings:
        raise PlanningInputError(f"the plan is for b = {from_file} bearings, --bearings says {num_bearings}", source)
    b = num_bearings if num_bearings is not None else from_file
    if b is None:
        raise PlanningInputError("cannot tell the number of bearings: give --bearings B", source)
    if b < 1:
        raise PlanningInputError(f"number of bearings must be >= 1, got {b}", source)
    if max_bearings is not None and b > max_bearings:
        raise PlanningInputError(f"the plan is for b = {b} bearings, but the scene holds at most {max_bearings}",
                                 source)
    steps = [name for name, _ in parse_plan_text(text, source, data)]
    if not steps:
        raise PlanningInputError("the plan has no steps", source)
    return LoadedPlan(tuple(steps), b, source)


def load_plan(path: str | Path, num_bearings: int | None = None, max_bearings: int | None = None) -> LoadedPlan:
    """Read a plan file (``-``: standard input); errors name the file."""
    text, source = read_input_text(path, "plan file")
    return parse_plan(text, num_bearings, source, max_bearings)


def valid_plan_indices(task: Task, names, source: str = "<plan>") -> list[int]:
    """Ground-action indices of a plan that solves ``task``; ``PlanningInputError`` otherwise.

    The playback's one check of the plan it is given (a file, or names from a caller): a plan found
    by ``jaxpne plan`` was validated by the search already, but the file may have been edited since.
    """
    indices = plan_indices(task, names, source)
    result = validate_plan(task, indices)
    if not result.ok:
        raise PlanningInputError(f"not a valid plan of {task.name}: {result.message}", source)
    return indices


def initial_spots(task: Task) -> dict[str, str]:
    """bearing -> spot from the task's initial ``(on be s)`` atoms."""
    out = {}
    for atom in task.state_atoms(task.init):
        parts = atom.strip("()").split()
        if parts[0] == "on" and len(parts) == 3:
            out[parts[1]] = parts[2]
    return out

"""What the playback replays: a plan from ``jaxpne plan --json`` output or an IPC plan file.

JSON: ``jaxpne plan --json`` output (``plan`` holds the action names; older output with ``plan`` as
action indices of the bearing task is read too), or any object / list with ``plan`` as action strings. The bearing count comes from the JSON
(``num_subgoals`` = 6 b, or a task name like ``bearing-inspection-2``) or from ``--bearings``; where
both are given they must agree.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from jaxpne.bearing import SUBGOALS_PER_BEARING, parse_problem_name
from jaxpne.errors import PlanningInputError, quote, shorten
from jaxpne.inputs import read_input_text
from jaxpne.plans import parse_plan_text
from jaxpne.task import Task, canonical_action_name
from jaxpne.validate import validate_plan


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


def _json_steps(data: dict, source: str) -> list[str] | list[int]:
    """Action names, or action indices (``jaxpne plan --json`` writes both: indices in ``plan``)."""
    if data.get("solved") is False:
        raise PlanningInputError(f"the file holds no plan (solved: false, reason: {data.get('reason')})", source)
    for key in ("plan", "plan_names"):
        steps = data.get(key)
        if isinstance(steps, list) and all(isinstance(s, str) for s in steps):
            return [canonical_action_name(s) for s in steps]
    steps = data.get("plan")
    if isinstance(steps, list) and all(isinstance(s, int) and not isinstance(s, bool) for s in steps):
        return steps
    raise PlanningInputError('JSON plan needs "plan_names" or "plan": a list of action strings or indices', source)


def parse_plan(text: str, num_bearings: int | None = None, source: str = "<plan>",
               max_bearings: int | None = None) -> LoadedPlan:
    """The plan in ``text``; ``max_bearings``: refuse a bearing count above it (the scene's spots)."""
    from_file = None
    if text.lstrip().startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise PlanningInputError(f"invalid JSON plan: {e.msg}", source, e.lineno, e.colno) from None
        if not isinstance(data, list) or not all(isinstance(s, str) for s in data):
            raise PlanningInputError("a JSON list plan must hold action strings", source)
        steps = [canonical_action_name(s) for s in data]
    elif text.lstrip().startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise PlanningInputError(f"invalid JSON plan: {e.msg}", source, e.lineno, e.colno) from None
        steps = _json_steps(data, source)
        from_file = _bearings_from_json(data, source)
    else:
        steps = [name for name, _ in parse_plan_text(text, source)]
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
    if not steps:
        raise PlanningInputError("the plan has no steps", source)
    if isinstance(steps[0], int):
        from jaxpne.bearing import bearing_task

        names = bearing_task(b).action_names
        bad = [i for i in steps if not 0 <= i < len(names)]
        if bad:
            raise PlanningInputError(f"action index {bad[0]} is out of range for b = {b} ({len(names)} actions)", source)
        steps = [names[i] for i in steps]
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
    indices = []
    for step, name in enumerate(names, start=1):
        try:
            indices.append(task.action_index(name))
        except KeyError:
            raise PlanningInputError(f"step {step}: {shorten(name)} is not a ground action of {task.name}", source) from None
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

"""Plans: IPC plan files and JSON in and out (the validator is :mod:`jaxpne.validate`).

IPC format: one ground action per line, ``(pick-top r1 be1 t1-s1)``, comments after ``;``, and a
closing ``; cost = L (unit cost)`` line (``; cost = C (general cost)`` with action costs). JSON: ``{"plan": ["(pick-top r1 be1 t1-s1)", ...], ...}``
(``jaxpne plan --json`` output is accepted as is: its ``plan`` holds the action names; output of
older versions, with indices in ``plan``, is read from its ``plan_names``).
"""

from __future__ import annotations

import json
from pathlib import Path

from jaxpne.errors import PlanningInputError
from jaxpne.inputs import read_input_text
from jaxpne.task import Task, canonical_action_name, cost_value


def format_ipc(task: Task, plan: list[int]) -> str:
    """The IPC plan file; its last line is the cost the IPC tools read (``general cost`` with action
    costs: the sum of the plan's action costs)."""
    lines = [task.action_names[a] for a in plan]
    if task.has_costs:
        lines.append(f"; cost = {cost_value(task.plan_cost(plan))} (general cost)")
    else:
        lines.append(f"; cost = {len(plan)} (unit cost)")
    return "\n".join(lines) + "\n"


def _is_names(steps) -> bool:
    return isinstance(steps, list) and all(isinstance(s, str) for s in steps)


def json_plan_steps(data, source: str) -> list[str]:
    """The action names of a JSON plan: a list of strings, or an object with ``plan`` (or ``plan_names``)."""
    if _is_names(data):
        return data
    if not isinstance(data, dict):
        raise PlanningInputError('JSON plan must be a list of action strings or {"plan": [...]}', source)
    if data.get("solved") is False:
        raise PlanningInputError(f"the file holds no plan (solved: false, reason: {data.get('reason')})", source)
    for key in ("plan", "plan_names"):
        if _is_names(data.get(key)):
            return data[key]
    if isinstance(data.get("plan"), list) and data["plan"]:
        raise PlanningInputError('JSON "plan" holds no action names (ground-action indices depend on the '
                                 'grounding; write names, as jaxpne plan --json does)', source)
    raise PlanningInputError('JSON plan must be a list of action strings or {"plan": [...]}', source)


def parse_plan_text(text: str, source: str = "<plan>") -> list[tuple[str, int]]:
    """Plan text (IPC or JSON) -> ``[(canonical action name, line number), ...]``."""
    stripped = text.lstrip()
    if stripped.startswith("{") or stripped.startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise PlanningInputError(f"invalid JSON plan: {e.msg}", source, e.lineno, e.colno) from None
        steps = json_plan_steps(data, source)
        return [(canonical_action_name(s), None) for s in steps]
    out = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        if not (line.startswith("(") and line.endswith(")")) or line.count("(") != 1:
            raise PlanningInputError(f"not a ground action: {raw.strip()!r} (expected '(name arg ...)')",
                                     source, lineno)
        out.append((canonical_action_name(line), lineno))
    return out


def read_plan(task: Task, path: str | Path) -> list[int]:
    """Read a plan file and map its steps to ground-action indices of ``task``."""
    text, source = read_input_text(path, "plan file")
    steps = parse_plan_text(text, source)
    plan = []
    for step, (name, lineno) in enumerate(steps, start=1):
        try:
            plan.append(task.action_index(name))
        except KeyError:
            where = f"line {lineno}" if lineno else f"step {step}"
            raise PlanningInputError(
                f"{where}: {name} is not a ground action of {task.name} (unknown action or objects, "
                "or never applicable in a relaxed-reachable state)", source, lineno) from None
    return plan

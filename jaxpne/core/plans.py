"""Plans: IPC plan files and JSON in and out (the validator is :mod:`jaxpne.core.validate`).

IPC format: one ground action per line, ``(pick-top r1 be1 t1-s1)``, comments after ``;``, and a
closing ``; cost = L (unit cost)`` line (``; cost = C (general cost)`` with action costs). JSON: ``{"plan": ["(pick-top r1 be1 t1-s1)", ...], ...}``
(``jaxpne plan --json`` output is accepted as is: its ``plan`` holds the action names; output of
older versions, with indices in ``plan``, is read from its ``plan_names``).
"""

from __future__ import annotations

import json
from pathlib import Path

from jaxpne.core.errors import PlanningInputError, quote, shorten
from jaxpne.core.inputs import read_input_text
from jaxpne.core.task import Task, canonical_action_name, cost_value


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


def plan_json(text: str, source: str = "<plan>"):
    """The JSON value of a JSON plan file, ``None`` if ``text`` is an IPC plan."""
    stripped = text.lstrip()
    if not (stripped.startswith("{") or stripped.startswith("[")):
        return None
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise PlanningInputError(f"invalid JSON plan: {e.msg}", source, e.lineno, e.colno) from None


def parse_plan_text(text: str, source: str = "<plan>", data=None) -> list[tuple[str, int | None]]:
    """Plan text (IPC or JSON) -> ``[(canonical action name, line number or None for JSON), ...]``.

    The one plan reader: ``jaxpne validate``, the playback, the peers and the UP engine all read plans
    here. ``data``: the file's JSON value when the caller parsed it already (:func:`plan_json`).
    """
    if data is None:
        data = plan_json(text, source)
    if data is not None:
        return [(canonical_action_name(s), None) for s in json_plan_steps(data, source)]
    out = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        if not (line.startswith("(") and line.endswith(")")) or line.count("(") != 1:
            raise PlanningInputError(f"not a ground action: {quote(raw.strip())} (expected '(name arg ...)')",
                                     source, lineno)
        out.append((canonical_action_name(line), lineno))
    return out


def read_plan(task: Task, path: str | Path) -> list[int]:
    """Read a plan file and map its steps to ground-action indices of ``task``."""
    text, source = read_input_text(path, "plan file")
    return plan_indices(task, parse_plan_text(text, source), source)


def plan_indices(task: Task, steps, source: str = "<plan>") -> list[int]:
    """Ground-action indices of ``task`` for ``steps`` (names, or ``(name, line number)`` pairs)."""
    steps = [(s, None) if isinstance(s, str) else s for s in steps]
    plan = []
    for step, (name, lineno) in enumerate(steps, start=1):
        try:
            plan.append(task.action_index(name))
        except KeyError:
            where = f"line {lineno}" if lineno else f"step {step}"
            raise PlanningInputError(
                f"{where}: {shorten(name)} is not a ground action of {task.name} (unknown action or objects, "
                "or never applicable in a relaxed-reachable state)", source, lineno) from None
    return plan

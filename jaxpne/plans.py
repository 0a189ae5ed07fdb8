"""Plans: IPC plan files and JSON in and out (the validator is :mod:`jaxpne.validate`).

IPC format: one ground action per line, ``(pick-top r1 be1 t1-s1)``, comments after ``;``, and a
closing ``; cost = L (unit cost)`` line. JSON: ``{"plan": ["(pick-top r1 be1 t1-s1)", ...], ...}``
(``jaxpne plan --json`` output is accepted as is).
"""

from __future__ import annotations

import json
from pathlib import Path

from jaxpne.errors import PlanningInputError
from jaxpne.task import Task, canonical_action_name


def format_ipc(task: Task, plan: list[int]) -> str:
    lines = [task.action_names[a] for a in plan]
    lines.append(f"; cost = {len(plan)} (unit cost)")
    return "\n".join(lines) + "\n"


def parse_plan_text(text: str, source: str = "<plan>") -> list[tuple[str, int]]:
    """Plan text (IPC or JSON) -> ``[(canonical action name, line number), ...]``."""
    stripped = text.lstrip()
    if stripped.startswith("{") or stripped.startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise PlanningInputError(f"invalid JSON plan: {e.msg}", source, e.lineno, e.colno) from None
        steps = data.get("plan") if isinstance(data, dict) else data
        if not isinstance(steps, list) or not all(isinstance(s, str) for s in steps):
            raise PlanningInputError('JSON plan must be a list of action strings or {"plan": [...]}', source)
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
    path = Path(path)
    if not path.is_file():
        raise PlanningInputError("no such plan file", str(path))
    steps = parse_plan_text(path.read_text(), str(path))
    plan = []
    for step, (name, lineno) in enumerate(steps, start=1):
        try:
            plan.append(task.action_index(name))
        except KeyError:
            where = f"line {lineno}" if lineno else f"step {step}"
            raise PlanningInputError(
                f"{where}: {name} is not a ground action of {task.name} (unknown action or objects, "
                "or never applicable in a relaxed-reachable state)", str(path), lineno) from None
    return plan

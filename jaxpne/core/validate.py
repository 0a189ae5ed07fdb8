"""The plan validator: every plan jaxpne reports is replayed through it first."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jaxpne.core.task import Task, cost_value


@dataclass(frozen=True)
class ValidationResult:
    """Outcome of replaying a plan. ``failed_step`` is 1-based; ``None`` when every step applied."""

    ok: bool
    message: str
    failed_step: int | None = None
    unmet: tuple[str, ...] = ()
    final_state: np.ndarray | None = None
    cost: float | None = None  # the plan's cost (its length without action costs), when valid


def validate_plan(task: Task, plan: list[int], feasible_actions: np.ndarray | None = None) -> ValidationResult:
    """Replay ``plan`` (action indices) from the initial state.

    Reports the first step whose preconditions fail (and which atoms are missing or wrongly true),
    or the goal atoms still unmet at the end. The states are the task's (conditional effects fire on
    the state before a step; derived atoms are recomputed after it: ``Task.successor``), and a valid
    plan's cost is the sum of its action costs. With ``feasible_actions`` (``bool[A]``, from action
    reduction) a step using a kinematically infeasible action fails too.
    """
    state = task.init.copy()
    for step, a in enumerate(plan, start=1):
        if not 0 <= a < task.num_actions:
            return ValidationResult(False, f"step {step}: action index {a} out of range", step)
        name = task.action_names[a]
        missing = (task.pre_pos[a] & ~state)
        forbidden = (task.pre_neg[a] & state)
        if missing.any() or forbidden.any():
            unmet = tuple(task.state_atoms(missing)) + tuple(f"(not {x})" for x in task.state_atoms(forbidden))
            return ValidationResult(False, f"step {step}: {name} is not applicable: unmet precondition "
                                    + ", ".join(unmet), step, unmet, state)
        if feasible_actions is not None and not feasible_actions[a]:
            return ValidationResult(False, f"step {step}: {name} is kinematically infeasible", step, (), state)
        state = task.successor(state, a)
    missing_goal = task.goal & ~state
    if missing_goal.any():
        unmet = tuple(task.state_atoms(missing_goal))
        return ValidationResult(False, f"plan ends without the goal: unmet goal atom(s) {', '.join(unmet)}",
                                None, unmet, state)
    cost = task.plan_cost(plan)
    said = f" and cost {cost_value(cost)}" if task.has_costs else ""
    return ValidationResult(True, f"valid plan of length {len(plan)}{said}", None, (), state, cost)

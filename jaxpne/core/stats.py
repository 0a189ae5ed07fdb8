"""Figures: the size figures of a ground task, as ``jaxpne ground`` prints them, and the least-squares
line the evaluations fit (D against N, time against size)."""

from __future__ import annotations

from collections import deque

import numpy as np

from jaxpne.core.task import Task


def largest_branching(task: Task, max_states: int = 2000, feasible_actions: np.ndarray | None = None) -> tuple[int, int]:
    """Largest number of applicable actions over the first ``max_states`` states of a breadth-first
    exploration from the initial state. Returns ``(largest branching, states explored)``."""
    keep = np.ones(task.num_actions, bool) if feasible_actions is None else feasible_actions
    seen = {task.init.tobytes()}
    queue = deque([task.init])
    largest = explored = 0
    while queue and explored < max_states:
        state = queue.popleft()
        explored += 1
        applicable = np.flatnonzero(task.applicable_mask(state) & keep)
        largest = max(largest, len(applicable))
        for a in applicable:
            if len(seen) >= max_states:
                break  # only the first max_states states are ever explored: keep no more (nor their successors)
            nxt = task.successor(state, a)
            key = nxt.tobytes()
            if key not in seen:
                seen.add(key)
                queue.append(nxt)
    return largest, explored


def task_summary(task: Task, max_states: int = 2000) -> dict:
    largest, explored = largest_branching(task, max_states)
    return {
        "task": task.name,
        "domain_file": task.domain_file,
        "problem_file": task.problem_file,
        "atoms": task.num_atoms,
        "ground_actions": task.num_actions,
        "action_schemas": len(task.schema_names),
        "words": task.num_words,
        "goal_atoms": task.num_subgoals,
        "goal_true_initially": task.is_goal(task.init),
        "applicable_initially": int(task.applicable_mask(task.init).sum()),
        "largest_branching": largest,
        "states_explored_for_branching": explored,
    }


def linear_fit(x, y, min_points: int = 2) -> tuple[float, float, float] | None:
    """Least squares ``y = slope x + intercept``: ``(slope, intercept, R^2)``, or ``None`` with fewer
    than ``min_points`` points or all ``x`` equal (no line is determined). ``R^2`` is 1 where every
    ``y`` is equal (the line fits them exactly)."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if len(x) < max(min_points, 2) or np.ptp(x) == 0:
        return None
    dx, dy = x - x.mean(), y - y.mean()
    slope = float((dx * dy).sum() / (dx * dx).sum())
    intercept = float(y.mean() - slope * x.mean())
    total = float((dy * dy).sum())
    residual = float(((y - (slope * x + intercept)) ** 2).sum())
    return slope, intercept, 1.0 - residual / total if total > 0 else 1.0

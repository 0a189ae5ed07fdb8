"""Plan post-processing: make a valid plan shorter while keeping it valid.

PNE returns the first plan it finds, and its bridging subtrees wander: plans visit a state twice or
carry actions whose effects nothing uses. Two passes remove that, each keeping the plan a valid
plan of the same task (and a subsequence of the input, so an action that action reduction removed
can never come back):

1. **State-graph shortcut** (:func:`remove_cycles`). The plan's states ``s_0 .. s_n`` and its
   transitions ``s_i --a_i--> s_{i+1}`` form a graph over the *distinct* states. A breadth-first
   search from ``s_0`` to the nearest goal state in that graph is a shortest plan made of the plan's
   own transitions. It cuts every cycle of repeated states (``s_i = s_j`` drops ``a_i .. a_{j-1}``),
   stops at the first state where the goal holds, and may combine both.
2. **Greedy action elimination** (:func:`eliminate_actions`), Nakhost & Müller, *Action Elimination
   and Plan Neighborhood Graph Search: Two Algorithms for Plan Improvement* (ICAPS 2010), Alg. 1,
   which computes a greedily justified plan in the sense of Fink & Yang (1992): for each position
   ``i``, remove ``a_i`` and every later action that is no longer applicable once it is gone; if the
   goal still holds at the end, keep the removals and try the same position again, else restore them
   and move on. ``O(n^2)`` successor computations for a plan of ``n`` steps.

With action costs both passes minimize cost instead of length: the shortcut is the cheapest path
over the plan's transitions, and elimination removes, each round, the removable set of highest cost
(the greedy variant of the same paper). Conditional effects and axioms: the successor is the task's.

The two passes alternate until neither removes anything (each removal shortens the plan, so this
ends). States are Python integers (bit ``i`` = atom ``i``, the little-endian reading of the task's
``uint32[W]`` words), whose ``&``/``|`` are far cheaper than NumPy calls on a few words.
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from jaxpne.core.task import Task
from jaxpne.core.validate import validate_plan


@dataclass(frozen=True)
class ShortenResult:
    """A shortened plan and what each pass removed.

    Attributes:
      plan: the shortened plan (ground-action indices), a subsequence of the input plan.
      length_before: ``L`` of the input plan.
      removed_by_cycles: steps the state-graph shortcut removed (all rounds together).
      removed_by_elimination: steps action elimination removed (all rounds together).
    """

    plan: tuple[int, ...]
    length_before: int
    removed_by_cycles: int
    removed_by_elimination: int

    @property
    def length_after(self) -> int:
        return len(self.plan)

    def to_dict(self, task: Task) -> dict:
        return {"L_search": self.length_before, "L_shortened": self.length_after,
                "removed_by_cycles": self.removed_by_cycles,
                "removed_by_elimination": self.removed_by_elimination,
                "plan_names": [task.action_names[a] for a in self.plan]}


def _as_int(words: np.ndarray) -> int:
    """``uint32[W]`` -> Python int with atom ``i`` at bit ``i``."""
    return int.from_bytes(np.ascontiguousarray(words, dtype="<u4").tobytes(), "little")


class _IntTask:
    """The task's arrays as Python ints, built only for the actions a plan uses."""

    def __init__(self, task: Task, actions: Sequence[int]):
        self.task = task
        self.cost = {a: float(task.costs[a]) for a in set(actions)}
        self._successors: dict = {}  # (state, action) -> state, beyond STRIPS (NumPy successors)
        self.goal = _as_int(task.goal)
        self.init = _as_int(task.init)
        self.pre_pos, self.pre_neg, self.add, self.keep = {}, {}, {}, {}
        full = (1 << (32 * task.num_words)) - 1
        for a in set(actions):
            self.pre_pos[a] = _as_int(task.pre_pos[a])
            self.pre_neg[a] = _as_int(task.pre_neg[a])
            self.add[a] = _as_int(task.add[a])
            self.keep[a] = full & ~_as_int(task.delete[a])

    def applicable(self, state: int, a: int) -> bool:
        return state & self.pre_pos[a] == self.pre_pos[a] and not state & self.pre_neg[a]

    def successor(self, state: int, a: int) -> int:
        if self.task.is_strips:
            return (state & self.keep[a]) | self.add[a]
        key = (state, a)  # conditional effects and axioms: the task's own successor
        if key not in self._successors:
            words = np.frombuffer(state.to_bytes(4 * self.task.num_words, "little"), dtype="<u4").astype(np.uint32)
            self._successors[key] = _as_int(self.task.successor(words, a))
        return self._successors[key]

    def is_goal(self, state: int) -> bool:
        return state & self.goal == self.goal


def remove_cycles(task: Task, plan: Sequence[int]) -> list[int]:
    """Shortest plan from the initial state to a goal state using only the plan's own transitions.

    ``plan`` must be valid. The result never repeats a state and ends at its first goal state.
    """
    it = _IntTask(task, plan)
    state = it.init
    out_edges: dict[int, list[tuple[int, int]]] = {}  # state -> [(action, next state)] in plan order
    for a in plan:
        nxt = it.successor(state, a)
        out_edges.setdefault(state, []).append((a, nxt))
        state = nxt
    if task.has_costs:
        return _cheapest_path(it, out_edges)
    # Breadth-first from s_0; parents give the path. Ties: the transition seen first in the plan.
    parent: dict[int, tuple[int, int] | None] = {it.init: None}
    queue = deque([it.init])
    while queue:
        s = queue.popleft()
        if it.is_goal(s):
            return _path_to(s, parent)
        for a, nxt in out_edges.get(s, ()):
            if nxt not in parent:
                parent[nxt] = (s, a)
                queue.append(nxt)
    raise ValueError("remove_cycles: the plan does not reach a goal state")


def _path_to(state: int, parent: dict) -> list[int]:
    """The actions from the root to ``state`` along ``parent`` (state -> (previous state, action))."""
    path = []
    while parent[state] is not None:
        state, action = parent[state]
        path.append(action)
    return path[::-1]


def _cheapest_path(it: _IntTask, out_edges) -> list[int]:
    """With action costs: the cheapest path from s_0 to a goal state over the plan's transitions
    (Dijkstra; ties: fewer steps, then the order of discovery)."""
    best = {it.init: (0.0, 0)}
    parent: dict[int, tuple[int, int] | None] = {it.init: None}
    heap = [(0.0, 0, 0, it.init)]
    order = 1
    while heap:
        cost, steps, _, s = heapq.heappop(heap)
        if best[s] < (cost, steps):
            continue
        if it.is_goal(s):
            return _path_to(s, parent)
        for a, nxt in out_edges.get(s, ()):
            key = (cost + it.cost[a], steps + 1)
            if nxt not in best or key < best[nxt]:
                best[nxt], parent[nxt] = key, (s, a)
                heapq.heappush(heap, (*key, order, nxt))
                order += 1
    raise ValueError("remove_cycles: the plan does not reach a goal state")


def _removal(it: _IntTask, plan: list[int], state: int, i: int) -> list[int] | None:
    """The plan after ``i`` without ``plan[i]`` and the actions it alone enabled, if the goal still
    holds at its end (from ``state``, the state before ``plan[i]``), else ``None``."""
    kept = []
    s = state
    for a in plan[i + 1:]:
        if it.applicable(s, a):
            s = it.successor(s, a)
            kept.append(a)
    return kept if it.is_goal(s) else None


def eliminate_actions(task: Task, plan: Sequence[int]) -> list[int]:
    """Greedy action elimination (Nakhost & Müller 2010, Alg. 1) of a valid plan.

    At each position ``i``: drop ``a_i``, replay the rest from the state before it, dropping every
    action that has become inapplicable; if the goal holds at the end the drops are kept and the same
    position is tried again on the shorter plan, else everything is restored and ``i`` advances.
    """
    it = _IntTask(task, plan)
    plan = list(plan)
    if task.has_costs:
        return _eliminate_by_cost(it, plan)
    state = it.init  # the state before plan[i]
    i = 0
    while i < len(plan):
        kept = _removal(it, plan, state, i)
        if kept is not None:
            plan[i:] = kept  # a_i and the actions it alone enabled are gone; retry position i
        else:
            state = it.successor(state, plan[i])
            i += 1
    return plan


def _eliminate_by_cost(it: _IntTask, plan: list[int]) -> list[int]:
    """With action costs: greedy action elimination by cost (Nakhost & Müller 2010, the variant
    that removes, each round, the removable set of highest cost; ties: the earliest position)."""
    while True:
        best, state = None, it.init
        for i in range(len(plan)):
            kept = _removal(it, plan, state, i)
            if kept is not None:
                saved = sum(it.cost[a] for a in plan[i:]) - sum(it.cost[a] for a in kept)
                if best is None or saved > best[0]:
                    best = (saved, i, kept)
            state = it.successor(state, plan[i])
        if best is None:
            return plan
        plan[best[1]:] = best[2]


def shorten_plan(task: Task, plan: Sequence[int], feasible_actions: np.ndarray | None = None) -> ShortenResult:
    """Alternate :func:`remove_cycles` and :func:`eliminate_actions` to a fixpoint.

    ``plan`` must be a valid plan (``ValueError`` otherwise). The result is validated before it is
    returned, against ``feasible_actions`` too when given (action reduction): it is a subsequence of
    the input, so an invalid result would be a bug here and raises ``AssertionError``.
    """
    plan = [int(a) for a in plan]
    check = validate_plan(task, plan, feasible_actions)
    if not check.ok:
        raise ValueError(f"shorten_plan needs a valid plan: {check.message}")
    cycles = elim = 0
    current = plan
    while True:
        after_cycles = remove_cycles(task, current)
        after_elim = eliminate_actions(task, after_cycles)
        cycles += len(current) - len(after_cycles)
        elim += len(after_cycles) - len(after_elim)
        if len(after_elim) == len(current):
            break
        current = after_elim
    check = validate_plan(task, current, feasible_actions)
    if not check.ok:
        raise AssertionError(f"plan shortening produced an invalid plan: {check.message}")
    return ShortenResult(tuple(current), len(plan), cycles, elim)

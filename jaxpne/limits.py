"""Size checks made before the expensive step, so a one-line command cannot ask for unbounded work.

* :func:`ground_action_bound`: an upper bound on the ground actions of a lifted task, from the
  object counts and the static facts alone (before grounding enumerates anything); the messages
  quote it, nothing is refused by it.
* :class:`GroundActionBudget`: ``--max-ground-actions`` checked on the real count while relaxed
  reachability grounds, each round before it builds its ground actions.
* :func:`search_buffer_bytes`: the bytes the search allocates for its tree buffers, from the task
  size and the node limit (before the engine allocates them).
* :func:`available_memory_bytes`: what the machine can give (``MemAvailable``).

Each check raises :class:`~jaxpne.errors.PlanningInputError` naming the option that sets the limit
and the size the input would need.
"""

from __future__ import annotations

import math
import os

from jaxpne.errors import PlanningInputError

DEFAULT_MAX_GROUND_ACTIONS = 2_000_000
# Per tree slot: the state (4 bytes per 32-bit word) plus 12 four-byte node fields (parent, action,
# depth, reward, value, visits, sigma, penalty, level, bridge, open_level, priority) and three
# per-slot tables (ln k, sigma ** kappa, open nodes per level); see jaxpne/search/tree.py.
BYTES_PER_SLOT_FIXED = 4 * (12 + 3)
# The JAX loop carries its buffers and grows them by copying (old and new live together once).
BUFFER_COPIES = 2


def format_bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} PiB"


def _schema_bound(schema, lifted, static_facts: dict[str, int]) -> int:
    """Bindings of ``schema``'s parameters: a product of factors that together cover every parameter.

    A parameter alone contributes the objects of its type; a static precondition atom contributes the
    number of its predicate's facts and covers all its variables at once (each binding's projection
    onto those variables is one of the facts). Greedy choice of the cheapest factor per newly
    covered parameter; every cover is an upper bound, so the greedy one is too.
    """
    domain = {v: len(lifted.objects_of(types)) for v, types in schema.params}
    factors = [(n, {v}) for v, n in domain.items()]
    for atom in schema.pre_pos:
        if atom[0] in static_facts:
            variables = {t for t in atom[1:] if t.startswith("?")}
            if variables:
                factors.append((static_facts[atom[0]], variables))
    uncovered, bound = set(domain), 1
    while uncovered:
        size, covers = min(((n, vs & uncovered) for n, vs in factors if vs & uncovered),
                           key=lambda f: (f[0] > 0, math.log(max(f[0], 1)) / len(f[1])))
        if size == 0:
            return 0
        bound *= size
        uncovered -= covers
    return bound


def ground_action_bound(lifted) -> dict[str, int]:
    """``schema -> upper bound on its ground actions`` for a :class:`~jaxpne.pddl_frontend.LiftedTask`."""
    fluent = {a[0] for s in lifted.schemas for a in s.add + s.delete}
    static_facts: dict[str, int] = {}
    for fact in lifted.init:
        if fact[0] not in fluent:
            static_facts[fact[0]] = static_facts.get(fact[0], 0) + 1
    for pred in lifted.predicates:  # a static predicate with no fact: nothing binds through it
        if pred not in fluent:
            static_facts.setdefault(pred, 0)
    return {s.name: _schema_bound(s, lifted, static_facts) for s in lifted.schemas}


class GroundActionBudget:
    """``--max-ground-actions`` checked on the real count while grounding.

    Each round of relaxed reachability counts the bindings it is about to build (a block of free
    parameters by the product of their domains, unenumerated) and :meth:`take` s them before it
    builds any, so what grounding holds never exceeds ``limit`` actions, and a task that does not fit
    is refused with the count it had reached, whatever its lifted bound (``bound``) says.
    """

    def __init__(self, lifted, limit: int, bound: int):
        self.lifted, self.limit, self.bound, self.count = lifted, limit, bound, 0
        self.per_schema: dict[str, int] = {}

    def take(self, schema: str, n: int) -> None:
        self.count += n
        self.per_schema[schema] = self.per_schema.get(schema, 0) + n
        if self.count > self.limit:
            worst = sorted(self.per_schema.items(), key=lambda kv: -kv[1])[:3]
            raise PlanningInputError(
                f"grounding by relaxed reachability reaches {self.count:,} ground actions, counted before "
                "they are built (by schema: " + ", ".join(f"{name} {k:,}" for name, k in worst if k)
                + f"; at most {self.bound:,} by the lifted bound), above --max-ground-actions {self.limit:,}; "
                "raise the limit if this machine can hold them (a smaller problem grounds faster)",
                self.lifted.problem_file)


def search_buffer_bytes(num_actions: int, num_words: int, max_nodes: int) -> int:
    """Bytes of the tree buffers for a node limit: every engine sizes them as ``max_nodes - 1 + A``
    slots (the last expansion may add one child per action), rounded up to the JAX bucket of 4096."""
    slots = max_nodes - 1 + max(1, num_actions)
    slots = -(-slots // 4096) * 4096
    return BUFFER_COPIES * slots * (4 * num_words + BYTES_PER_SLOT_FIXED)


def available_memory_bytes() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` (``None`` where unknown)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return None


def packed_task_bytes(task) -> int:
    """Bytes the search still allocates to pack the task's four ``uint32[A, W]`` matrices (grounding
    hands them over as index sets; :class:`~jaxpne.task.Task` packs each on first use)."""
    from jaxpne.task import MATRICES

    return sum(4 * task.num_actions * task.num_words for name in MATRICES if not task.is_packed(name))


def check_search_memory(task, max_nodes: int, available: int | None = None) -> int:
    """Refuse a task whose packed matrices, or a node limit whose buffers beside them, cannot fit in
    the available memory; returns the bytes of the buffers."""
    need = search_buffer_bytes(task.num_actions, task.num_words, max_nodes)
    matrices = packed_task_bytes(task)
    have = available_memory_bytes() if available is None else available
    if have is not None and matrices > have:
        raise PlanningInputError(
            f"task {task.name} ({task.num_actions:,} ground actions over {task.num_words:,} state words) needs "
            f"{format_bytes(matrices)} for its packed action matrices (uint32[A, W], four of them) before the "
            f"search starts, but {format_bytes(have)} is available; a smaller problem fits", task.problem_file)
    if have is not None and need + matrices > have:
        have -= matrices
        per_node = need // max(max_nodes, 1)
        fits = max(1, have // max(per_node, 1))
        raise PlanningInputError(
            f"{max_nodes:,} nodes need about {format_bytes(need)} of search buffers for {task.name} "
            f"({task.num_actions} actions, {task.num_words} state words), but {format_bytes(have)} is "
            f"available{' beside the task' if matrices else ''}; at most about {fits:,} nodes fit", "--max-nodes")
    return need

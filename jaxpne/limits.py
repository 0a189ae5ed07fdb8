"""Size checks made before the expensive step, so a one-line command cannot ask for unbounded work.

* :func:`ground_action_bound`: an upper bound on the ground actions of a lifted task, from the
  object counts and the static facts alone (before grounding enumerates anything).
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


def check_ground_actions(lifted, limit: int | None = DEFAULT_MAX_GROUND_ACTIONS) -> int:
    """Refuse a task whose ground-action bound exceeds ``limit``; returns the bound."""
    bounds = ground_action_bound(lifted)
    total = sum(bounds.values())
    if limit is not None and total > limit:
        worst = sorted(bounds.items(), key=lambda kv: -kv[1])[:3]
        raise PlanningInputError(
            f"grounding could create up to {total:,} ground actions (largest: "
            + ", ".join(f"{name} {n:,}" for name, n in worst)
            + f"), above --max-ground-actions {limit:,}; raise the limit if this machine can hold them "
            "(a smaller problem grounds faster)", lifted.problem_file)
    return total


def search_buffer_bytes(num_actions: int, num_words: int, max_nodes: int, state_rows: int = 1) -> int:
    """Bytes of the tree buffers for a node limit: every engine sizes them as ``max_nodes - 1 + A``
    slots (the last expansion may add one child per action), rounded up to the JAX bucket of 4096.
    ``state_rows``: buffers of one state per slot (3 where ``#r`` is kept per node: the JAX engine's
    ``relaxed_mask`` and ``relaxed_done``, options ``relaxed_recompute`` / ``novelty_prune``)."""
    slots = max_nodes - 1 + max(1, num_actions)
    slots = -(-slots // 4096) * 4096
    return BUFFER_COPIES * slots * (4 * num_words * state_rows + BYTES_PER_SLOT_FIXED)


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


def check_search_memory(task, max_nodes: int, available: int | None = None, state_rows: int = 1) -> int:
    """Refuse a node limit whose buffers cannot fit in the available memory; returns the bytes
    (``state_rows``: :func:`search_buffer_bytes`)."""
    need = search_buffer_bytes(task.num_actions, task.num_words, max_nodes, state_rows)
    have = available_memory_bytes() if available is None else available
    if have is not None and need > have:
        per_node = need // max(max_nodes, 1)
        fits = max(1, have // max(per_node, 1))
        raise PlanningInputError(
            f"{max_nodes:,} nodes need about {format_bytes(need)} of search buffers for {task.name} "
            f"({task.num_actions} actions, {task.num_words} state words), but {format_bytes(have)} is "
            f"available; at most about {fits:,} nodes fit", "--max-nodes")
    return need

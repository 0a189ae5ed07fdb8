"""Pieces both engines share, so that they compute bit-identical UCT values and tie-breaks.

Kept identical in both engines, and therefore defined only here: the float32 operation order of UCT,
the tie-break hash and the sentinels. (The third shared rule, the write order of children, is
stated where each engine writes them: ``reference.add_children`` and ``expansion.expand``.) Both
engines also build their :class:`SearchResult` here (:func:`search_result`), from their raw counts,
so that the fields derived from them are derived once.

* UCT is evaluated in float32 in both engines, in the same operation order (:func:`uct_float32`).
  ``ln N`` and ``sigma ** kappa`` come from tables built here in float64 and rounded once to float32,
  so no engine depends on its own ``log`` / ``pow`` implementation.
* The random tie-break is a per-node priority ``hash(seed, node index)`` (an integer hash that NumPy
  and JAX evaluate identically); among equal UCT values the largest priority wins, then the lowest
  index. The deterministic tie-break is priority 0 for every node.
"""

from __future__ import annotations

import numpy as np

from jaxpne.core.reduction import ActionReduction
from jaxpne.core.task import Task
from jaxpne.search.config import SearchConfig, SearchResult

# Sentinels of both engines' trees (one definition for both).
NO_PARENT = -1  # parent of the root
NO_ACTION = -1  # action of the root
ROOT = 0  # the root's node index
CLOSED = -1  # JAX engine: open_level of an expanded node or an unused slot
NONE = -1  # no node (best_open of a subtree without an open node)


def enabled_actions(task: Task, reduction: ActionReduction | None) -> np.ndarray:
    """``bool[A]``: ground actions that action reduction keeps (all of them without AR)."""
    if reduction is None:
        return np.ones(task.num_actions, dtype=bool)
    if reduction.action_globals.shape[0] != task.num_actions:
        raise ValueError(
            f"reduction covers {reduction.action_globals.shape[0]} actions, task has {task.num_actions}")
    return reduction.feasible_actions


def children_bound(task: Task, reduction: ActionReduction | None) -> int:
    """Most children one expansion can create: one per kept ground action (at least 1)."""
    return max(1, int(enabled_actions(task, reduction).sum()))


def capacity_needed(max_nodes: int, bound: int) -> int:
    """Nodes a tree can reach: expansion starts only below ``max_nodes``, then adds ``<= bound``."""
    return max_nodes - 1 + bound


def sigma_keys(task: Task, per_schema: bool) -> np.ndarray:
    """``int32[A]``: what "the same action" means for sigma: the ground action or its schema."""
    if per_schema:
        return task.schema_ids.astype(np.int32)
    return np.arange(task.num_actions, dtype=np.int32)


def log_table(size: int) -> np.ndarray:
    """``float32[size]``: ``ln k`` for ``k = 0 .. size - 1`` (``ln 0`` set to 0; never used)."""
    k = np.arange(size, dtype=np.float64)
    return np.log(np.maximum(k, 1.0)).astype(np.float32)


def penalty_table(kappa: float, size: int) -> np.ndarray:
    """``float32[size]``: ``sigma ** kappa`` for ``sigma = 0 .. size - 1``."""
    with np.errstate(over="ignore"):
        out = np.arange(size, dtype=np.float64) ** float(kappa)
    return np.minimum(out, np.finfo(np.float32).max).astype(np.float32)


def c_squared(c: float) -> np.float32:
    """UCT uses ``sqrt(c^2 ln N / d)``: the same value as ``c sqrt(ln N / d)`` in exact arithmetic,
    and written so that no compiler can contract a multiply-add into an FMA (which would change the
    last bit in one engine only)."""
    return np.float32(float(c) * float(c))


def uct_float32(value, visits, penalty, log_parent_visits, c2, xp=np):
    """``w / d + sqrt(c^2 ln N / d)`` with ``d = n sigma^kappa``, in float32 (NumPy or jax.numpy).

    Kept identical in both engines: both call this function, so change the formula here only.

    Args: ``value`` (w) and ``visits`` (n) as float32, ``penalty`` = ``sigma ** kappa`` or 1,
    ``log_parent_visits`` = ``ln N``, ``c2`` = ``c ** 2``; all broadcastable float32.
    """
    d = visits * penalty
    return value / d + xp.sqrt(c2 * log_parent_visits / d)


def _mix32(x: np.ndarray) -> np.ndarray:
    """lowbias32 integer hash (C. Wellons); ``uint32`` in, ``uint32`` out, wrapping arithmetic."""
    x = x ^ (x >> np.uint32(16))
    x = x * np.uint32(0x7FEB352D)
    x = x ^ (x >> np.uint32(15))
    x = x * np.uint32(0x846CA68B)
    return x ^ (x >> np.uint32(16))


def seed_word(seed: int | None) -> np.uint32:
    """The per-search word mixed into every node priority; ``None`` (deterministic) -> 0."""
    if seed is None:
        return np.uint32(0)
    with np.errstate(over="ignore"):
        return _mix32(np.array([seed], dtype=np.uint32) + np.uint32(0x9E3779B9))[0] | np.uint32(1)


def tiebreak_priority(seed_mix, node_index, xp=np, newest_first=False):
    """``uint32``: priority of nodes ``node_index`` under seed word ``seed_mix`` (0 if it is 0), or
    (``newest_first``, ``tie_break="newest"``) the node index itself: the newest node wins a tie.

    Kept identical in both engines: both call this function with the node index.

    Works with NumPy (``xp=np``) and jax.numpy (``xp=jnp``) and gives the same bits in both.
    """
    idx = xp.asarray(node_index).astype(xp.uint32)
    seed_mix = xp.asarray(seed_mix, dtype=xp.uint32)
    x = idx * xp.uint32(0x9E3779B9) ^ seed_mix
    x = x ^ (x >> xp.uint32(16))
    x = x * xp.uint32(0x7FEB352D)
    x = x ^ (x >> xp.uint32(15))
    x = x * xp.uint32(0x846CA68B)
    x = x ^ (x >> xp.uint32(16))
    return xp.where(newest_first, idx, xp.where(seed_mix == 0, xp.uint32(0), x))


def is_goal_state(state: np.ndarray, goal: np.ndarray) -> bool:
    return bool(np.all((state & goal) == goal))


def count_goal_atoms(states: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Number of goal atoms true in each state (last axis = words)."""
    hit = np.ascontiguousarray(states & goal, dtype=np.uint32)
    return np.unpackbits(hit.view(np.uint8), axis=-1).sum(axis=-1)


def search_result(task: Task, config: SearchConfig, reduction: ActionReduction | None, engine: str, *,
                  goal_node: int, plan: list[int], plan_nodes: list[int], reason: str, num_nodes: int,
                  num_expansions: int, max_subgoals: int, seen_globals: np.ndarray, search_time_s: float,
                  compile_time_s: float = 0.0) -> SearchResult:
    """The :class:`SearchResult` of one search from what the engine found, for both engines.

    The engine gives its raw values: the goal node (-1 if none), the plan as ground-action indices
    and its tree nodes (root to goal node), the stop reason, the node and expansion counts, the most
    sub-goals in a state, ``seen_globals: bool[G]`` (the global actions of the actions applicable at
    an expanded node, ``G = reduction.num_globals``; empty without a reduction) and its times. What
    is derived from them is derived here only: ``solved``, the plan's names and length, ``A`` and
    ``I`` (the global actions seen, and those of them the reduction finds infeasible), ``T_A`` (the
    reduction's solve time) and ``N``.
    """
    seen = np.asarray(seen_globals, dtype=bool)
    infeasible = int((seen & ~reduction.global_feasible).sum()) if reduction is not None else 0
    return SearchResult(
        solved=goal_node >= 0, reason=reason, plan=list(plan), plan_names=[task.action_names[a] for a in plan],
        num_nodes=int(num_nodes), plan_length=len(plan), num_globals_seen=int(seen.sum()),
        num_infeasible_seen=infeasible, search_time_s=search_time_s,
        reduction_time_s=float(reduction.solve_time_s) if reduction is not None else 0.0,
        max_subgoals=int(max_subgoals), num_subgoals=task.num_subgoals, num_expansions=int(num_expansions),
        engine=engine, config=config, compile_time_s=compile_time_s, plan_nodes=list(plan_nodes))


def run_dual(config, run, return_tree: bool = False):
    """``config.dual`` (LAPKT's DUAL-BFWS), for either engine: ``run(cfg)`` searches with one pass's
    config. The pruned pass first; if it has no plan, the complete pass from the root. The result is
    the pass that ended the search, with the nodes, expansions and times of both (``D`` counts every
    node either pass created; ``first_pass_nodes`` says how many were the first's) and the dual config."""
    first_cfg, second_cfg = config.dual_passes()
    first = run(first_cfg)
    first_result = first[0] if return_tree else first
    if first_result.solved:
        outcome, result = first, first_result
    else:
        outcome = run(second_cfg)
        result = outcome[0] if return_tree else outcome
        result.num_nodes += first_result.num_nodes
        result.num_expansions += first_result.num_expansions
        result.search_time_s += first_result.search_time_s
        result.compile_time_s += first_result.compile_time_s
        result.max_subgoals = max(result.max_subgoals, first_result.max_subgoals)
        result.num_globals_seen = max(result.num_globals_seen, first_result.num_globals_seen)
        result.num_infeasible_seen = max(result.num_infeasible_seen, first_result.num_infeasible_seen)
    result.first_pass_nodes = first_result.num_nodes
    result.config = config
    return outcome

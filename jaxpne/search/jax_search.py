"""The JAX search: Algorithm 1 as one jitted ``lax.while_loop`` over fixed-size tree buffers.

``search_lane`` runs one search (unbatched); ``search_batch`` runs several searches of one task with
different settings, as ``lax.map`` over lanes (default on CPU: each lane stops at its own iteration)
or ``vmap`` (every lane runs until the last one stops; measured slower on CPU, see
``docs/performance.md``). The host side (``run_jax``) pads the task to shape buckets, compiles once
per bucket (ahead of time, so compile time is reported apart from search time) and turns the final
state into :class:`SearchResult` objects.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxpne.reduction import ActionReduction
from jaxpne.search import common, expansion, selection
from jaxpne.search.config import REASONS, SearchConfig, SearchResult
from jaxpne.search.expansion import LaneParams, TaskArrays
from jaxpne.search.tree import ROOT_INDEX, Tree, grow_tree, init_tree

GOAL, NODE_LIMIT, EXHAUSTED = 0, 1, 2  # reason codes = indices into config.REASONS
RUNNING = -1


class SearchState(NamedTuple):
    """The while-loop carry of one search."""

    tree: Tree
    chosen: selection.Chosen  # the node the next iteration expands (selected at the end of this one)
    top: jax.Array  # int32[]: highest level with an open node, -1 if none
    open_count: jax.Array  # int32[LV]: open nodes per level (LV = last capacity + 2 > any level)
    done: jax.Array  # bool[]
    reason: jax.Array  # int32[]: RUNNING or a reason code
    goal_node: jax.Array  # int32[]: slot of the goal node, -1 if none
    goal_depth: jax.Array  # int32[]: its depth (the plan length)
    expansions: jax.Array  # int32[]
    max_subgoals: jax.Array  # int32[]
    applicable_ever: jax.Array  # bool[A]: actions applicable at some expanded node (before AR)
    overflow: jax.Array  # bool[]: an expansion did not fit the buffer (a bug if ever true)

    def seen_globals(self, task: TaskArrays) -> jax.Array:
        """``bool[G]``: global actions among the applicable actions of expanded nodes (for A / I)."""
        num_globals = task.global_feasible.shape[0]
        needed = jnp.where(self.applicable_ever[:, None] & (task.action_globals >= 0), task.action_globals,
                           num_globals)
        return jnp.zeros(num_globals, bool).at[needed].set(True, mode="drop")


def _stop_reason(top, size, max_nodes, goal_found):
    """Reason code for stopping before the next expansion, ``RUNNING`` to go on."""
    return jnp.where(goal_found, GOAL,
                     jnp.where(top < 0, EXHAUSTED, jnp.where(size >= max_nodes, NODE_LIMIT, RUNNING)))


def search_lane(task: TaskArrays, lane: LaneParams, *, capacities: tuple[int, ...], prune_repeated: bool,
                use_priority: bool) -> SearchState:
    """One search, from the root until goal, node limit or exhaustion.

    Each iteration expands the node chosen by the previous one, then chooses the next node (so that
    the buffers are only read after they were written; see :class:`selection.Chosen`).

    ``capacities`` (static, increasing) is a ladder of buffer sizes: the search runs in the first
    size until the next expansion might not fit, then continues in the next size, and so on. Every
    selection scans the whole buffer, so small trees run in small buffers; the semantics do not
    depend on the ladder (the last capacity holds any tree the node limit allows).
    """
    root_level = jnp.where(lane.beta > 0, 1, 0).astype(jnp.int32)
    root_priority = common.tiebreak_priority(lane.seed_mix, jnp.int32(ROOT_INDEX), xp=jnp)
    tree = init_tree(capacities[0], task.init, root_level, root_priority)
    init_is_goal = jnp.all((task.init & task.goal) == task.goal)
    reason = _stop_reason(root_level, tree.size, lane.max_nodes, init_is_goal)
    init_subgoals = jnp.sum(jax.lax.population_count(task.init & task.goal), dtype=jnp.int32)
    num_levels = capacities[-1] + 2  # a child is at most one level above its parent: level <= depth + 1
    open_count = jnp.zeros(num_levels, jnp.int32).at[root_level].set(1)
    state = SearchState(
        tree=tree, chosen=selection.choose(tree, root_level, open_count, task.log_table, lane.c2, use_priority),
        top=root_level, open_count=open_count, done=reason != RUNNING, reason=reason,
        goal_node=jnp.where(init_is_goal, ROOT_INDEX, -1).astype(jnp.int32), goal_depth=jnp.int32(0),
        expansions=jnp.int32(0),
        max_subgoals=init_subgoals, applicable_ever=jnp.zeros(task.enabled.shape, bool),
        overflow=jnp.bool_(False))

    def body(s: SearchState) -> SearchState:
        capacity = s.tree.capacity
        tree, info = expansion.expand(s.tree, s.chosen, task, lane, prune_repeated, use_priority)
        open_count = s.open_count.at[s.chosen.level].add(-1)
        for i, delta in enumerate((-1, 0, 1)):
            level = s.chosen.level + delta
            open_count = open_count.at[jnp.maximum(level, 0)].add(jnp.where(level >= 0, info.level_gain[i], 0))
        top = selection.next_top_level(open_count, s.top, info.child_top)
        goal_found = info.goal_slot < capacity
        # the first goal node, or (anytime) one with a strictly shorter path; all children of one
        # expansion share a depth, and the first goal child in action order has the lowest slot
        better = goal_found & ((s.goal_node < 0) | (s.chosen.depth + 1 < s.goal_depth))
        reason = _stop_reason(top, tree.size, lane.max_nodes, goal_found & ~lane.anytime)
        return SearchState(
            tree=tree, chosen=selection.choose(tree, top, open_count, task.log_table, lane.c2, use_priority),
            top=top, open_count=open_count, done=(reason != RUNNING) | info.overflow, reason=reason,
            goal_node=jnp.where(better, info.goal_slot, s.goal_node),
            goal_depth=jnp.where(better, s.chosen.depth + 1, s.goal_depth), expansions=s.expansions + 1,
            max_subgoals=jnp.maximum(s.max_subgoals, info.max_subgoals),
            applicable_ever=s.applicable_ever | info.applicable, overflow=s.overflow | info.overflow)

    for k, capacity in enumerate(capacities):
        if k > 0:
            state = state._replace(tree=grow_tree(state.tree, capacity))
        last = k == len(capacities) - 1
        # Stay in this size while the next expansion surely fits (the last size always fits).
        fits = lambda s, capacity=capacity, last=last: last | (s.tree.size + task.children_bound <= capacity)  # noqa: E731
        state = jax.lax.while_loop(lambda s, fits=fits: ~s.done & fits(s), body, state)
    return state


def capacity_ladder(capacity: int, first: int = 4096, factor: int = 2) -> tuple[int, ...]:
    """Buffer sizes ``first, first * factor, ...`` below ``capacity``, then ``capacity`` itself."""
    sizes = []
    size = first
    while size < capacity:
        sizes.append(size)
        size *= factor
    return tuple(sizes) + (capacity,)


class Summary(NamedTuple):
    """The part of a final :class:`SearchState` the host needs for a result (no states, no stats)."""

    parent: jax.Array  # int32[C]
    action: jax.Array  # int32[C]
    size: jax.Array
    reason: jax.Array
    goal_node: jax.Array
    expansions: jax.Array
    max_subgoals: jax.Array
    seen_globals: jax.Array  # bool[G]
    overflow: jax.Array


def summarize(s: SearchState, task: TaskArrays) -> Summary:
    return Summary(s.tree.parent, s.tree.action, s.tree.size, s.reason, s.goal_node, s.expansions,
                   s.max_subgoals, s.seen_globals(task), s.overflow)


def search_batch(task: TaskArrays, lanes: LaneParams, *, capacities: tuple[int, ...], prune_repeated: bool,
                 use_priority: bool, batch_mode: str, full_tree: bool = False):
    """Searches for every lane of ``lanes`` (leading axis ``B``); results have the same axis.

    Returns the final :class:`SearchState` of each lane if ``full_tree``, else only its
    :class:`Summary` (so that a batch does not stack ``B`` copies of the state buffers).
    """
    def one(lane):
        final = search_lane(task, lane, capacities=capacities, prune_repeated=prune_repeated,
                            use_priority=use_priority)
        return (final, summarize(final, task)) if full_tree else summarize(final, task)

    if batch_mode == "map":
        return jax.lax.map(one, lanes)
    if batch_mode == "vmap":
        return jax.vmap(one)(lanes)
    raise ValueError(f"batch_mode must be 'map' or 'vmap', got {batch_mode!r}")


# --------------------------------------------------------------------------------------------------
# Host side: compilation cache, shape buckets, packing and unpacking.

_CACHE_READY = False


def enable_compilation_cache() -> str:
    """Turn on JAX's persistent compilation cache (``$JAXPNE_CACHE_DIR``, default ``~/.cache/jaxpne/jax``)."""
    global _CACHE_READY
    path = os.environ.get("JAXPNE_CACHE_DIR") or str(Path.home() / ".cache" / "jaxpne" / "jax")
    if not _CACHE_READY:
        Path(path).mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", path)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
        _CACHE_READY = True
    return path


def _round_up(x: int, multiple: int) -> int:
    return max(multiple, -(-x // multiple) * multiple)


def shape_buckets(num_actions: int, num_words: int, capacity: int, num_globals: int, globals_per_action: int):
    """Padded sizes ``(A, W, C, G, K)`` so that similar tasks share one compilation."""
    return (_round_up(num_actions, 128), _round_up(num_words, 4), _round_up(capacity, 4096),
            _round_up(num_globals, 64), _round_up(globals_per_action, 4))


def pack_task(task, reduction: ActionReduction | None, buckets) -> TaskArrays:
    a_pad, w_pad, c_pad, g_pad, k_pad = buckets
    a, w = task.num_actions, task.num_words

    def pad2(arr, fill=0):
        out = np.full((a_pad, w_pad), fill, np.uint32)
        out[:a, :w] = arr
        return out

    def pad1(arr, size, fill, dtype):
        out = np.full(size, fill, dtype)
        out[: len(arr)] = arr
        return out

    enabled = pad1(common.enabled_actions(task, reduction), a_pad, False, bool)
    action_globals = np.full((a_pad, k_pad), -1, np.int32)
    global_feasible = np.ones(g_pad, bool)
    if reduction is not None:
        action_globals[:a, : reduction.action_globals.shape[1]] = reduction.action_globals
        global_feasible[: reduction.num_globals] = reduction.global_feasible
    return TaskArrays(pad2(task.pre_pos), pad2(task.pre_neg), pad2(task.add), pad2(task.delete), enabled,
                      pad1(task.init, w_pad, 0, np.uint32), pad1(task.goal, w_pad, 0, np.uint32),
                      action_globals, global_feasible, common.log_table(c_pad + 1),
                      np.int32(common.children_bound(task, reduction)))


def pack_lanes(task, configs: list[SearchConfig], buckets) -> LaneParams:
    a_pad, _, c_pad, _, _ = buckets
    rows = []
    for cfg in configs:
        keys = np.arange(a_pad, dtype=np.int32)
        keys[: task.num_actions] = common.sigma_keys(task, cfg.sigma_per_schema)
        rows.append(LaneParams(np.int32(cfg.beta), common.c_squared(cfg.c), np.int32(cfg.max_nodes),
                               common.seed_word(cfg.seed), common.penalty_table(cfg.kappa, c_pad + 1), keys,
                               np.bool_(cfg.anytime)))
    return LaneParams(*(np.stack(col) for col in zip(*rows)))


_COMPILED: dict = {}


def _compiled(task_arrays: TaskArrays, lanes: LaneParams, static: dict):
    """AOT-compiled ``search_batch`` for these shapes and static flags; ``(fn, compile seconds)``."""
    key = (tuple((x.shape, x.dtype.str) for x in (*task_arrays, *lanes)), tuple(sorted(static.items())))
    if key in _COMPILED:
        return _COMPILED[key], 0.0
    enable_compilation_cache()
    start = time.perf_counter()
    fn = jax.jit(search_batch, static_argnames=tuple(static)).lower(task_arrays, lanes, **static).compile()
    _COMPILED[key] = fn
    return fn, time.perf_counter() - start


def default_batch_mode() -> str:
    """``lax.map`` on CPU (measured faster, see docs/performance.md); ``vmap`` on accelerators."""
    return "map" if jax.default_backend() == "cpu" else "vmap"


def run_jax(task, configs: list[SearchConfig], reduction: ActionReduction | None = None,
            batch_mode: str | None = None, return_trees: bool = False, ladder: bool = True):
    """Run one lane per config; returns ``list[SearchResult]`` (and the final trees, as NumPy, if asked).

    ``ladder``: grow the buffers in steps (faster for small trees); ``False`` = one full-size buffer.
    """
    if not configs:
        return ([], []) if return_trees else []
    if len({c.prune_repeated_states for c in configs}) != 1:
        raise ValueError("one batch must share prune_repeated_states (it changes the compiled loop)")
    bound = common.children_bound(task, reduction)
    capacity = common.capacity_needed(max(c.max_nodes for c in configs), bound)
    num_globals = reduction.num_globals if reduction is not None else 0
    k = reduction.action_globals.shape[1] if reduction is not None else 1
    buckets = shape_buckets(task.num_actions, task.num_words, capacity, num_globals, k)
    task_arrays = pack_task(task, reduction, buckets)
    lanes = pack_lanes(task, configs, buckets)
    first = _round_up(max(4096, 4 * bound), 4096)
    static = dict(capacities=capacity_ladder(buckets[2], first) if ladder else (buckets[2],),
                  prune_repeated=configs[0].prune_repeated_states,
                  use_priority=any(c.seed is not None for c in configs),
                  batch_mode=batch_mode or default_batch_mode(), full_tree=return_trees)
    fn, compile_s = _compiled(task_arrays, lanes, static)
    start = time.perf_counter()
    out = jax.block_until_ready(fn(task_arrays, lanes))
    wall = time.perf_counter() - start
    out = jax.device_get(out)
    out, summary = out if return_trees else (None, out)
    if summary.overflow.any():
        raise RuntimeError("JAX search: an expansion overflowed the tree buffer (capacity bug)")

    results, trees = [], []
    feasible = task_arrays.global_feasible
    for b, cfg in enumerate(configs):
        goal_node = int(summary.goal_node[b])
        plan = []
        if goal_node >= 0:
            j = goal_node
            while j != ROOT_INDEX:
                plan.append(int(summary.action[b, j]))
                j = int(summary.parent[b, j])
            plan.reverse()
        seen = summary.seen_globals[b]
        results.append(SearchResult(
            solved=goal_node >= 0, reason=REASONS[int(summary.reason[b])], plan=plan,
            plan_names=[task.action_names[a] for a in plan], num_nodes=int(summary.size[b]),
            plan_length=len(plan), num_globals_seen=int(seen.sum()),
            num_infeasible_seen=int((seen & ~feasible).sum()), search_time_s=wall,
            reduction_time_s=float(reduction.solve_time_s) if reduction is not None else 0.0,
            max_subgoals=int(summary.max_subgoals[b]), num_subgoals=task.num_subgoals,
            num_expansions=int(summary.expansions[b]), engine="jax", config=cfg, compile_time_s=compile_s))
        if return_trees:
            d = int(out.tree.size[b])
            trees.append({name: np.asarray(getattr(out.tree, name)[b])[:d]
                          for name in ("states", "parent", "action", "depth", "reward", "value", "visits",
                                       "sigma", "penalty", "level", "bridge", "open_level", "priority")})
            trees[-1]["states"] = trees[-1]["states"][:, : task.num_words]
    return (results, trees) if return_trees else results

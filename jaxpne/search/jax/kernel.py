"""The JAX search kernel: Algorithm 1 as one ``lax.while_loop`` over fixed-size tree buffers.

A pure function of arrays, in the manner of mctx's ``search``: no host code, no global configuration,
no compilation here; the caller jits (:mod:`jaxpne.search.jax.host` does, for the planner).

``search_lane`` runs one search (unbatched); ``search_batch`` runs several searches of one task with
different settings, as ``lax.map`` over lanes (default on CPU: each lane stops at its own iteration)
or ``vmap`` (every lane runs until the last one stops; measured slower on CPU, see
``docs/performance.md``).
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxpne.search import common, novelty

from jaxpne.search.jax import expansion, selection
from jaxpne.search.jax.expansion import LaneParams, TaskArrays
from jaxpne.search.jax.spec import WALK_FROM, KernelSpec  # noqa: F401 - WALK_FROM re-exported
from jaxpne.search.jax.tree import Tree, grow_tree, init_tree

GOAL, NODE_LIMIT, EXHAUSTED = 0, 1, 2  # reason codes = indices into config.REASONS
RUNNING = -1


class SearchState(NamedTuple):
    """The while-loop carry of one search."""

    tree: Tree
    chosen: selection.Chosen  # the node the next iteration expands (selected at the end of this one)
    top: jax.Array  # int32[]: highest level with an open node, -1 if none
    open_count: jax.Array  # int32[LV]: open nodes per level (LV = last capacity + 2 > any level)
    tables: novelty.Tables  # width-based PNE: novelty tables (uint32[1, 1] / uint32[1, 1, 1] otherwise)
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


def relaxed_root(task: TaskArrays):
    """The root's ``#r``: relaxed-plan atoms true in the initial state (0, since ``R`` leaves them out)."""
    return jnp.sum(jax.lax.population_count(task.init & task.relaxed_atoms), dtype=jnp.int32)


def _novelty_start(task: TaskArrays, lane: LaneParams, width: int, num_partitions: int, num_pairs: int, root_level):
    """Width-based PNE: empty tables with the root recorded, and the root's novelty and selection key
    (:func:`expansion.rate_state`, as every child is rated)."""
    words = task.init.shape[-1]
    rows = novelty.WORD_BITS * words if width >= 2 else 1
    empty = novelty.Tables(jnp.zeros((num_partitions, words), jnp.uint32),
                           jnp.zeros((num_partitions, rows, words), jnp.uint32),
                           jnp.full(num_pairs, -1, jnp.int32), jnp.int32(0))
    return expansion.rate_state(empty, task, lane, width, task.init, root_level, relaxed_root(task))


def search_lane(task: TaskArrays, lane: LaneParams, spec: KernelSpec) -> SearchState:
    """One search, from the root until goal, node limit or exhaustion (``spec`` static).

    Each iteration expands the node chosen by the previous one, then chooses the next node (so that
    the buffers are only read after they were written; see :class:`selection.Chosen`).

    ``spec.capacities`` (increasing) is a ladder of buffer sizes: the search runs in the first
    size until the next expansion might not fit, then continues in the next size, and so on (growth
    by doubling: small trees run in small buffers); the semantics do not depend on the ladder (the
    last capacity holds any tree the node limit allows).

    Selection: in buffers below ``spec.walk_from`` slots by a scan of the buffer (cheapest while
    the buffer is small), from there on by the walk up the expanded node's path
    (:func:`selection.update_best_open`), whose cost does not grow with the buffer; ``best_open`` is
    set up once, in bulk, when the first such buffer is entered. Both choose the same node.

    ``spec.novelty_width`` > 0 is width-based PNE: the novelty tables of ``spec.num_partitions``
    partitions live in the loop state, and ``open_level`` holds each open node's selection key
    (:func:`novelty.selection_key`) instead of its level; ``top`` and ``open_count`` stay per level
    (the level rule and the exhaustion check read them).
    """
    capacities, use_priority, novelty_width = spec.capacities, spec.use_priority, spec.novelty_width
    root_level = jnp.where(lane.beta > 0, 1, 0).astype(jnp.int32)
    root_priority = common.tiebreak_priority(lane.seed_mix, jnp.int32(common.ROOT), xp=jnp,
                                             newest_first=lane.newest_first)
    init_subgoals = jnp.sum(jax.lax.population_count(task.init & task.goal), dtype=jnp.int32)
    if novelty_width > 0:
        tables, root_novelty, root_key = _novelty_start(task, lane, novelty_width, spec.num_partitions,
                                                        spec.num_pairs, root_level)
    else:
        tables = novelty.Tables(jnp.zeros((1, 1), jnp.uint32), jnp.zeros((1, 1, 1), jnp.uint32),
                                jnp.zeros(1, jnp.int32), jnp.int32(0))
        root_novelty, root_key = jnp.int32(0), root_level
    # The barrier keeps XLA from constant-folding the first selection over the root-only tree (its
    # fields are constants but for the root): folding whole buffers made the compile grow with the
    # first buffer's size (measured 20 s of a 35 s compile at 10^6 slots, docs/performance.md).
    tree = jax.lax.optimization_barrier(init_tree(capacities[0], task.init, root_level, root_priority, root_key,
                                                  root_novelty,
                                                  task.relaxed_atoms if spec.keeps_relaxed_per_node else None))
    init_is_goal = jnp.all((task.init & task.goal) == task.goal)
    reason = _stop_reason(root_level, tree.size, lane.max_nodes, init_is_goal)
    num_levels = capacities[-1] + 2  # a child is at most one level above its parent: level <= depth + 1
    open_count = jnp.zeros(num_levels, jnp.int32).at[root_level].set(1)
    state = SearchState(
        tree=tree, chosen=selection.choose(tree, root_key, open_count, task.log_table, lane.c2, use_priority),
        top=root_level, open_count=open_count, tables=tables, done=reason != RUNNING,
        reason=reason,
        goal_node=jnp.where(init_is_goal, common.ROOT, -1).astype(jnp.int32), goal_depth=jnp.int32(0),
        expansions=jnp.int32(0),
        max_subgoals=init_subgoals, applicable_ever=jnp.zeros(task.enabled.shape, bool),
        overflow=jnp.bool_(False))

    def body(s: SearchState, walk: bool) -> SearchState:
        capacity = s.tree.capacity
        tree, info, tables = expansion.expand(s.tree, s.chosen, task, lane, spec, s.tables)
        open_count = s.open_count.at[s.chosen.level].add(-1)
        for i, delta in enumerate((-1, 0, 1)):
            level = s.chosen.level + delta
            open_count = open_count.at[jnp.maximum(level, 0)].add(jnp.where(level >= 0, info.level_gain[i], 0))
        top = selection.next_top_level(open_count, s.top, info.child_top)
        if walk:
            tree = selection.update_best_open(tree, s.chosen.node, s.chosen.depth, task.log_table, lane.c2,
                                              use_priority)
            chosen = selection.choose_walked(tree, top, open_count)
        else:
            # the scan looks among the open nodes of the highest key (the top level in the paper's mode)
            top_key = top if novelty_width == 0 else selection.top_open_level(tree)
            chosen = selection.choose(tree, top_key, open_count, task.log_table, lane.c2, use_priority)
        goal_found = info.goal_slot < capacity
        # the first goal node, or (anytime) one with a strictly shorter path; all children of one
        # expansion share a depth, and the first goal child in action order has the lowest slot
        better = goal_found & ((s.goal_node < 0) | (s.chosen.depth + 1 < s.goal_depth))
        reason = _stop_reason(top, tree.size, lane.max_nodes, goal_found & ~lane.anytime)
        return SearchState(
            tree=tree, chosen=chosen, top=top, open_count=open_count, tables=tables,
            done=(reason != RUNNING) | info.overflow, reason=reason,
            goal_node=jnp.where(better, info.goal_slot, s.goal_node),
            goal_depth=jnp.where(better, s.chosen.depth + 1, s.goal_depth), expansions=s.expansions + 1,
            max_subgoals=jnp.maximum(s.max_subgoals, info.max_subgoals),
            applicable_ever=s.applicable_ever | info.applicable, overflow=s.overflow | info.overflow)

    walking = False
    for k, capacity in enumerate(capacities):
        walk = capacity >= spec.walk_from
        if walk and not walking:  # from here on best_open is kept along each path: set it up once
            # A root-only tree needs none (best_open is read for expanded nodes only, and the first
            # expansion sets the root's). Otherwise it is set up before the tree grows, so that its sort
            # covers the buffer the tree is in, not the larger next one, and only if the search goes on.
            if k > 0:
                tree = jax.lax.cond(state.done, lambda t: t,
                                    lambda t: selection.init_best_open(t, task.log_table, lane.c2, use_priority),
                                    state.tree)
                state = state._replace(tree=tree)
            walking = True
        if k > 0:
            state = state._replace(tree=grow_tree(state.tree, capacity))
        last = k == len(capacities) - 1
        # Stay in this size while the next expansion surely fits (the last size always fits).
        fits = lambda s, capacity=capacity, last=last: last | (s.tree.size + task.children_bound <= capacity)  # noqa: E731
        state = jax.lax.while_loop(lambda s, fits=fits: ~s.done & fits(s), partial(body, walk=walk), state)
    return state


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


def summary_of(s: SearchState, task: TaskArrays) -> Summary:
    return Summary(s.tree.parent, s.tree.action, s.tree.size, s.reason, s.goal_node, s.expansions,
                   s.max_subgoals, s.seen_globals(task), s.overflow)


def search_batch(task: TaskArrays, lanes: LaneParams, spec: KernelSpec):
    """Searches for every lane of ``lanes`` (leading axis ``B``); results have the same axis.

    ``spec`` is static (jit it with ``static_argnames="spec"``). Returns the final
    :class:`SearchState` of each lane if ``spec.full_tree``, else only its :class:`Summary` (so that
    a batch does not stack ``B`` copies of the state buffers).
    """
    def one(lane):
        final = search_lane(task, lane, spec)
        return (final, summary_of(final, task)) if spec.full_tree else summary_of(final, task)

    return jax.lax.map(one, lanes) if spec.batch_mode == "map" else jax.vmap(one)(lanes)

"""Expansion of one node, vectorized over all ground actions with bit operations (unbatched).

``A`` = ground actions (padded to a shape bucket; padded actions are disabled), ``W`` = words,
``K`` = global actions per ground action, ``G`` = global actions (padded), ``C`` = tree capacity.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxpne.search import backprop, common
from jaxpne.search.selection import Chosen
from jaxpne.search.tree import Tree


class TaskArrays(NamedTuple):
    """The task as the JAX engine sees it (shared by every lane of a batch)."""

    pre_pos: jax.Array  # uint32[A, W]
    pre_neg: jax.Array  # uint32[A, W]
    add: jax.Array  # uint32[A, W]
    delete: jax.Array  # uint32[A, W]
    enabled: jax.Array  # bool[A]: real actions that action reduction keeps
    init: jax.Array  # uint32[W]
    goal: jax.Array  # uint32[W]
    action_globals: jax.Array  # int32[A, K], -1 padded
    global_feasible: jax.Array  # bool[G]
    log_table: jax.Array  # float32[C + 1]: ln k
    children_bound: jax.Array  # int32[]: most children one expansion can create (kept actions)


class LaneParams(NamedTuple):
    """The settings of one search (one lane of a batch)."""

    beta: jax.Array  # int32[]
    c2: jax.Array  # float32[]: c ** 2
    max_nodes: jax.Array  # int32[]
    seed_mix: jax.Array  # uint32[]: 0 = deterministic tie-break
    penalty_table: jax.Array  # float32[C + 1]: sigma ** kappa
    action_keys: jax.Array  # int32[A]: sigma key of each action (itself or its schema)


class Expansion(NamedTuple):
    """What the loop needs to know about one expansion."""

    applicable: jax.Array  # bool[A]: applicable before action reduction (for A / I)
    goal_slot: jax.Array  # int32[]: slot of the first child holding the goal, C if none
    max_subgoals: jax.Array  # int32[]: most goal atoms in a child's state (0 if no child)
    overflow: jax.Array  # bool[]: a child did not fit (never, with a correctly sized buffer)
    child_levels: jax.Array  # int32[A]: level of each child, a huge value where no child was created
    child_top: jax.Array  # int32[]: highest level among the children, -1 if none


def successors(task: TaskArrays, state: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(applicable bool[A], successor states uint32[A, W])`` of ``state: uint32[W]``."""
    applicable = (jnp.all((state & task.pre_pos) == task.pre_pos, axis=-1)
                  & jnp.all((state & task.pre_neg) == 0, axis=-1))
    return applicable, (state & ~task.delete) | task.add


def child_levels(beta, parent_level, parent_bridge, new_subgoal, stays_candidate, others_open):
    """The level rule over all children of one expansion (see ``reference.child_levels``).

    ``new_subgoal: bool[A]``; ``stays_candidate: bool[A]`` = created children without a new sub-goal.
    Returns ``(levels int32[A], bridges int32[A])``.
    """
    bridged = parent_bridge + 1
    demoted = bridged >= beta
    stays = stays_candidate & ~demoted
    up = ((others_open > 0) | jnp.any(stays)).astype(jnp.int32)
    plain_level = jnp.where(demoted, jnp.maximum(parent_level - 1, 0), parent_level)
    levels = jnp.where(new_subgoal, parent_level + up, plain_level)
    bridges = jnp.where(new_subgoal | demoted, 0, bridged)
    unprioritized = beta == 0
    return jnp.where(unprioritized, 0, levels), jnp.where(unprioritized, 0, bridges)


def expand(tree: Tree, chosen: Chosen, task: TaskArrays, lane: LaneParams,
           prune_repeated: bool) -> tuple[Tree, Expansion]:
    """Close ``chosen.node`` and write all its children into the next slots, in action order.

    The node's own fields come from ``chosen`` (read when it was selected), not from the buffers.
    """
    capacity = tree.capacity
    num_actions = task.enabled.shape[0]
    node, others_open, state = chosen.node, chosen.others_open, chosen.state
    node_depth, node_level, node_bridge = chosen.depth, chosen.level, chosen.bridge
    applicable, succ = successors(task, state)
    created = applicable & task.enabled
    if prune_repeated:
        tree, repeated = backprop.repeats_on_path(tree, node, node_depth, succ)
        created = created & ~repeated
    new_subgoal = created & jnp.any((succ & task.goal & ~state) != 0, axis=-1)
    reward = new_subgoal.astype(jnp.int32)
    num_children = jnp.sum(created, dtype=jnp.int32)
    reached_goal = created & jnp.all((succ & task.goal) == task.goal, axis=-1)
    subgoals = jnp.sum(jax.lax.population_count(succ & task.goal), axis=-1, dtype=jnp.int32)
    levels, bridges = child_levels(lane.beta, node_level, node_bridge, new_subgoal,
                                   created & ~new_subgoal, others_open)

    # Children go to consecutive slots in action order; the rest are written to slot C (dropped).
    slot = jnp.where(created, tree.size + jnp.cumsum(created, dtype=jnp.int32) - 1, capacity)
    overflow = tree.size + num_children > capacity
    set_ = lambda buf, vals: buf.at[slot].set(vals, mode="drop")  # noqa: E731
    tree = dataclasses.replace(
        tree,
        states=set_(tree.states, succ),
        parent=set_(tree.parent, jnp.broadcast_to(node, (num_actions,))),
        action=set_(tree.action, jnp.arange(num_actions, dtype=jnp.int32)),
        depth=set_(tree.depth, jnp.broadcast_to(node_depth + 1, (num_actions,))),
        reward=set_(tree.reward, reward),
        value=set_(tree.value, reward),
        visits=set_(tree.visits, jnp.ones(num_actions, jnp.int32)),
        level=set_(tree.level, levels),
        bridge=set_(tree.bridge, bridges),
        open_level=set_(tree.open_level.at[node].set(-1), levels),
        priority=set_(tree.priority, common.tiebreak_priority(lane.seed_mix, slot, xp=jnp)),
        size=tree.size + num_children,
    )
    # The walk runs after parent/action were written and before sigma is: it only reads buffers that
    # nothing writes later in this iteration, so XLA updates everything in place (see backprop.py).
    tree, counts = backprop.backpropagate_and_count(tree, node, node_depth, num_children, jnp.sum(reward),
                                                    lane.action_keys, num_actions)
    sigma = 1 + counts[lane.action_keys]
    prioritized = (lane.beta > 0) & (levels >= 1)
    penalty = jnp.where(prioritized, lane.penalty_table[jnp.minimum(sigma, capacity)], jnp.float32(1.0))
    tree = dataclasses.replace(tree, sigma=set_(tree.sigma, sigma), penalty=set_(tree.penalty, penalty))

    goal_slot = jnp.min(jnp.where(reached_goal, slot, capacity))
    max_subgoals = jnp.max(jnp.where(created, subgoals, 0))
    no_child = jnp.iinfo(jnp.int32).max  # an out-of-range index: dropped by a scatter with mode="drop"
    created_levels = jnp.where(created, levels, no_child)
    child_top = jnp.max(jnp.where(created, levels, -1))
    return tree, Expansion(applicable, goal_slot, max_subgoals, overflow, created_levels, child_top)

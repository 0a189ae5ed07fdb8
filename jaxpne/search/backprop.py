"""Walks along the parent chain (one search, unbatched): sigma counts and backpropagation.

Both walk ``depth + 1`` nodes from the expanded node up to the root, a small inner loop whose length
is the node's depth (at most the plan length), instead of any per-node path storage.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from jaxpne.search.tree import Tree


def path_key_counts(tree: Tree, node: jax.Array, action_keys: jax.Array, num_keys: int) -> jax.Array:
    """``int32[num_keys]``: how often each sigma key occurs among the actions on the path root..node.

    ``action_keys: int32[A]`` maps a ground action to its sigma key (itself, or its schema). A child of
    ``node`` created by action ``a`` then has ``sigma = 1 + counts[action_keys[a]]``; sigma is fixed at
    creation because a node's ancestors never change.
    """

    def body(_, carry):
        j, counts = carry
        a = tree.action[j]
        key = jnp.where(a >= 0, action_keys[jnp.maximum(a, 0)], num_keys)  # root: no action, dropped
        return tree.parent[j], counts.at[key].add(1, mode="drop")

    counts = jnp.zeros(num_keys, jnp.int32)
    _, counts = jax.lax.fori_loop(0, tree.depth[node] + 1, body, (node, counts))
    return counts


def repeats_on_path(tree: Tree, node: jax.Array, successors: jax.Array) -> jax.Array:
    """``bool[A]``: which successor states (``uint32[A, W]``) equal a state on the path root..node."""

    def body(_, carry):
        j, repeated = carry
        same = jnp.all(successors == tree.states[j][None, :], axis=-1)
        return tree.parent[j], repeated | same

    repeated = jnp.zeros(successors.shape[0], bool)
    _, repeated = jax.lax.fori_loop(0, tree.depth[node] + 1, body, (node, repeated))
    return repeated


def backpropagate(tree: Tree, node: jax.Array, num_children: jax.Array, reward_sum: jax.Array) -> Tree:
    """Every node on the path root..node gains ``num_children`` visits and ``reward_sum`` value.

    This is the per-child rule (each new child adds ``n += 1, w += r`` to every ancestor) summed over
    one expansion's children, which all share the same ancestors.
    """

    def body(_, carry):
        j, visits, value = carry
        return tree.parent[j], visits.at[j].add(num_children), value.at[j].add(reward_sum)

    _, visits, value = jax.lax.fori_loop(0, tree.depth[node] + 1, body, (node, tree.visits, tree.value))
    return dataclasses.replace(tree, visits=visits, value=value)

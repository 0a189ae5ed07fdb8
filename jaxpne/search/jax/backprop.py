"""Walks along the parent chain (one search, unbatched): sigma counts, backpropagation, repeat check.

A walk visits the ``depth + 1`` nodes from the expanded node up to the root: a small inner loop whose
length is the node's depth, instead of any per-node path storage.

Performance note: a buffer an inner loop reads must not be written later in the same outer iteration.
JAX turns a read-only buffer of a ``fori_loop`` into a loop constant; if the outer body then updates
that buffer in place, XLA must first copy the whole buffer (measured: 2 copies of 128 KiB per
expansion at capacity 32k, about 40 % of the iteration). So the expansion writes the children's
``parent``/``action`` first and walks afterwards; the optional repeat check (which reads ``states``
before the children are written) pays that copy.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from jaxpne.search.jax.tree import Tree


def backpropagate_and_count(tree: Tree, node: jax.Array, node_depth: jax.Array, num_children: jax.Array,
                            reward_sum: jax.Array, action_keys: jax.Array, num_keys: int,
                            path_states: bool = False) -> tuple[Tree, jax.Array, jax.Array]:
    """One walk root..node (``node_depth + 1`` nodes) doing two things (three with ``path_states``):

    * backpropagation: every node on the path gains ``num_children`` visits and ``reward_sum`` value
      (the per-child rule "each new child adds ``n += 1, w += r`` to every ancestor", summed over one
      expansion's children, which share their ancestors);
    * sigma counts: ``counts: int32[num_keys]``, how often each sigma key occurs among the actions on
      the path. ``action_keys: int32[A]`` maps an action to its key (itself, or its schema). A child
      created by action ``a`` has ``sigma = 1 + counts[action_keys[a]]``, fixed at creation since a
      node's ancestors never change;
    * ``path_states`` (static): ``on_path: uint32[W]``, the union (OR) of the states on the path
      (width-based PNE's ``#r``); zeros otherwise.

    Returns ``(tree, counts, on_path)``.
    """

    parent, action, states = tree.parent, tree.action, tree.states

    def body(_, carry):
        j, visits, value, counts, on_path = carry
        a = action[j]
        key = jnp.where(a >= 0, action_keys[jnp.maximum(a, 0)], num_keys)  # the root has no action
        if path_states:
            on_path = on_path | states[j]
        return (parent[j], visits.at[j].add(num_children), value.at[j].add(reward_sum),
                counts.at[key].add(1, mode="drop"), on_path)

    counts = jnp.zeros(num_keys, jnp.int32)
    on_path = jnp.zeros(states.shape[-1], jnp.uint32)
    carry = (node, tree.visits, tree.value, counts, on_path)
    _, visits, value, counts, on_path = jax.lax.fori_loop(0, node_depth + 1, body, carry)
    return dataclasses.replace(tree, visits=visits, value=value), counts, on_path


def repeats_on_path(tree: Tree, node: jax.Array, node_depth: jax.Array,
                    successors: jax.Array) -> tuple[Tree, jax.Array]:
    """``bool[A]``: which successor states (``uint32[A, W]``) equal a state on the path root..node."""

    parent, states = tree.parent, tree.states

    def body(_, carry):
        j, repeated = carry
        same = jnp.all(successors == states[j][None, :], axis=-1)
        return parent[j], repeated | same

    repeated = jnp.zeros(successors.shape[0], bool)
    _, repeated = jax.lax.fori_loop(0, node_depth + 1, body, (node, repeated))
    return tree, repeated

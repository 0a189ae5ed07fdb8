"""``chooseNode``, vectorized over the whole buffer (one search, unbatched).

Reductions are written as ``max`` then ``min(where(x == max, iota, C))``: on CPU this is several
times faster than ``jnp.argmax`` over a large buffer and gives the lowest index on ties, which is the
deterministic tie-break (see ``docs/search.md``, "JAX engine notes").

Kept identical in both engines (see ``reference.choose_node``): UCT by :func:`common.uct_float32` in
float32 in one operation order, then the tie-breaks in one order: largest UCT, largest priority
(:func:`common.tiebreak_priority`), lowest index.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxpne.search import common
from jaxpne.search.tree import Tree


def top_open_level(tree: Tree) -> jax.Array:
    """``int32[]``: highest level holding an open node, ``-1`` when no node is open (a full scan)."""
    return jnp.max(tree.open_level)


def next_top_level(open_count: jax.Array, top: jax.Array, child_top: jax.Array) -> jax.Array:
    """Highest level with an open node after an expansion, from the per-level open counts.

    ``top``: the level expanded from (the highest before), ``child_top``: the highest level among the
    new children (-1 if none). The answer is at most ``max(top, child_top)``; if that level emptied,
    step down until an open node is found (usually zero or one step), instead of scanning the buffer.
    """
    start = jnp.maximum(top, child_top)
    return jax.lax.while_loop(lambda t: (t >= 0) & (open_count[jnp.maximum(t, 0)] == 0), lambda t: t - 1, start)


def uct(tree: Tree, log_table: jax.Array, c2: jax.Array) -> jax.Array:
    """``float32[C]`` UCT of every slot; ``N_i`` is the parent's visits (the root uses its own)."""
    parent = jnp.maximum(tree.parent, 0)
    log_parent_visits = log_table[tree.visits[parent]]
    return common.uct_float32(tree.value.astype(jnp.float32), tree.visits.astype(jnp.float32),
                              tree.penalty, log_parent_visits, c2, xp=jnp)


def choose_node(tree: Tree, top: jax.Array, log_table: jax.Array, c2: jax.Array,
                use_priority: bool) -> jax.Array:
    """Pick the node to expand among the open nodes at level ``top``; returns its slot.

    ``use_priority`` (static) enables the random tie-break.
    """
    candidates = tree.open_level == top
    score = jnp.where(candidates, uct(tree, log_table, c2), -jnp.inf)
    ties = score == jnp.max(score)
    if use_priority:
        priority = jnp.where(ties, tree.priority, jnp.uint32(0))
        ties = ties & (priority == jnp.max(priority))
    index = jnp.arange(tree.capacity, dtype=jnp.int32)
    return jnp.min(jnp.where(ties, index, tree.capacity))


class Chosen(NamedTuple):
    """The node chosen for the next expansion and the fields expansion reads from it.

    The loop selects at the *end* of an iteration and carries these small values into the next one,
    so that expansion never reads a buffer it is about to update in place: reading the node's state
    out of ``states`` inside the same iteration as the scatter into ``states`` made XLA copy whole
    buffers each iteration (measured: ~4x slower at capacity 32k).
    """

    node: jax.Array  # int32[]
    others_open: jax.Array  # int32[]: other open nodes at the node's level
    state: jax.Array  # uint32[W]
    depth: jax.Array  # int32[]
    level: jax.Array  # int32[]
    bridge: jax.Array  # int32[]


def choose(tree: Tree, top: jax.Array, open_count: jax.Array, log_table: jax.Array, c2: jax.Array,
           use_priority: bool) -> Chosen:
    """:func:`choose_node` plus the chosen node's fields (garbage, unused, when ``top < 0``).

    ``open_count: int32[LV]`` open nodes per level: the level rule needs how many *other* open nodes
    share the chosen node's level.
    """
    node = jnp.minimum(choose_node(tree, top, log_table, c2, use_priority), tree.capacity - 1)
    others_open = open_count[jnp.maximum(top, 0)] - 1
    return Chosen(node, others_open, tree.states[node], tree.depth[node], tree.level[node], tree.bridge[node])

"""``chooseNode`` (one search, unbatched): by a walk up the expanded node's path, or by a full scan.

**Selection whose cost does not grow with the tree.** ``chooseNode`` ranks the open nodes by the key
``(level, UCT, priority, -index)`` (largest first; "level" is ``open_level``, the selection key,
which in width-based PNE is :func:`novelty.selection_key`): the highest level, then the largest UCT, then
the tie-breaks. An open node has ``n = 1``, so its UCT depends only on its own reward and penalty
and on its parent's visits. Each expanded node ``j`` keeps ``best_open[j]``, the first-ranked open
node of its subtree. An expansion changes the subtree of, and the visits of, the expanded node's
ancestors only, so only their ``best_open`` can change: :func:`update_best_open` recomputes them
bottom-up, each from its children block (an open child stands for itself, an expanded one by its
``best_open``), and the next node is ``best_open[ROOT]``. Cost per expansion: the children blocks
along one path, not the buffer. :func:`choose_node` (a full scan) is the direct statement, kept for
tests.

Reductions are written as ``max`` then ``min(where(x == max, iota, C))``: on CPU this is several
times faster than ``jnp.argmax`` over a large buffer and gives the lowest index on ties, which is the
deterministic tie-break (see ``docs/search.md``, "JAX engine notes").

Kept identical in both engines (see ``reference.choose_node``): UCT by :func:`common.uct_float32` in
float32 in one operation order, then the tie-breaks in one order: largest UCT, largest priority
(:func:`common.tiebreak_priority`), lowest index.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxpne.search import common
from jaxpne.search.common import CLOSED, NONE, ROOT
from jaxpne.search.jax.tree import SELECTION_FIELDS, Tree, block_window, read_block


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


def rank_first(nodes: jax.Array, key: jax.Array, score: jax.Array, priority: jax.Array,
               use_priority: bool) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """The entry of ``nodes: int32[K]`` that ``chooseNode`` ranks first, and its record:
    ``(node, key, score, priority)``; ``node = NONE`` if every ``key`` is negative (no open node).

    ``key`` (the selection key, negative = no entry), ``score`` (UCT) and ``priority`` are the
    entries' ranking fields. Kept identical in both engines: the key ``(level, UCT, priority,
    -index)`` compared in this order, UCT by :func:`common.uct_float32` with the parent's visits.
    """
    top = jnp.max(key)
    ties = key == top
    score = jnp.where(ties, score, -jnp.inf)
    best_score = jnp.max(score)
    ties = ties & (score == best_score)
    best_priority = jnp.uint32(0)
    if use_priority:
        priority = jnp.where(ties, priority, jnp.uint32(0))
        best_priority = jnp.max(priority)
        ties = ties & (priority == best_priority)
    best = jnp.min(jnp.where(ties, nodes, jnp.iinfo(jnp.int32).max))
    return jnp.where(top >= 0, best, NONE), top, best_score, best_priority


BLOCK = 32  # children ranked per step of the walk


def update_best_open(tree: Tree, node: jax.Array, node_depth: jax.Array, log_table: jax.Array, c2: jax.Array,
                     use_priority: bool) -> Tree:
    """Recompute ``best_open`` (and its record) of ``node`` (just expanded) and of its ancestors, bottom-up.

    Runs after the expansion wrote every field of the children and the visits: it only reads
    buffers that nothing writes later in the iteration (see backprop.py's performance note).
    A child stands for itself if open (its fields read from the children block), else for its
    ``best_open``, whose record the child keeps (``best_key`` ...): every read is a block of
    consecutive slots, none a gather from the whole buffer (see ``tree.write_block``).
    """
    capacity = tree.capacity
    width = min(BLOCK, capacity)

    def rank_children(j, record):
        best_open, best_key, best_uct, best_priority = record  # as updated one step below
        first, count = tree.first_child[j], tree.num_children[j]
        log_visits = log_table[tree.visits[j]]  # the children's parent is j

        def block(k, best):
            w, child = block_window(first + k * BLOCK, width, capacity)
            r = child - first
            mine = (r >= k * BLOCK) & (r < jnp.minimum(count, (k + 1) * BLOCK))
            level = read_block(tree.open_level, w, width)
            is_open = level >= 0
            uct_open = common.uct_float32(read_block(tree.value, w, width).astype(jnp.float32),
                                          read_block(tree.visits, w, width).astype(jnp.float32),
                                          read_block(tree.penalty, w, width), log_visits, c2, xp=jnp)
            stands_for = jnp.where(is_open, child, read_block(best_open, w, width))
            key = jnp.where(is_open, level, read_block(best_key, w, width))
            key = jnp.where(mine & (stands_for >= 0), key, CLOSED - 1)
            score = jnp.where(is_open, uct_open, read_block(best_uct, w, width))
            priority = jnp.where(is_open, read_block(tree.priority, w, width), read_block(best_priority, w, width))
            # the best of the earlier blocks competes as one more entry
            entries = (stands_for, key, score, priority)
            return rank_first(*(jnp.concatenate([b[None], x]) for b, x in zip(best, entries)), use_priority)

        # the first block outside the loop: most nodes have at most BLOCK children (one loop less)
        num_blocks = (count + BLOCK - 1) // BLOCK
        nothing = (jnp.int32(NONE), jnp.int32(CLOSED - 1), jnp.float32(-jnp.inf), jnp.uint32(0))
        return jax.lax.fori_loop(1, num_blocks, block, block(0, nothing))

    def step(_, carry):
        j, record = carry
        found = rank_children(j, record)
        return tree.parent[j], tuple(buf.at[j].set(value) for buf, value in zip(record, found))

    bufs = (tree.best_open, tree.best_key, tree.best_uct, tree.best_priority)
    _, bufs = jax.lax.fori_loop(0, node_depth + 1, step, (node, bufs))
    return dataclasses.replace(tree, **dict(zip(SELECTION_FIELDS, bufs)))


def uct(tree: Tree, log_table: jax.Array, c2: jax.Array) -> jax.Array:
    """``float32[C]`` UCT of every slot; ``N_i`` is the parent's visits (the root uses its own)."""
    parent = jnp.maximum(tree.parent, 0)
    log_parent_visits = log_table[tree.visits[parent]]
    return common.uct_float32(tree.value.astype(jnp.float32), tree.visits.astype(jnp.float32),
                              tree.penalty, log_parent_visits, c2, xp=jnp)


def max_float32(x: jax.Array) -> jax.Array:
    """``jnp.max(x)`` of ``float32`` values (no NaN), by an ``int32`` max over keys in the same order.

    XLA:CPU hands a large float max to a library kernel (a "custom" fusion), and a while loop that
    contains one is never compiled into one kernel (``compile_cache.WHOLE_LOOP_OPTION``): the scan's
    max over the buffer kept the small-buffer loops op by op. The key flips a negative float's
    magnitude bits, so it orders like the float (-0.0 just below +0.0, which compare equal as floats).
    """
    bits = jax.lax.bitcast_convert_type(x, jnp.int32)
    flip = jnp.int32(0x7FFFFFFF)
    top = jnp.max(jnp.where(bits < 0, bits ^ flip, bits))
    return jax.lax.bitcast_convert_type(jnp.where(top < 0, top ^ flip, top), jnp.float32)


def choose_node(tree: Tree, top: jax.Array, log_table: jax.Array, c2: jax.Array,
                use_priority: bool) -> jax.Array:
    """Pick the node to expand among the open nodes at level ``top``; returns its slot.

    ``use_priority`` (static) enables the random tie-break.
    """
    candidates = tree.open_level == top
    score = jnp.where(candidates, uct(tree, log_table, c2), -jnp.inf)
    ties = score == max_float32(score)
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
    # #r kept per node (tree.relaxed_mask has rows): the node's relaxed_mask and relaxed_done and its
    # parent's state (relaxed_recompute: did the node raise #g?); uint32[0] each otherwise
    relaxed_mask: jax.Array
    relaxed_done: jax.Array
    parent_state: jax.Array


def _chosen(tree: Tree, node: jax.Array, others_open: jax.Array, level: jax.Array) -> Chosen:
    if tree.relaxed_mask.shape[-1] > 0:
        relaxed = (tree.relaxed_mask[node], tree.relaxed_done[node], tree.states[jnp.maximum(tree.parent[node], 0)])
    else:
        relaxed = (jnp.zeros(0, jnp.uint32),) * 3
    return Chosen(node, others_open, tree.states[node], tree.depth[node], level, tree.bridge[node], *relaxed)


def choose(tree: Tree, top: jax.Array, open_count: jax.Array, log_table: jax.Array, c2: jax.Array,
           use_priority: bool) -> Chosen:
    """:func:`choose_node` plus the chosen node's fields (garbage, unused, when ``top < 0``).

    ``top`` is the highest selection key with an open node (the level, in the paper's mode).
    ``open_count: int32[LV]`` open nodes per level: the level rule needs how many *other* open nodes
    share the chosen node's level (of any key).
    """
    node = jnp.minimum(choose_node(tree, top, log_table, c2, use_priority), tree.capacity - 1)
    level = tree.level[node]
    others_open = open_count[jnp.maximum(level, 0)] - 1
    return _chosen(tree, node, others_open, level)


def init_best_open(tree: Tree, log_table: jax.Array, c2: jax.Array, use_priority: bool) -> Tree:
    """``best_open`` of every node at once (when the walk takes over from the scan), and its record
    (``best_key``, ``best_uct``, ``best_priority``).

    Every open node gets its place in ``chooseNode``'s order (one sort of the buffer by the key of
    :func:`rank_first`); each node's subtree minimum of that place is gathered bottom-up, one depth at
    a time (a node's children are one level deeper), and mapped back to the node holding it.
    """
    capacity = tree.capacity
    index = jnp.arange(capacity, dtype=jnp.int32)
    is_open = tree.open_level >= 0
    level = jnp.where(is_open, tree.open_level, CLOSED - 1)
    score = jnp.where(is_open, uct(tree, log_table, c2), -jnp.inf)
    priority = tree.priority if use_priority else jnp.zeros_like(tree.priority)
    order = jnp.lexsort((index, ~priority, -score, -level))  # first = the node chooseNode takes
    place = jnp.zeros(capacity, jnp.int32).at[order].set(index)
    place = jnp.where(is_open, place, capacity)  # capacity = no open node
    in_use = index < tree.size

    def gather_depth(k, first):
        d = max_depth - k  # deepest first: a child's subtree is complete before its parent reads it
        target = jnp.where(in_use & (tree.depth == d) & (d >= 1), tree.parent, capacity)
        return first.at[target].min(first, mode="drop")

    max_depth = jnp.max(jnp.where(in_use, tree.depth, 0))
    first = jax.lax.fori_loop(0, max_depth, gather_depth, place)
    best_open = jnp.where(first < capacity, order[jnp.minimum(first, capacity - 1)], NONE).astype(jnp.int32)
    # each node's record of its best open node (the walk reads these instead of gathering them)
    has, best = best_open >= 0, jnp.maximum(best_open, 0)
    return dataclasses.replace(tree, best_open=best_open, best_key=jnp.where(has, level[best], CLOSED - 1),
                               best_uct=jnp.where(has, score[best], -jnp.inf),
                               best_priority=jnp.where(has, priority[best], jnp.uint32(0)))


def choose_walked(tree: Tree, top: jax.Array, open_count: jax.Array) -> Chosen:
    """The next node after :func:`update_best_open`: ``best_open[ROOT]``, and its fields."""
    node = jnp.clip(tree.best_open[ROOT], 0, tree.capacity - 1)
    level = tree.level[node]
    others_open = open_count[jnp.maximum(level, 0)] - 1  # other open nodes of its level (any key)
    return _chosen(tree, node, others_open, level)

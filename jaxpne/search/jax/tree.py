"""The search tree as fixed-capacity arrays (one search, unbatched; batching adds a leading axis).

Node ``i`` is slot ``i``; slots are filled in creation order, so a node's children occupy one
contiguous block, in action order. Slots ``>= size`` are unused (``open_level = -1`` keeps them out
of selection). ``C`` = capacity, ``W`` = words per state.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import jax
import jax.numpy as jnp

from jaxpne.search.common import CLOSED, NO_ACTION, NO_PARENT, NONE, ROOT


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class Tree:
    """Fixed-shape node buffers.

    Attributes:
      states: ``uint32[C, W]`` node states (bitsets over atoms).
      parent: ``int32[C]`` parent slot, ``NO_PARENT`` for the root.
      action: ``int32[C]`` ground action that created the node, ``NO_ACTION`` for the root.
      depth: ``int32[C]`` distance to the root.
      reward: ``int32[C]`` ``r_i``: 1 iff the node makes a goal atom true that its parent lacks.
      value: ``int32[C]`` ``w_i``: sum of rewards in the node's subtree (node included).
      visits: ``int32[C]`` ``n_i``: nodes in the node's subtree (node included).
      sigma: ``int32[C]`` 1 + ancestors reached by the same action (fixed at creation).
      penalty: ``float32[C]`` ``sigma ** kappa`` for prioritized nodes (beta > 0, level >= 1), else 1.
      level: ``int32[C]`` priority level, fixed at creation.
      bridge: ``int32[C]`` bridging counter ``k_i``.
      open_level: ``int32[C]`` the selection key while the node is open, ``CLOSED`` once expanded or
        unused: selection needs only this array to find the candidates. The key is the level in the
        paper's mode, :func:`jaxpne.search.novelty.selection_key` in width-based PNE.
      novelty: ``int32[C]`` width-based PNE: the node's novelty (1, 2 or width + 1); 0 otherwise.
      priority: ``uint32[C]`` tie-break priority (0 everywhere for the deterministic tie-break).
      first_child: ``int32[C]`` slot of the node's first child (its children fill one block), once expanded.
      num_children: ``int32[C]`` length of that block (0 until expanded).
      best_open: ``int32[C]`` for an expanded node: the open node of its subtree that ``chooseNode``
        ranks first (``NONE`` if its subtree holds no open node). Only the expanded node's ancestors
        can change it, so selection reads ``best_open[ROOT]`` instead of scanning the buffer.
      best_key, best_uct, best_priority: ``int32[C]``, ``float32[C]``, ``uint32[C]``: for an expanded
        node with ``best_open != NONE``, that node's selection key, UCT and tie-break priority, as
        ranked when ``best_open`` was last set (they cannot change before an ancestor of it is
        expanded, which sets them again). The walk reads them from its children block instead of
        gathering from the nodes they stand for (see :func:`read_block`).
      relaxed_mask: ``uint32[C, W]`` (``uint32[C, 0]`` unless ``#r`` is kept per node: options
        ``relaxed_recompute`` / ``novelty_prune``): the relaxed-plan atoms ``R`` the node's ``#r`` counts.
      relaxed_done: ``uint32[C, W]`` (likewise): the atoms of ``relaxed_mask`` made true on the path
        from where that ``R`` was computed (the root, or the ancestor that raised ``#g``) to the node;
        ``#r`` is their number.
      size: ``int32[]`` slots in use (``D``).
    """

    states: jax.Array
    parent: jax.Array
    action: jax.Array
    depth: jax.Array
    reward: jax.Array
    value: jax.Array
    visits: jax.Array
    sigma: jax.Array
    penalty: jax.Array
    level: jax.Array
    bridge: jax.Array
    open_level: jax.Array
    priority: jax.Array
    novelty: jax.Array
    first_child: jax.Array
    num_children: jax.Array
    best_open: jax.Array
    best_key: jax.Array
    best_uct: jax.Array
    best_priority: jax.Array
    relaxed_mask: jax.Array
    relaxed_done: jax.Array
    size: jax.Array

    @property
    def capacity(self) -> int:
        return self.parent.shape[-1]

    @property
    def open(self) -> jax.Array:
        """``bool[C]``: not yet expanded (and in use)."""
        return self.open_level != CLOSED


# Fields that selection keeps (the walk's per-node record of the best open node below).
SELECTION_FIELDS = ("best_open", "best_key", "best_uct", "best_priority")


def field_names() -> list[str]:
    return [f.name for f in fields(Tree)]


def init_tree(capacity: int, init_state: jax.Array, root_level: jax.Array, root_priority: jax.Array,
              root_key: jax.Array | None = None, root_novelty: jax.Array | None = None,
              root_relaxed: jax.Array | None = None) -> Tree:
    """A tree holding only the root (state ``init_state: uint32[W]``, level ``root_level``);
    ``root_relaxed``: the initial state's ``R`` where ``#r`` is kept per node (none: no such buffers)."""
    zeros = jnp.zeros(capacity, jnp.int32)
    words = init_state.shape[-1]
    relaxed_words = 0 if root_relaxed is None else words
    relaxed_mask = jnp.zeros((capacity, relaxed_words), jnp.uint32)
    if root_relaxed is not None:
        relaxed_mask = relaxed_mask.at[ROOT].set(root_relaxed)
    return Tree(
        states=jnp.zeros((capacity, words), jnp.uint32).at[ROOT].set(init_state),
        parent=zeros.at[ROOT].set(NO_PARENT),
        action=zeros.at[ROOT].set(NO_ACTION),
        depth=zeros,
        reward=zeros,
        value=zeros,
        visits=zeros.at[ROOT].set(1),
        sigma=zeros.at[ROOT].set(1),
        penalty=jnp.ones(capacity, jnp.float32),
        level=zeros.at[ROOT].set(root_level),
        bridge=zeros,
        open_level=jnp.full(capacity, CLOSED, jnp.int32).at[ROOT].set(root_level if root_key is None else root_key),
        priority=jnp.zeros(capacity, jnp.uint32).at[ROOT].set(root_priority),
        novelty=zeros.at[ROOT].set(0 if root_novelty is None else root_novelty),
        first_child=zeros,
        num_children=zeros,
        best_open=jnp.full(capacity, NONE, jnp.int32),
        best_key=jnp.full(capacity, CLOSED, jnp.int32),
        best_uct=jnp.zeros(capacity, jnp.float32),
        best_priority=jnp.zeros(capacity, jnp.uint32),
        relaxed_mask=relaxed_mask,
        relaxed_done=jnp.zeros((capacity, relaxed_words), jnp.uint32),  # R leaves out the initial state
        size=jnp.int32(1),
    )


def grow_tree(tree: Tree, capacity: int) -> Tree:
    """The same tree in buffers of ``capacity >= tree.capacity`` slots (new slots unused)."""
    extra = capacity - tree.capacity
    if extra < 0:
        raise ValueError(f"cannot shrink a tree from {tree.capacity} to {capacity} slots")
    fill = {"penalty": 1.0, "open_level": CLOSED, "best_open": NONE, "best_key": CLOSED}

    def pad(name, buf):
        if name == "size":
            return buf
        widths = [(0, extra)] + [(0, 0)] * (buf.ndim - 1)
        return jnp.pad(buf, widths, constant_values=fill.get(name, 0))

    return Tree(**{name: pad(name, getattr(tree, name)) for name in field_names()})


# Reading and writing blocks of consecutive slots.
#
# On CPU, XLA splits a fusion over two threads when its cost model counts more than 512 KiB accessed,
# and it counts a gather or scatter as touching its whole operand: a 32-element gather from (or
# scatter into) a 10^5-slot buffer then pays a thread hand-off, measured at 5-40 us each (about half
# of an expansion's cost at 10^5 slots, more at 10^6; docs/performance.md, "Cost per expansion").
# A dynamic slice counts only the slots it reads, and an in-place dynamic update only the slots it
# writes, so the loop reads and writes children blocks with these two.


def block_window(start: jax.Array, length: int, capacity: int) -> tuple[jax.Array, jax.Array]:
    """``(w, slots int32[length])``: the window of ``length`` consecutive slots from ``start``, moved
    back where it would run past the buffer (as ``dynamic_slice`` does); ``slots = w + 0 .. length - 1``.
    Callers mask the slots outside the range they mean."""
    w = jnp.clip(start, 0, capacity - length)
    return w, w + jnp.arange(length, dtype=jnp.int32)


def read_block(buf: jax.Array, w: jax.Array, length: int) -> jax.Array:
    """``buf[w : w + length]`` (``w`` from :func:`block_window`)."""
    return jax.lax.dynamic_slice_in_dim(buf, w, length)


def write_block(buf: jax.Array, w: jax.Array, values: jax.Array, valid: jax.Array) -> jax.Array:
    """``buf`` with slots ``w + i`` set to ``values[i]`` where ``valid[i]`` (the others keep theirs),
    updated in place."""
    old = jax.lax.dynamic_slice_in_dim(buf, w, values.shape[0])
    mask = valid.reshape(valid.shape + (1,) * (values.ndim - 1))
    return jax.lax.dynamic_update_slice_in_dim(buf, jnp.where(mask, values.astype(buf.dtype), old), w, axis=0)

"""Expansion of one node, vectorized over all ground actions with bit operations (unbatched).

``A`` = ground actions (padded to a shape bucket; padded actions are disabled), ``W`` = words,
``K`` = global actions per ground action, ``G`` = global actions (padded), ``C`` = tree capacity.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxpne.search.jax import backprop
from jaxpne.search import common, novelty, outcomes, relaxed
from jaxpne.search.jax.selection import Chosen
from jaxpne.search.jax.spec import KernelSpec
from jaxpne.search.common import CLOSED
from jaxpne.search.jax import tree as tree_lib
from jaxpne.search.jax.tree import SELECTION_FIELDS, Tree, field_names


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
    num_subgoals: jax.Array  # int32[]: N, goal atoms (width-based PNE: partitions and keys)
    relaxed_atoms: jax.Array  # uint32[W]: the relaxed plan's atoms R (novelty partition "relaxed"; else 0)
    num_relaxed: jax.Array  # int32[]: |R| (relaxed_recompute: the most #r counted)
    relaxed_pre_atoms: jax.Array  # int32[A, P]: relaxed_recompute, relaxed.relaxed_index_arrays (else [1, 1])
    relaxed_adders: jax.Array  # int32[F, K]: likewise
    # beyond STRIPS (Task's module docstring); zero-size for a STRIPS task, which then traces to the
    # STRIPS successor alone (the shapes are static)
    eff_pos: jax.Array  # uint32[A, E, W]: the conditional effects of each action, E = most of one action
    eff_neg: jax.Array  # uint32[A, E, W]
    eff_add: jax.Array  # uint32[A, E, W]
    eff_del: jax.Array  # uint32[A, E, W]
    axiom_pos: jax.Array  # uint32[R, W]
    axiom_neg: jax.Array  # uint32[R, W]
    axiom_head: jax.Array  # uint32[R, W]: the head's bit
    axiom_layer: jax.Array  # int32[R]
    num_layers: jax.Array  # int32[]
    derived: jax.Array  # uint32[W]: the derived atoms


def is_strips(task: TaskArrays) -> bool:
    """Static: no conditional effects and no axioms (the successor is the STRIPS one)."""
    return task.eff_pos.shape[1] == 0 and task.axiom_pos.shape[0] == 0


def _or_reduce(x: jax.Array, axis: int) -> jax.Array:
    return jax.lax.reduce(x, jnp.uint32(0), jax.lax.bitwise_or, (axis,))


def successor_states(task: TaskArrays, state: jax.Array, acts: jax.Array) -> jax.Array:
    """``uint32[k, W]``: the successors of ``state`` under ``acts: int32[k]`` (as ``Task.successors``):
    conditional effects fire on ``state``, then the axioms are evaluated."""
    delete, add = task.delete[acts], task.add[acts]
    if task.eff_pos.shape[1]:
        pos, neg = task.eff_pos[acts], task.eff_neg[acts]  # [k, E, W]
        fires = (jnp.all((state & pos) == pos, axis=-1) & jnp.all((state & neg) == 0, axis=-1))[..., None]
        delete = delete | _or_reduce(jnp.where(fires, task.eff_del[acts], jnp.uint32(0)), 1)
        add = add | _or_reduce(jnp.where(fires, task.eff_add[acts], jnp.uint32(0)), 1)
    succ = (state & ~delete) | add
    return derive_states(task, succ) if task.axiom_pos.shape[0] else succ


def derive_states(task: TaskArrays, states: jax.Array) -> jax.Array:
    """``states: uint32[k, W]`` with the derived atoms recomputed: layer by layer, the layer's rules
    fire until nothing changes (as ``Task.derive``)."""
    pos, neg, head = task.axiom_pos[None], task.axiom_neg[None], task.axiom_head[None]

    def layer(k, s):
        active = (task.axiom_layer == k)[None, :]

        def step(carry):
            s, _ = carry
            fire = active & jnp.all((s[:, None, :] & pos) == pos, axis=-1) & jnp.all((s[:, None, :] & neg) == 0, axis=-1)
            new = s | _or_reduce(jnp.where(fire[..., None], head, jnp.uint32(0)), 1)
            return new, jnp.any(new != s)

        return jax.lax.while_loop(lambda c: c[1], step, (s, jnp.bool_(True)))[0]

    return jax.lax.fori_loop(0, task.num_layers, layer, states & ~task.derived)


class LaneParams(NamedTuple):
    """The settings of one search (one lane of a batch)."""

    beta: jax.Array  # int32[]
    c2: jax.Array  # float32[]: c ** 2
    max_nodes: jax.Array  # int32[]
    seed_mix: jax.Array  # uint32[]: 0 = deterministic tie-break
    penalty_table: jax.Array  # float32[C + 1]: sigma ** kappa
    action_keys: jax.Array  # int32[A]: sigma key of each action (itself or its schema)
    anytime: jax.Array  # bool[]: go on after a goal node (goal nodes stay closed)
    fail_threshold: jax.Array  # uint32[A]: stochastic outcomes, action fails iff its bits < this (0: never)
    novelty_by_level: jax.Array  # bool[]: width-based PNE partitions by level (else by true goal atoms)
    novelty_by_relaxed: jax.Array  # bool[]: ... by (true goal atoms, relaxed-plan atoms on the path)
    novelty_partitions: jax.Array  # int32[]: tables this lane uses (the pairs (#g, #r) share them modulo this)
    novelty_count_cap: jax.Array  # int32[]: novelty_order "count": new atoms counted up to this in the key (0: not)
    newest_first: jax.Array  # bool[]: tie_break "newest": a node's priority is its index (common.tiebreak_priority)


class Expansion(NamedTuple):
    """What the loop needs to know about one expansion."""

    applicable: jax.Array  # bool[A]: applicable before action reduction (for A / I)
    goal_slot: jax.Array  # int32[]: slot of the first child holding the goal, C if none
    max_subgoals: jax.Array  # int32[]: most goal atoms in a child's state (0 if no child)
    overflow: jax.Array  # bool[]: a child did not fit (never, with a correctly sized buffer)
    level_gain: jax.Array  # int32[3]: children at the parent's level - 1, level, level + 1
    child_top: jax.Array  # int32[]: highest level among the children (goal children too), -1 if none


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


CHUNK = 32  # children written per block update (see expand)


class RunningCount(NamedTuple):
    """The running count of a mask ``bool[A]`` (``A`` a multiple of 32), kept packed: the mask's bits
    in ``words: uint32[A / 32]`` and ``before: int32[A / 32]``, the true entries in earlier words.
    :func:`nth_true` reads it for the ~32 children of a chunk instead of materializing all ``A``
    counts each expansion (``jnp.cumsum`` over ``A`` lowered to a chain of many small ops, 11 us at
    A = 1024; float32 matrix products were split over two threads by XLA's cost model; all ``A``
    counts by bit counts were ~10 % of an expansion compiled as one kernel; docs/performance.md,
    "Cost per expansion")."""

    words: jax.Array
    before: jax.Array


def running_count(mask: jax.Array) -> RunningCount:
    """The :class:`RunningCount` of ``mask: bool[A]``."""
    rows = mask.shape[0] // 32
    bit = jnp.arange(32, dtype=jnp.uint32)
    words = jnp.sum(jnp.where(mask.reshape(rows, 32), jnp.uint32(1) << bit, jnp.uint32(0)), axis=1,
                    dtype=jnp.uint32)  # distinct bits: the sum is the OR
    per_word = jax.lax.population_count(words).astype(jnp.int32)
    return RunningCount(words, jnp.cumsum(per_word) - per_word)


def nth_true(counts: RunningCount, r: jax.Array) -> jax.Array:
    """Index of the ``(r + 1)``-th true entry of the mask whose running count is ``counts``, for every
    entry of ``r: int32[...]`` (``r >= 0``); ``A`` where the mask has at most ``r`` true entries.

    Its word, then its bit, each by counting (``A / 32`` and 32 comparisons per entry), so the loop
    body holds no scatter: XLA:CPU compiles a while loop into one kernel only when its body has none
    (``compile_cache``, ``WHOLE_LOOP_OPTION``), and the compaction of the children by a scatter kept
    the search loop op by op (docs/performance.md, "Cost per expansion"). (A binary search over the
    count, ~11 dependent steps, compiled 1.5x slower.)
    """
    # the word holding it: the last word with at most r true entries before it (r >= 0)
    w = jnp.sum(counts.before <= r[..., None], axis=-1, dtype=jnp.int32) - 1
    skip = r - counts.before[w]  # true entries of that word before it
    up_to = (jnp.uint32(2) << jnp.arange(32, dtype=jnp.uint32)) - jnp.uint32(1)  # bits 0 .. i
    bit = jnp.sum(jax.lax.population_count(counts.words[w][..., None] & up_to) <= skip[..., None], axis=-1,
                  dtype=jnp.int32)  # 32 if the word holds no more: then w is the last word
    return w * 32 + bit


PENALTY_ROWS = 1024  # sigma values looked up in a slice of the penalty table (see penalty_of)


def penalty_of(table: jax.Array, sigma: jax.Array) -> jax.Array:
    """``table[sigma]`` (``table: float32[C + 1]``, ``sigma`` clamped to ``C``).

    sigma is at most the path length + 1, nearly always far below ``C``: the lookup reads a slice of
    the first ``PENALTY_ROWS`` entries (a gather from the whole table would be split over two
    threads by XLA's cost model, see ``tree.write_block``), and the whole table only when needed.
    """
    last = table.shape[0] - 1
    rows = min(PENALTY_ROWS, table.shape[0])
    sigma = jnp.minimum(sigma, last)
    head = jax.lax.slice_in_dim(table, 0, rows)
    return jax.lax.cond(jnp.max(sigma) < rows, lambda: head[jnp.minimum(sigma, rows - 1)], lambda: table[sigma])


def relaxed_counts(task: TaskArrays, succ: jax.Array, on_path: jax.Array) -> jax.Array:
    """``int32[...]``: each child's ``#r``, the relaxed-plan atoms true in its state (``succ: uint32[..., W]``)
    or on its parent's path (``on_path: uint32[W]``, the union of the path's states)."""
    achieved = (succ | on_path) & task.relaxed_atoms
    return jnp.sum(jax.lax.population_count(achieved), axis=-1, dtype=jnp.int32)


def rate_state(tables: novelty.Tables, task: TaskArrays, lane: LaneParams, width: int, state: jax.Array,
               level: jax.Array, counted: jax.Array) -> tuple[novelty.Tables, jax.Array, jax.Array]:
    """Width-based PNE: one node rated, ``(tables, novelty, selection key)``, its ``state`` recorded in
    its table. The one statement of the JAX rating, for the root (``kernel._novelty_start``) and for
    every child (:func:`rate_novelty`), so the two cannot drift apart; ``novelty.NoveltyTables.rate``
    is the reference's.

    The node's partition (:func:`novelty.partition_of`: true goal atoms, level or the pair (#g, #r))
    picks its table (:func:`novelty.table_slot`); its novelty is read and recorded there, and the key
    counts the atoms new in that table (``novelty_order`` "count"), read before the state is recorded.
    ``counted``: the node's ``#r``, capped here at ``task.num_relaxed`` and read only where the lane
    partitions by ``"relaxed"``.
    """
    seen1, seen2, slot_of, used = tables
    subgoals = jnp.sum(jax.lax.population_count(state & task.goal), dtype=jnp.int32)
    relaxed = jnp.where(lane.novelty_by_relaxed, jnp.minimum(counted, task.num_relaxed), 0)
    part = novelty.partition_of(subgoals, level, lane.novelty_by_level, task.num_subgoals, xp=jnp,
                                by_relaxed=lane.novelty_by_relaxed, relaxed=relaxed, num_relaxed=task.num_relaxed)
    table, slot_of, used = novelty.table_slot(slot_of, used, part, lane.novelty_by_relaxed, lane.novelty_partitions,
                                              xp=jnp)
    new_atoms = novelty.new_atoms_jnp(seen1, table, state)  # read before novelty_jnp records the state
    value, seen1, seen2 = novelty.novelty_jnp(seen1, seen2, width, table, state)
    key = novelty.selection_key(value, subgoals, level, width, task.num_subgoals, xp=jnp, relaxed=relaxed,
                                num_relaxed=jnp.where(lane.novelty_by_relaxed, task.num_relaxed, 0),
                                new_atoms=new_atoms, count_cap=lane.novelty_count_cap)
    return novelty.Tables(seen1, seen2, slot_of, used), value, key


def rate_novelty(tables: novelty.Tables, task: TaskArrays, lane: LaneParams, width: int, running: RunningCount,
                 num_children: jax.Array, child_state, levels: jax.Array,
                 on_path: jax.Array, relaxed_of=None) -> tuple[novelty.Tables, jax.Array, jax.Array]:
    """Width-based PNE: the novelty and the selection key of each child (``int32[A]`` each, 0 where no
    child), rated by :func:`rate_state` one child at a time in creation order, as
    ``novelty.NoveltyTables.rate`` (the reference's) does.

    ``running``: the running count of the created children over the actions (:func:`running_count`),
    whose ``r``-th child's action :func:`nth_true` finds; the loop runs ``num_children`` times.
    ``child_state(actions)`` gives the children's states; ``on_path`` the union of the parent's path
    (for ``#r``, read by the partition "relaxed" only); ``relaxed_of(state)``, where given, the
    child's ``#r`` instead (``#r`` kept per node: :func:`relaxed_children`).
    """
    def one(r, carry):
        *carried, values, keys = carry
        a = jnp.minimum(nth_true(running, r), levels.shape[0] - 1)
        state = child_state(a[None])[0]
        counted = relaxed_counts(task, state, on_path) if relaxed_of is None else relaxed_of(state)
        rated, value, key = rate_state(novelty.Tables(*carried), task, lane, width, state, levels[a], counted)
        return (*rated, values.at[a].set(value), keys.at[a].set(key))

    zeros = jnp.zeros(levels.shape[0], jnp.int32)
    *tables, values, keys = jax.lax.fori_loop(0, num_children, one, (*tables, zeros, zeros))
    return novelty.Tables(*tables), values, keys


def relaxed_children(chosen: Chosen, task: TaskArrays, recompute: bool):
    """``#r`` kept per node (static ``recompute``: option ``relaxed_recompute``): ``(R, base)`` for the
    children of ``chosen.node``, whose ``relaxed_done`` is ``base | (child state & R)``. With ``recompute``
    a node with more true goal atoms than its parent gets the relaxed plan of its own state
    (:func:`relaxed.relaxed_plan_atoms_jnp`) and ``base = 0``; otherwise the children keep the node's.
    The node's rows come from ``chosen`` (read at selection), not from the buffers written here."""
    mask, done = chosen.relaxed_mask, chosen.relaxed_done
    if not recompute:
        return mask, done
    goals = lambda s: jnp.sum(jax.lax.population_count(s & task.goal), dtype=jnp.int32)  # noqa: E731
    raised = (chosen.node != common.ROOT) & (goals(chosen.state) > goals(chosen.parent_state))
    fresh = jax.lax.cond(raised, lambda: relaxed.relaxed_plan_atoms_jnp(
        task.relaxed_pre_atoms, task.relaxed_adders, task.pre_pos, task.add, task.enabled, task.goal, chosen.state),
        lambda: mask)
    return fresh, jnp.where(raised, jnp.uint32(0), done)


def expand(tree: Tree, chosen: Chosen, task: TaskArrays, lane: LaneParams, spec: KernelSpec,
           tables: novelty.Tables | None = None) -> tuple[Tree, Expansion, novelty.Tables | None]:
    """Close ``chosen.node`` and write all its children into the next slots, in action order.

    The node's own fields come from ``chosen`` (read when it was selected), not from the buffers.
    ``spec`` (static): ``novelty_width`` > 0 is width-based PNE, ``tables`` are its novelty tables
    (returned updated); with ``relaxed_recompute`` or ``novelty_prune``, ``#r`` is kept per node
    (``relaxed_mask``, ``relaxed_done``) and the children are rated before they are written (with
    ``novelty_prune`` only those of novelty 1 are written).
    """
    width = spec.novelty_width
    capacity = tree.capacity
    num_actions = task.enabled.shape[0]
    node, others_open, state = chosen.node, chosen.others_open, chosen.state
    node_depth, node_level, node_bridge = chosen.depth, chosen.level, chosen.bridge
    # Only what the level rule and the compaction need is computed for all A actions: applicability
    # and new sub-goals (a few bit operations per word). The children's states, goal tests and sigma
    # are computed per chunk of children below, from the rows of their actions: an expression over
    # all A x W words is re-evaluated by every fusion that reads it, and ~10 such passes (the outcome
    # hash included) were most of an expansion's cost (docs/performance.md, "Cost per expansion").
    applicable = (jnp.all((state & task.pre_pos) == task.pre_pos, axis=-1)
                  & jnp.all((state & task.pre_neg) == 0, axis=-1))
    # a failed action changes nothing (outcomes.py); the hash is skipped where no action can fail
    fails = jax.lax.cond(jnp.any(lane.fail_threshold > 0),
                         lambda: outcomes.failed(lane.fail_threshold, lane.seed_mix, node, jnp.arange(num_actions),
                                                 xp=jnp),
                         lambda: jnp.zeros(num_actions, bool))

    # Beyond STRIPS every successor is computed once per expansion (the axiom fixpoint is a loop:
    # traced once, not in each of the places below that read children's states)
    every_successor = None if is_strips(task) else successor_states(task, state, jnp.arange(num_actions))

    def child_state(acts):
        """``uint32[k, W]``: the successor states of ``acts: int32[k]`` (outcomes included)."""
        if every_successor is None:
            succ = (state & ~task.delete[acts]) | task.add[acts]
        else:
            succ = every_successor[acts]
        return jnp.where(fails[acts][:, None], state[None, :], succ)

    created = applicable & task.enabled
    if spec.prune_repeated:
        tree, repeated = backprop.repeats_on_path(tree, node, node_depth, child_state(jnp.arange(num_actions)))
        created = created & ~repeated
    # a child's new goal atoms are the ones its action adds (the rest of its state is the parent's);
    # with conditional effects or axioms they are read from the children's states
    adds = task.add if every_successor is None else every_successor
    new_subgoal = created & ~fails & jnp.any((adds & task.goal & ~state) != 0, axis=-1)
    reward = new_subgoal.astype(jnp.int32)
    num_children = jnp.sum(created, dtype=jnp.int32)
    levels, bridges = child_levels(lane.beta, node_level, node_bridge, new_subgoal,
                                   created & ~new_subgoal, others_open)
    per_node = spec.keeps_relaxed_per_node  # the children are rated first
    if per_node:
        relaxed_mask, relaxed_base = relaxed_children(chosen, task, spec.relaxed_recompute)
        relaxed_of = lambda s: jnp.sum(jax.lax.population_count(relaxed_base | (s & relaxed_mask)),  # noqa: E731
                                       dtype=jnp.int32)
        tables, novelties, keys = rate_novelty(tables, task, lane, width, running_count(created), num_children,
                                               child_state, levels, jnp.zeros_like(state), relaxed_of)
        if spec.novelty_prune:  # rated and recorded; only the novel ones are created (beta = 0: levels stay 0)
            created = created & (novelties <= 1)
            new_subgoal = new_subgoal & created
            reward = new_subgoal.astype(jnp.int32)
            num_children = jnp.sum(created, dtype=jnp.int32)
            levels, bridges = child_levels(lane.beta, node_level, node_bridge, new_subgoal,
                                           created & ~new_subgoal, others_open)

    # Children go to consecutive slots in action order. Rather than scattering all A actions (most of
    # them no child) into every buffer, the buffers are written in chunks of CHUNK children, whose
    # actions nth_true finds from the running count: ceil(children / CHUNK) in-place block updates
    # per buffer instead of A-wide scatters (A = 1024 at b = 8, where ~10-30 children are typical).
    # Block updates, not scatters: see tree.write_block.
    running = running_count(created)  # the created children, packed (nth_true reads it)
    num_chunks = (num_children + CHUNK - 1) // CHUNK
    size = tree.size
    overflow = size + num_children > capacity

    block = min(CHUNK, capacity)

    def chunk(k):
        """Chunk k: ``(actions int32[B], slots int32[B], valid bool[B], own bool[B], w)``, B = CHUNK. The
        chunk's window of slots starts at ``size + k * CHUNK``, moved back if it would run past the
        buffer (a moved window rewrites earlier children with the same values); ``valid`` marks the
        window's slots that hold a child of this expansion, ``own`` those of this chunk's children."""
        w, slot = tree_lib.block_window(size + k * CHUNK, block, capacity)
        r = slot - size  # rank of the child a slot holds
        valid = (r >= 0) & (r < num_children)
        acts = jnp.minimum(nth_true(running, jnp.maximum(r, 0)), num_actions - 1)
        return acts, slot, valid, valid & (r >= k * CHUNK), w

    def opened_of(acts, states):
        """``(opened, reached)`` of a chunk: goal children, and those open (anytime: goal nodes never are)."""
        reached = jnp.all((states & task.goal) == task.goal, axis=-1)
        return ~(reached & lane.anytime), reached

    # Kept identical in both engines: children take slots size, size + 1, ... in action order, and a
    # child's slot index is its node index (the tie-break hash and the lowest-index rule read it).
    def write_children(k, carry):
        bufs, goal_slot, max_subgoals, level_gain = carry
        acts, slot, valid, own, w = chunk(k)
        states = child_state(acts)
        ones = jnp.ones(block, jnp.int32)
        values = dict(states=states, parent=node * ones, action=acts, depth=(node_depth + 1) * ones,
                      reward=reward[acts], value=reward[acts], visits=ones, level=levels[acts],
                      bridge=bridges[acts])
        if per_node:
            values["relaxed_mask"] = jnp.broadcast_to(relaxed_mask, states.shape)
            values["relaxed_done"] = relaxed_base[None, :] | (states & relaxed_mask[None, :])
        if spec.use_priority:
            values["priority"] = common.tiebreak_priority(lane.seed_mix, slot, xp=jnp, newest_first=lane.newest_first)
        bufs = {name: tree_lib.write_block(buf, w, values[name], valid) if name in values else buf
                for name, buf in bufs.items()}
        opened, reached = opened_of(acts, states)
        subgoals = jnp.sum(jax.lax.population_count(states & task.goal), axis=-1, dtype=jnp.int32)
        # open nodes per level gained: children sit at most one level below or above the parent
        gain = jnp.stack([jnp.sum(own & opened & (levels[acts] == node_level + d), dtype=jnp.int32)
                          for d in (-1, 0, 1)])
        return (bufs, jnp.minimum(goal_slot, jnp.min(jnp.where(valid & reached, slot, capacity))),
                jnp.maximum(max_subgoals, jnp.max(jnp.where(valid, subgoals, 0))), level_gain + gain)

    # every field but sigma / penalty / open_level / novelty (written after the walk, below), best_open
    # and its record (by selection) and size
    late = ("sigma", "penalty", "open_level", "novelty")
    bufs = {name: getattr(tree, name) for name in field_names() if name not in late + SELECTION_FIELDS + ("size",)}
    bufs["first_child"] = bufs["first_child"].at[node].set(size)
    bufs["num_children"] = bufs["num_children"].at[node].set(num_children)
    bufs, goal_slot, max_subgoals, level_gain = jax.lax.fori_loop(
        0, num_chunks, write_children, (bufs, jnp.int32(capacity), jnp.int32(0), jnp.zeros(3, jnp.int32)))
    tree = dataclasses.replace(tree, size=size + num_children, **bufs)
    # The walk runs after parent/action were written and before sigma is: it only reads buffers that
    # nothing writes later in this iteration, so XLA updates everything in place (see backprop.py).
    # Width-based PNE also ORs the path's states in this walk (for #r; the states of the children are
    # already written, so reading ``states`` here costs no copy).
    tree, counts, on_path = backprop.backpropagate_and_count(tree, node, node_depth, num_children,
                                                             jnp.sum(reward), lane.action_keys, num_actions,
                                                             path_states=width > 0 and not per_node)
    if width > 0 and not per_node:
        tables, novelties, keys = rate_novelty(tables, task, lane, width, running, num_children, child_state,
                                               levels, on_path)
    elif width == 0:
        novelties, keys = jnp.zeros(num_actions, jnp.int32), levels

    def write_late(k, bufs):
        acts, _, valid, _, w = chunk(k)
        sigma = 1 + counts[lane.action_keys[acts]]
        prioritized = (lane.beta > 0) & (levels[acts] >= 1)
        penalty = jnp.where(prioritized, penalty_of(lane.penalty_table, jnp.minimum(sigma, capacity)),
                            jnp.float32(1.0))
        opened, _ = opened_of(acts, child_state(acts))
        open_levels = jnp.where(opened, keys[acts], CLOSED)  # open_level holds the selection key
        return tuple(tree_lib.write_block(buf, w, values, valid)
                     for buf, values in zip(bufs, (sigma, penalty, open_levels, novelties[acts])))

    late_bufs = (tree.sigma, tree.penalty, tree.open_level.at[node].set(CLOSED), tree.novelty)
    late_bufs = jax.lax.fori_loop(0, num_chunks, write_late, late_bufs)
    tree = dataclasses.replace(tree, **dict(zip(late, late_bufs)))

    # The highest level among the children, goal children included: it only starts the search for the
    # highest open level (selection.next_top_level), which steps down past levels with no open node.
    child_top = jnp.max(jnp.where(created, levels, CLOSED))
    return tree, Expansion(applicable, goal_slot, max_subgoals, overflow, level_gain, child_top), tables

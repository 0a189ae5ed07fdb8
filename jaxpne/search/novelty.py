"""Novelty tables for width-based PNE (Lipovetzky & Geffner 2012; BFWS 2017), NumPy and jax.numpy.

A node's **novelty** ``w`` is the size of the smallest set of atoms that its state makes true for the
first time among the nodes created before it in the same **partition** (nodes with the same number of
achieved sub-goals, or the same priority level): ``w = 1`` if some atom is new, ``w = 2`` if no atom
but some pair of atoms is new, else ``w = width + 1`` ("not novel"). Nodes are checked one at a time
in creation order; a node is added to its partition's table after its own check, so a sibling created
later sees it.

Tables are bit arrays (``P`` partitions, ``F`` atoms, ``W`` words; atom ``j`` = word ``j // 32``, bit
``j % 32``, as in :mod:`jaxpne.core.bits`):

* width 1: ``seen1: uint32[P, W]``, the atoms true in some node of the partition;
* width 2: ``seen2: uint32[P, F, W]``, row ``i`` = the atoms ``j`` true together with atom ``i`` in
  some node of the partition (row ``i`` holds bit ``i`` itself once ``i`` was seen).

Both engines call the functions here (the ``*_np`` ones in the reference, the ``*_jnp`` ones in the
JAX loop), so the novelty of every node is the same bits in both.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxpne.core import bits
from jaxpne.core.errors import PlanningInputError
from jaxpne.search import common, relaxed

WORD_BITS = 32
# Default memory budget of the width-2 table (the CLI can raise it with the config field).
DEFAULT_TABLE_LIMIT_BYTES = 1 << 30


class NoveltyTableTooLarge(PlanningInputError):
    """The width-2 table of this task does not fit the configured memory budget."""


def table_rows(width: int, num_atoms: int) -> int:
    """Rows ``F`` of the width-2 table: one per atom (1, a placeholder, for width < 2)."""
    return max(1, num_atoms) if width >= 2 else 1


def table_bytes(width: int, num_partitions: int, num_atoms: int, num_words: int) -> int:
    """Bytes of both tables for these sizes (what the search would allocate)."""
    return 4 * num_partitions * num_words * (1 + (table_rows(width, num_atoms) if width >= 2 else 0))


def check_table_fits(width: int, num_partitions: int, num_atoms: int, num_words: int,
                     limit_bytes: int) -> int:
    """Raise :class:`NoveltyTableTooLarge` (naming the size) before anything is allocated."""
    size = table_bytes(width, num_partitions, num_atoms, num_words)
    if size > limit_bytes:
        raise NoveltyTableTooLarge(
            f"novelty width {width}: the table needs {size / 2**20:.1f} MiB ({num_partitions} partitions x "
            f"{num_atoms} atoms x {num_words} words x 4 bytes), over the limit of "
            f"{limit_bytes / 2**20:.1f} MiB; use novelty width 1 or raise novelty_table_limit_mb")
    return size


def empty_tables(width: int, num_partitions: int, num_atoms: int, num_words: int):
    """``(seen1 uint32[P, W], seen2 uint32[P, F, W])``, all zero (NumPy)."""
    return (np.zeros((num_partitions, num_words), np.uint32),
            np.zeros((num_partitions, table_rows(width, num_atoms), num_words), np.uint32))


# --------------------------------------------------------------------------------------------------
# Partitions and the selection key (both engines, ``xp`` = NumPy or jax.numpy)

PARTITIONS = ("subgoals", "level", "relaxed")
# novelty_order "count": the key (w, #g, #r, new atoms, level), the atoms a node makes true for the
# first time in its table counted up to COUNT_CAP ("novelty": (w, #g, #r, level); docs/search.md).
COUNT_CAP = 7
# "relaxed": at most this many tables; the (#g, #r) pairs share them by hashing (default of the config).
DEFAULT_BUCKETS = 512


def num_partitions(num_subgoals: int, partition: str = "subgoals", num_relaxed: int = 0,
                   buckets: int = DEFAULT_BUCKETS, table_bytes_each: int = 0, limit_bytes: int = 0) -> int:
    """``P``: the number of tables.

    ``"subgoals"`` / ``"level"``: partitions 0 .. N + 1 (sub-goal counts 0 .. N; levels 0 .. N + 1,
    higher ones share N + 1). ``"relaxed"``: one per pair (#g, #r), ``(N + 1) (|R| + 1)``, but at
    most ``buckets`` and at most what fits ``limit_bytes`` at ``table_bytes_each`` per table (when
    both are given), never fewer than ``N + 2`` (pairs then share tables, see :func:`table_slot`).
    """
    if partition != "relaxed":
        return num_subgoals + 2
    most = buckets if table_bytes_each <= 0 or limit_bytes <= 0 else min(buckets, limit_bytes // table_bytes_each)
    return min(num_pairs(num_subgoals, num_relaxed), max(most, num_subgoals + 2))


def partition_of(subgoals, level, by_level, num_subgoals, xp=np, by_relaxed=False, relaxed=0, num_relaxed=0):
    """The partition of a node: its number of true goal atoms, or (``by_level``) its level, capped,
    or (``by_relaxed``, BFWS(f5)) the pair (#g, #r) of its true goal atoms and its ``relaxed`` count
    ``#r``, numbered ``#g (|R| + 1) + #r`` (:func:`table_slot` then gives it one of the tables)."""
    pair = subgoals * (num_relaxed + 1) + relaxed
    return xp.where(by_relaxed, pair, xp.where(by_level, xp.minimum(level, num_subgoals + 1), subgoals))


def num_pairs(num_subgoals: int, num_relaxed: int) -> int:
    """The pairs (#g, #r) of the partition ``"relaxed"``: ``(N + 1) (|R| + 1)``."""
    return (num_subgoals + 1) * (num_relaxed + 1)


def table_slot(slot_of, used, partition, by_relaxed, partitions, xp=np):
    """``(table, slot_of, used)``: the table of ``partition``.

    Partitions ``"subgoals"`` and ``"level"`` have a table each (``table = partition``). The pairs of
    ``"relaxed"`` are more than the tables, and only some of them ever hold a node, so each pair gets
    a table when its first node is rated: the next unused one, in the order the pairs first occur
    (``slot_of: int32[pairs]``, -1 until then; ``used`` tables handed out so far). Once all
    ``partitions`` tables are handed out, a new pair shares table ``pair mod partitions``; sharing
    only makes nodes less novel (nothing is pruned), so the search stays complete. NumPy updates
    ``slot_of`` in place; both return it.
    """
    pair = xp.minimum(partition, slot_of.shape[0] - 1)
    fresh = by_relaxed & (slot_of[pair] < 0) & (used < partitions)
    table = xp.where(fresh, used, xp.where(slot_of[pair] >= 0, slot_of[pair], partition % xp.maximum(partitions, 1)))
    if xp is np:
        if fresh:
            slot_of[pair] = used
        return (int(table) if by_relaxed else int(partition)), slot_of, int(used) + int(fresh)
    slot_of = slot_of.at[pair].set(xp.where(fresh, used, slot_of[pair]))
    return xp.where(by_relaxed, table, partition), slot_of, used + fresh.astype(used.dtype)


def selection_key(novelty, subgoals, level, width: int, num_subgoals, xp=np, relaxed=0, num_relaxed=0,
                  new_atoms=0, count_cap=0):
    """The order in which width-based PNE expands open nodes: the highest key first.

    Lexicographic: lower novelty first (a node with a new atom, then a new pair, then the others),
    then more true goal atoms, then (partition ``"relaxed"``: ``relaxed`` = the node's ``#r``, of at
    most ``num_relaxed``) more relaxed-plan atoms achieved on the path, then (``count_cap > 0``,
    ``novelty_order="count"``) more atoms new in the node's table, ``new_atoms`` counted up to
    ``count_cap``, then the higher priority level (capped at ``N + 1``); UCT and the tie-breaks order
    the nodes of one key. With ``count_cap == 0`` the count takes no place in the key (the keys are the
    same numbers as without it). Nodes that are not novel are not pruned: they keep the lowest keys
    and are expanded once nothing better is open, so the search stays complete. With ``width == 0``
    (the paper's mode) the key is the level.
    """
    if width == 0:
        return level
    levels = num_subgoals + 2
    rank = (width + 1) - novelty  # 0 (not novel) .. width (a new atom)
    progress = (rank * (num_subgoals + 1) + subgoals) * (num_relaxed + 1) + relaxed
    progress = progress * (count_cap + 1) + xp.minimum(new_atoms, count_cap)
    return progress * levels + xp.minimum(level, levels - 1)


def key_bound(width: int, num_subgoals: int, num_relaxed: int = 0, count_cap: int = 0) -> int:
    """One more than the largest selection key (the keys are int32 in both engines)."""
    return (width + 1) * (num_subgoals + 1) * (num_relaxed + 1) * (count_cap + 1) * (num_subgoals + 2)


def recomputed_relaxed_bound(width: int, num_subgoals: int, num_atoms: int, count_cap: int = 0) -> int:
    """``relaxed_recompute``: the most ``#r`` counted (a later state's relaxed plan may hold any atom):
    the atoms, or fewer where the selection key would pass the int32 range; both engines count
    ``#r`` up to it (:func:`key_bound`)."""
    per = (width + 1) * (num_subgoals + 1) * (count_cap + 1) * (num_subgoals + 2)
    return max(1, min(num_atoms, (2**31 - 1) // per - 1))


def check_key_range(width: int, num_subgoals: int, num_relaxed: int = 0, count_cap: int = 0) -> None:
    """Refuse (before searching) a task whose selection keys would not fit int32."""
    bound = key_bound(width, num_subgoals, num_relaxed, count_cap)
    if bound > np.iinfo(np.int32).max:
        raise NoveltyTableTooLarge(
            f"novelty width {width}: {num_subgoals} goal atoms and {num_relaxed} relaxed-plan atoms give "
            f"{bound} selection keys, over the int32 range; use novelty_partition 'subgoals'"
            + (" or novelty_order 'novelty'" if count_cap else ""))


def count_cap_of(novelty_order: str) -> int:
    """The ``count_cap`` of :func:`selection_key` for the config's ``novelty_order``."""
    return COUNT_CAP if novelty_order == "count" else 0


def novelty_np(seen1: np.ndarray, seen2: np.ndarray, width: int, partition: int, state: np.ndarray) -> int:
    """Novelty of ``state: uint32[W]`` in ``partition``; records the state in the tables (in place).

    Returns 1 (a new atom), 2 (a new pair, width 2 only) or ``width + 1`` (not novel).
    """
    new_atom = bool(np.any(state & ~seen1[partition]))
    seen1[partition] |= state
    new_pair = False
    if width >= 2:
        atoms = bits.unpack(state)
        rows = seen2[partition, atoms]  # uint32[k, W]: atoms seen together with each true atom
        new_pair = bool(np.any(state[None, :] & ~rows))
        seen2[partition, atoms] = rows | state[None, :]
    return 1 if new_atom else (2 if new_pair else width + 1)


def new_atoms_np(seen1: np.ndarray, partition: int, state: np.ndarray) -> int:
    """Atoms of ``state: uint32[W]`` not yet in ``partition``'s width-1 table (read before
    :func:`novelty_np` records the state): the count of ``novelty_order="count"``."""
    return int(np.bitwise_count(state & ~seen1[partition]).sum())


class NoveltyTables:
    """The reference engine's novelty tables of every partition, and how it rates new nodes
    (``task``: a :class:`jaxpne.core.task.Task`, ``config``: a :class:`SearchConfig`)."""

    def __init__(self, task, config, enabled: np.ndarray | None = None):
        self.width, self.num_subgoals, self.goal = config.novelty, task.num_subgoals, task.goal
        self.by_level = config.novelty_partition == "level"
        # partition "relaxed" (BFWS(f5)): (#g, #r), #r = relaxed-plan atoms achieved on the path
        self.relaxed_atoms = (relaxed.initial_relaxed_atoms(task, enabled) if config.novelty_partition == "relaxed"
                              else None)
        self.num_relaxed = len(bits.unpack(self.relaxed_atoms)) if self.relaxed_atoms is not None else 0
        self.count_cap = count_cap_of(config.novelty_order)
        if self.relaxed_atoms is not None and config.relaxed_recompute:  # a later R may hold any atom
            self.num_relaxed = recomputed_relaxed_bound(self.width, task.num_subgoals, task.num_atoms, self.count_cap)
        self.partitions = num_partitions(task.num_subgoals, config.novelty_partition, self.num_relaxed,
                                         config.novelty_buckets, table_bytes(self.width, 1, task.num_atoms, task.num_words),
                                         int(config.novelty_table_limit_mb * 2**20))
        check_key_range(self.width, task.num_subgoals, self.num_relaxed, self.count_cap)
        check_table_fits(self.width, self.partitions, task.num_atoms, task.num_words,
                         int(config.novelty_table_limit_mb * 2**20))
        self.seen1, self.seen2 = empty_tables(self.width, self.partitions, task.num_atoms, task.num_words)
        self.slot_of = np.full(num_pairs(task.num_subgoals, self.num_relaxed), -1, np.int32)
        self.used = 0

    def rate(self, states: np.ndarray, levels: np.ndarray, on_path: np.ndarray | None = None,
             one_by_one: bool = False, relaxed_atoms: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(novelty int32[k], key int32[k])`` of new nodes ``states: uint32[k, W]``, checked and
        recorded one by one in creation order (a later sibling sees an earlier one). ``on_path``:
        ``uint32[W]``, the atoms true in some state on their parent's path to the root (for ``#r``).

        ``one_by_one``: the plain statement, :func:`table_slot` and :func:`novelty_np` per node in a
        Python loop; otherwise :func:`table_slots_np` and :func:`novelty_batch_np` rate all ``k`` at
        once, with the same values and the same tables afterwards (tests/test_search_novelty.py).
        """
        states = states.reshape(-1, states.shape[-1])
        subgoals = common.count_goal_atoms(states, self.goal).astype(np.int32).reshape(-1)
        counts = np.zeros(len(subgoals), np.int32)
        by_relaxed = self.relaxed_atoms is not None
        if by_relaxed:  # #r: relaxed-plan atoms true on the path, the node included
            counts = common.count_goal_atoms(states | on_path[None, :],
                                             self.relaxed_atoms if relaxed_atoms is None else relaxed_atoms
                                             ).astype(np.int32).reshape(-1)
            counts = np.minimum(counts, self.num_relaxed)  # relaxed_recompute: up to its bound
        levels = np.asarray(levels, np.int32)
        parts = np.asarray(partition_of(subgoals, levels, self.by_level, self.num_subgoals, by_relaxed=by_relaxed,
                                        relaxed=counts, num_relaxed=self.num_relaxed), np.int64)
        if one_by_one:
            values, new_atoms = np.zeros(len(subgoals), np.int32), np.zeros(len(subgoals), np.int32)
            for i, (state, part) in enumerate(zip(states, parts.tolist())):
                table, self.slot_of, self.used = table_slot(self.slot_of, self.used, part, by_relaxed,
                                                            self.partitions)
                new_atoms[i] = new_atoms_np(self.seen1, table, state)
                values[i] = novelty_np(self.seen1, self.seen2, self.width, table, state)
        else:
            tables = parts
            if by_relaxed:
                tables, self.used = table_slots_np(self.slot_of, self.used, parts, self.partitions)
            values, new_atoms = novelty_batch_np(self.seen1, self.seen2, self.width, tables, states,
                                                 with_new_atoms=True)
        keys = selection_key(values, subgoals, levels, self.width, self.num_subgoals, relaxed=counts,
                             num_relaxed=self.num_relaxed, new_atoms=new_atoms, count_cap=self.count_cap)
        return values, keys.astype(np.int32)


def table_slots_np(slot_of: np.ndarray, used: int, partitions_of: np.ndarray, partitions: int) -> tuple[np.ndarray, int]:
    """:func:`table_slot` (partition ``"relaxed"``) of ``k`` nodes in creation order at once:
    ``(tables int64[k], used)``, ``slot_of`` updated in place.

    The same as the loop: the pairs without a table get the next unused ones in the order of their
    first node, until the tables run out; every node then reads its pair's table, or shares
    ``pair mod partitions`` when its pair got none.
    """
    pair = np.minimum(partitions_of, slot_of.shape[0] - 1)
    if used < partitions and (slot_of[pair] < 0).any():
        for p in dict.fromkeys(pair[slot_of[pair] < 0].tolist()):  # first occurrences, in order
            if used >= partitions:
                break
            slot_of[p] = used
            used += 1
    slot = slot_of[pair]
    return np.where(slot >= 0, slot, partitions_of % max(partitions, 1)), used


def unpack_rows(words: np.ndarray) -> np.ndarray:
    """``bool[n, 32 W]``: bit ``j`` of row ``i`` of ``words: uint32[n, W]`` (atom ``j``, as :func:`bits.unpack`)."""
    return np.unpackbits(np.ascontiguousarray(words, np.uint32).view(np.uint8), axis=1, bitorder="little").view(bool)


def record_in_order(table: np.ndarray, rows: np.ndarray, states: np.ndarray) -> np.ndarray:
    """Record ``states: uint32[m, W]`` in order into the rows ``rows: int64[m]`` of ``table:
    uint32[R, W]`` (``table[rows[j]] |= states[j]``, one after the other); returns ``uint32[m, W]``,
    what state ``j`` met there: the row at the start OR the states recorded into it before ``j``.

    A segmented prefix OR (Hillis-Steele over the states sorted stably by row, so that each row's run
    keeps their order: log2 of the longest run steps) replaces the loop.
    """
    order = np.argsort(rows, kind="stable")
    slot, cover = rows[order], states[order]  # cover: the run's states up to and including this one
    met = table[slot]
    same = slot[1:] == slot[:-1]
    if same.any():
        shift = 1
        while shift < len(slot):
            step = slot[shift:] == slot[:-shift]
            if not step.any():
                break
            cover[shift:] |= np.where(step[:, None], cover[:-shift], np.uint32(0))
            shift *= 2
        met[1:] |= np.where(same[:, None], cover[:-1], np.uint32(0))
        last = np.flatnonzero(~same).tolist() + [len(slot) - 1]
        table[slot[last]] |= cover[last]
    else:
        table[slot] |= cover
    out = np.empty_like(met)
    out[order] = met
    return out


def novelty_batch_np(seen1: np.ndarray, seen2: np.ndarray, width: int, tables: np.ndarray,
                     states: np.ndarray, with_new_atoms: bool = False):
    """:func:`novelty_np` of ``states: uint32[k, W]`` in row order (row ``i`` in table ``tables[i]``),
    without a Python step per row: ``int32[k]``, the tables updated in place exactly as the loop does.
    ``with_new_atoms``: also return :func:`new_atoms_np` of each row (``(values, counts int32[k])``).

    Why it is exact: row ``i`` meets its table as it was before the first row OR the states of the
    earlier rows of the same table (every row records all its atoms, and for width 2 all its pairs,
    novel or not): :func:`record_in_order` gives exactly that, for ``seen1[t]`` and for each
    ``seen2[t, a]`` of a true atom ``a``. A row whose atoms (and pairs) are all in the table at the
    start is not novel and records nothing new, so only the other rows take part.
    """
    tables = np.asarray(tables, np.int64)
    fresh = ((states & ~seen1[tables]) != 0).any(axis=1)
    new_atom, counts = np.zeros(len(states), bool), np.zeros(len(states), np.int32)
    if fresh.any():
        unseen = states[fresh] & ~record_in_order(seen1, tables[fresh], states[fresh])
        new_atom[fresh] = (unseen != 0).any(axis=1)
        counts[fresh] = np.bitwise_count(unseen).sum(axis=1)
    if width < 2:
        values = np.where(new_atom, 1, width + 1).astype(np.int32)
        return (values, counts) if with_new_atoms else values
    row, atom = np.nonzero(unpack_rows(states))  # every (row, true atom): table row seen2[t, atom]
    fresh = ((states[row] & ~seen2[tables[row], atom]) != 0).any(axis=1)
    new_pair = np.zeros(len(states), bool)
    if fresh.any():
        row, atom = row[fresh], atom[fresh]
        pairs = seen2.reshape(-1, seen2.shape[-1])  # row t * F + a: seen2[t, a] (a view: recorded in place)
        met = record_in_order(pairs, tables[row] * seen2.shape[1] + atom, states[row])
        new_pair[row[((states[row] & ~met) != 0).any(axis=1)]] = True
    values = np.where(new_atom, 1, np.where(new_pair, 2, width + 1)).astype(np.int32)
    return (values, counts) if with_new_atoms else values


# --------------------------------------------------------------------------------------------------
# jax.numpy (JAX engine): the same function on fixed shapes


class Tables(NamedTuple):
    """The novelty tables in the JAX loop's state (``F = 32 W`` rows for width 2, else 1)."""

    seen1: object  # uint32[P, W]
    seen2: object  # uint32[P, F, W]
    slot_of: object  # int32[pairs]: partition "relaxed": the table of each pair (#g, #r), -1 = none yet
    used: object  # int32[]: tables handed out


def new_atoms_jnp(seen1, partition, state):
    """:func:`new_atoms_np` on a ``jax.Array`` table (``int32[]``; read before :func:`novelty_jnp`)."""
    import jax
    import jax.numpy as jnp

    return jnp.sum(jax.lax.population_count(state & ~seen1[partition]), dtype=jnp.int32)


def novelty_jnp(seen1, seen2, width: int, partition, state):
    """:func:`novelty_np` on ``jax.Array`` tables; returns ``(novelty int32[], seen1, seen2)``.

    ``width`` is static. For width 2 the partition's rows ``uint32[F, W]`` are read and written as
    one slab (``F * W`` words per node: every row of a true atom gains the state).
    """
    import jax
    import jax.numpy as jnp

    new_atom = jnp.any((state & ~seen1[partition]) != 0)
    seen1 = seen1.at[partition].set(seen1[partition] | state)
    new_pair = jnp.bool_(False)
    if width >= 2:
        rows = seen2[partition]  # uint32[F, W]
        true_atoms = bits.atoms_true_jnp(state, rows.shape[0])[:, None]
        new_pair = jnp.any(true_atoms & ((state[None, :] & ~rows) != 0))
        # without a new pair the update would change nothing: skip the slab write (most nodes)
        seen2 = jax.lax.cond(new_pair, lambda t: t.at[partition].set(jnp.where(true_atoms, rows | state[None, :], rows)),
                             lambda t: t, seen2)
    novelty = jnp.where(new_atom, 1, jnp.where(new_pair, 2, width + 1)).astype(jnp.int32)
    return novelty, seen1, seen2

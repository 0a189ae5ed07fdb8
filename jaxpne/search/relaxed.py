"""The relaxed plan of the initial state, for the ``#r`` counter of width-based PNE (BFWS(f5),
Lipovetzky & Geffner 2017).

The relaxed plan is extracted once, before the search, from the additive heuristic ``h_add``
(Bonet & Geffner 2001) with delete effects ignored: every goal atom that the initial state lacks,
and every precondition of a chosen action that it lacks, gets its best supporter (the adder of the
lowest ``1 + sum of h_add of its preconditions``; ties to the lowest action index, so the result is
deterministic). The **relaxed-plan atoms** ``R`` are the atoms the chosen actions add that the
initial state lacks: the atoms a plan of the relaxed task makes true on its way to the goal (the
set LAPKT's BFWS counts). A node's ``#r`` is the number of atoms of ``R`` made true somewhere on
the path from the root to it (the node's state included), so it never decreases along a path and
tells apart steps toward the goal that are not themselves goal atoms (a bearing picked up, a
bearing returned to its slot).

Everything here is NumPy and runs once per task; both engines read the same mask. With
``SearchConfig.relaxed_recompute`` (BFWS(f5) as LAPKT keeps it) a node that has more true goal atoms
than its parent gets its own relaxed plan, from its state, and its descendants count ``#r`` against
that one; the reference engine calls :func:`relaxed_plan_atoms` with the node's state, the JAX
engine :func:`relaxed_plan_atoms_jnp` (the same sets, tests/test_search_relaxed.py).
"""

from __future__ import annotations

import numpy as np

from jaxpne.core import bits
from jaxpne.core.task import Task

UNREACHED = np.iinfo(np.int64).max // 4  # h_add of an atom that no relaxed plan reaches
# h_add of a reached atom is capped here, so that the JAX engine's int32 sums are exact (below 2^31);
# the cap is far above any cost met (a cost counts actions of a relaxed plan).
COST_CAP = 2**30 - 1


def _atom_matrix(masks: np.ndarray, num_atoms: int) -> np.ndarray:
    """``bool[A, F]`` from ``uint32[A, W]`` bit masks."""
    flags = np.unpackbits(np.ascontiguousarray(masks).view(np.uint8), axis=-1, bitorder="little")
    return flags[:, :num_atoms].astype(bool)


def relaxed_rows(task: Task, enabled: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(pre bool[A', F], add bool[A', F], enabled bool[A'])`` of the relaxed task: the actions, then
    (beyond STRIPS) each conditional effect as an action of its own (its action's precondition and
    its condition's positive atoms; enabled with its action) and each axiom rule (its positive body,
    its head). For a STRIPS task ``A' = A``."""
    pre, add = task.pre_pos, task.add
    if task.is_strips:
        return _atom_matrix(pre, task.num_atoms), _atom_matrix(add, task.num_atoms), enabled
    heads = np.zeros((len(task.axiom_head), task.num_words), np.uint32)
    heads[np.arange(len(task.axiom_head)), task.axiom_head // bits.WORD_BITS] = (
        np.uint32(1) << (task.axiom_head % bits.WORD_BITS).astype(np.uint32))
    pre = np.concatenate([pre, task.pre_pos[task.cond_action] | task.cond_pos, task.axiom_pos])
    add = np.concatenate([add, task.cond_add, heads])
    enabled = np.concatenate([enabled, enabled[task.cond_action], np.ones(len(heads), bool)])
    return _atom_matrix(pre, task.num_atoms), _atom_matrix(add, task.num_atoms), enabled


def h_add_costs(task: Task, enabled: np.ndarray, state: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(atom costs int64[F], action costs int64[A])`` of ``h_add`` from ``state`` (the initial state
    by default), over the ``enabled`` actions (``UNREACHED`` where no relaxed plan reaches;
    ``A'``: :func:`relaxed_rows`)."""
    pre, add, enabled = relaxed_rows(task, enabled)
    atom = np.full(task.num_atoms, UNREACHED, np.int64)
    atom[np.asarray(bits.unpack(task.init if state is None else state), dtype=np.int64)] = 0
    while True:
        reached = atom < UNREACHED
        usable = enabled & ~(pre & ~reached[None, :]).any(axis=1)
        action = np.where(usable, np.minimum(1 + (pre * np.where(reached, atom, 0)[None, :]).sum(axis=1), COST_CAP),
                          UNREACHED)
        best = np.where(add, action[:, None], UNREACHED).min(axis=0, initial=UNREACHED)
        improved = np.minimum(atom, best)
        if np.array_equal(improved, atom):
            return atom, action
        atom = improved


def relaxed_plan_atoms(task: Task, enabled: np.ndarray | None = None, state: np.ndarray | None = None) -> np.ndarray:
    """``uint32[W]``: the atoms ``R`` that the relaxed plan of ``state`` (the initial state by default)
    adds and that state lacks (empty if the goal is not relaxed-reachable). ``enabled: bool[A]`` =
    the actions the search may use (action reduction), all by default."""
    enabled = np.ones(task.num_actions, bool) if enabled is None else np.asarray(enabled, bool)
    atom_cost, action_cost = h_add_costs(task, enabled, state)
    pre, add, _ = relaxed_rows(task, enabled)
    in_init = np.zeros(task.num_atoms, bool)
    in_init[np.asarray(bits.unpack(task.init if state is None else state), dtype=np.int64)] = True
    goals = bits.unpack(task.goal)
    if any(atom_cost[g] >= UNREACHED for g in goals):
        return np.zeros(task.num_words, np.uint32)
    chosen = np.zeros(len(action_cost), bool)
    supported = in_init.copy()
    pending = [g for g in goals if not in_init[g]]
    while pending:
        p = pending.pop()
        if supported[p]:
            continue
        supported[p] = True
        # the best supporter: lowest action cost among the adders (argmin takes the lowest index)
        a = int(np.argmin(np.where(add[:, p], action_cost, UNREACHED)))
        if not chosen[a]:
            chosen[a] = True
            pending.extend(int(q) for q in np.flatnonzero(pre[a] & ~supported))
    atoms = add[chosen].any(axis=0) & ~in_init
    return bits.pack(np.flatnonzero(atoms).tolist(), task.num_words)


def relaxed_index_arrays(pre_pos: np.ndarray, add: np.ndarray, num_atoms: int) -> tuple[np.ndarray, np.ndarray]:
    """The JAX engine's view of the relaxed task (padded masks ``uint32[A, W]``): ``pre_atoms int32[A, P]``
    (each action's positive preconditions, padded with ``num_atoms``, an atom of cost 0) and
    ``adders int32[F, K]`` (each atom's adders in increasing action order, padded with ``A``, an action
    that is never usable); ``F`` = ``num_atoms``."""
    pre = _atom_matrix(pre_pos, num_atoms)
    adds = _atom_matrix(add, num_atoms)
    num_actions = pre.shape[0]
    return _rows_of(pre, num_atoms), _rows_of(adds.T, num_actions)


def _rows_of(matrix: np.ndarray, pad: int) -> np.ndarray:
    """``int32[R, M]``: the column indices of each row's true entries, in increasing order, padded with
    ``pad`` (``M`` = the most in a row, at least 1)."""
    rows, cols = np.nonzero(matrix)  # row-major: each row's columns in increasing order
    counts = matrix.sum(axis=1)
    width = max(1, int(counts.max(initial=0)))
    out = np.full((matrix.shape[0], width), pad, np.int32)
    start = np.cumsum(counts) - counts
    out[rows, np.arange(len(rows)) - start[rows]] = cols
    return out


class RelaxedTask:
    """The relaxed task of ``task`` as index arrays (:func:`relaxed_index_arrays`), for the relaxed
    plans of many states: the reference engine's ``relaxed_recompute``. :meth:`atoms` computes
    :func:`relaxed_plan_atoms` (the same set) the way :func:`relaxed_plan_atoms_jnp` does, in NumPy:
    a gather over each action's few preconditions and each atom's adders instead of ``A x F`` matrices
    (tens of times faster on the wide IPC set's larger tasks)."""

    def __init__(self, task: Task, enabled: np.ndarray | None = None):
        self.num_atoms = task.num_atoms
        self.pre_atoms, self.adders = relaxed_index_arrays(task.pre_pos, task.add, task.num_atoms)
        self.enabled = np.ones(task.num_actions, bool) if enabled is None else np.asarray(enabled, bool)
        self.pre_pos, self.add, self.goal = task.pre_pos, task.add, task.goal
        self.goal_atoms = _atom_matrix(task.goal[None, :], task.num_atoms)[0]
        # Each atom's adders as one flat run per atom (atom order, then increasing action index): the
        # minima over the runs (np.minimum.reduceat) read each adder once, where the padded
        # ``adders int32[F, K]`` gather reads K = the most adders of any atom for every atom (blocks-12:
        # 312 adders against 181 x 156 padded entries; most of this method's time).
        real = self.adders < task.num_actions
        counts = real.sum(axis=1)
        self._adder_flat = self.adders[real].astype(np.int64)  # row-major: each run in increasing order
        self._adder_atom = np.repeat(np.arange(task.num_atoms), counts)
        self._has_adders = counts > 0
        self._run_starts = (np.cumsum(counts) - counts)[self._has_adders]

    def _best_adders(self, action: np.ndarray, unreached: int) -> np.ndarray:
        """``int64[F]``: each atom's lowest adder cost (``unreached`` without an adder)."""
        best = np.full(self.num_atoms, unreached, np.int64)
        if len(self._adder_flat):
            best[self._has_adders] = np.minimum.reduceat(action[self._adder_flat], self._run_starts)
        return best

    def _supporters(self, action: np.ndarray, best: np.ndarray) -> np.ndarray:
        """``int64[F]``: each atom's best supporter, the first (lowest-index) adder of the lowest cost;
        the last action for an atom without adders (no relaxed plan needs one), as the padded
        statement gives."""
        supporter = np.full(self.num_atoms, len(self.enabled) - 1, np.int64)
        if len(self._adder_flat):
            ties = action[self._adder_flat] == best[self._adder_atom]
            at = np.where(ties, np.arange(len(self._adder_flat)), len(self._adder_flat))
            first = np.minimum.reduceat(at, self._run_starts)  # each run holds its minimum: never the pad
            supporter[self._has_adders] = self._adder_flat[first]
        return supporter

    def atoms(self, state: np.ndarray) -> np.ndarray:
        unreached = COST_CAP + 1
        in_state = _atom_matrix(state[None, :], self.num_atoms)[0]
        atom = np.where(in_state, 0, unreached).astype(np.int64)

        def action_costs(atom):
            pre_cost = np.append(atom, 0)[self.pre_atoms]
            usable = self.enabled & (pre_cost < unreached).all(axis=1)
            return np.where(usable, np.minimum(1 + pre_cost.sum(axis=1), COST_CAP), unreached)

        while True:
            improved = np.minimum(atom, self._best_adders(action_costs(atom), unreached))
            if np.array_equal(improved, atom):
                break
            atom = improved
        if (self.goal_atoms & (atom >= unreached)).any():
            return np.zeros_like(state)
        action = action_costs(atom)
        supporter = self._supporters(action, self._best_adders(action, unreached))
        needed = self.goal_atoms & ~in_state
        while True:
            words = np.bitwise_or.reduce(np.where(needed[:, None], self.pre_pos[supporter], np.uint32(0)), axis=0)
            more = needed | (_atom_matrix(words[None, :], self.num_atoms)[0] & ~in_state)
            if np.array_equal(more, needed):
                break
            needed = more
        return np.bitwise_or.reduce(np.where(needed[:, None], self.add[supporter], np.uint32(0)), axis=0) & ~state


def initial_relaxed_atoms(task: Task, enabled: np.ndarray | None = None) -> np.ndarray:
    """What both engines use for ``R`` of the initial state: :func:`relaxed_plan_atoms`'s set, computed
    by :class:`RelaxedTask` (the ``A x F`` matrices of the plain statement took 5 s on logistics98
    prob10, 6 900 actions x 1 379 atoms; the gathers a fraction of that)."""
    return RelaxedTask(task, enabled).atoms(task.init)


def relaxed_plan_atoms_jnp(pre_atoms, adders, pre_pos, add, enabled, goal, state):
    """:func:`relaxed_plan_atoms` of ``state: uint32[W]`` in jax.numpy, the same set: ``h_add`` as a
    fixed point (every atom's best adder, every usable action's ``1 + sum`` of its preconditions, in
    int32, capped at :data:`COST_CAP`), then the best supporters' closure from the goal atoms the state
    lacks. ``pre_atoms``, ``adders``: :func:`relaxed_index_arrays`; ``pre_pos``, ``add``: ``uint32[A, W]``;
    ``enabled: bool[A]``, ``goal: uint32[W]``. No scatter: the search loop stays one kernel."""
    import jax
    import jax.numpy as jnp

    num_atoms = adders.shape[0]
    num_actions = pre_atoms.shape[0]
    unreached = jnp.int32(COST_CAP + 1)
    in_state = bits.atoms_true_jnp(state, num_atoms)
    atom0 = jnp.where(in_state, 0, unreached).astype(jnp.int32)

    def action_costs(atom):
        padded = jnp.concatenate([atom, jnp.zeros(1, jnp.int32)])  # index F: the padding, cost 0
        pre_cost = padded[pre_atoms]  # int32[A, P]
        usable = enabled & jnp.all(pre_cost < unreached, axis=1)

        def add_one(acc, column):
            return jnp.minimum(acc + column, COST_CAP), None

        total, _ = jax.lax.scan(add_one, jnp.ones(num_actions, jnp.int32), pre_cost.T)
        return jnp.where(usable, total, unreached)

    def best_of(action):
        padded = jnp.concatenate([action, jnp.full(1, unreached, jnp.int32)])  # index A: never usable
        costs = padded[adders]  # int32[F, K]
        return costs

    def step(carry):
        atom, _ = carry
        best = jnp.min(best_of(action_costs(atom)), axis=1)
        improved = jnp.minimum(atom, best)
        return improved, jnp.any(improved != atom)

    atom, _ = jax.lax.while_loop(lambda c: c[1], step, (atom0, jnp.bool_(True)))
    action = action_costs(atom)
    costs = best_of(action)
    # the best supporter: the lowest cost among the adders, the first (lowest action index) of those
    first = jnp.argmax(costs == jnp.min(costs, axis=1, keepdims=True), axis=1)
    supporter = jnp.minimum(jnp.take_along_axis(adders, first[:, None], axis=1)[:, 0], num_actions - 1)
    goal_atoms = bits.atoms_true_jnp(goal, num_atoms)
    reachable = ~jnp.any(goal_atoms & (atom >= unreached))
    needed0 = goal_atoms & ~in_state

    def grow(carry):
        needed, _ = carry
        words = jnp.bitwise_or.reduce(jnp.where(needed[:, None], pre_pos[supporter], jnp.uint32(0)), axis=0)
        more = needed | (bits.atoms_true_jnp(words, num_atoms) & ~in_state)
        return more, jnp.any(more != needed)

    needed, _ = jax.lax.while_loop(lambda c: c[1], grow, (needed0, jnp.bool_(True)))
    atoms = jnp.bitwise_or.reduce(jnp.where(needed[:, None], add[supporter], jnp.uint32(0)), axis=0) & ~state
    return jnp.where(reachable, atoms, jnp.uint32(0))

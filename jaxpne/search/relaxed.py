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

Everything here is NumPy and runs once per task; both engines read the same mask.
"""

from __future__ import annotations

import numpy as np

from jaxpne import bits
from jaxpne.task import Task

UNREACHED = np.iinfo(np.int64).max // 4  # h_add of an atom that no relaxed plan reaches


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


def h_add_costs(task: Task, enabled: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(atom costs int64[F], action costs int64[A'])`` of ``h_add`` from the initial state, over the
    ``enabled`` actions (``UNREACHED`` where no relaxed plan reaches; ``A'``: :func:`relaxed_rows`)."""
    pre, add, enabled = relaxed_rows(task, enabled)
    atom = np.full(task.num_atoms, UNREACHED, np.int64)
    atom[np.asarray(bits.unpack(task.init), dtype=np.int64)] = 0
    while True:
        reached = atom < UNREACHED
        usable = enabled & ~(pre & ~reached[None, :]).any(axis=1)
        action = np.where(usable, 1 + (pre * np.where(reached, atom, 0)[None, :]).sum(axis=1), UNREACHED)
        best = np.where(add, action[:, None], UNREACHED).min(axis=0, initial=UNREACHED)
        improved = np.minimum(atom, best)
        if np.array_equal(improved, atom):
            return atom, action
        atom = improved


def relaxed_plan_atoms(task: Task, enabled: np.ndarray | None = None) -> np.ndarray:
    """``uint32[W]``: the atoms ``R`` that the relaxed plan of the initial state adds and the initial
    state lacks (empty if the goal is not relaxed-reachable). ``enabled: bool[A]`` = the actions the
    search may use (action reduction), all by default."""
    enabled = np.ones(task.num_actions, bool) if enabled is None else np.asarray(enabled, bool)
    atom_cost, action_cost = h_add_costs(task, enabled)
    pre, add, _ = relaxed_rows(task, enabled)
    in_init = np.zeros(task.num_atoms, bool)
    in_init[np.asarray(bits.unpack(task.init), dtype=np.int64)] = True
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

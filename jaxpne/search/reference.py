"""MCTS with prioritized node expansion (Algorithm 1 of the paper), plain Python/NumPy: the reference.

The routines carry the paper's names (``choose_node``, ``find_actions``, ``simulate_action``,
``backpropagate``, ``get_path``) and cite their line of Algorithm 1; :func:`search` is the loop of
lines 1-29. ``docs/search.md`` ("Semantics") states in words what every engine implements; the NumPy
engine (:mod:`jaxpne.search.numpy_engine`) and the JAX engine must agree with this module node for
node. Node ``i`` is row ``i`` of the arrays in :class:`ReferenceTree` (creation order).

This module is the oracle, so it holds the direct statement only: ``choose_node`` scans every open
node at every iteration, and nothing here is tuned for speed. The NumPy engine runs this same loop
with a faster selection of the same node (:func:`search`'s ``selection``); this module imports
nothing of it.

One iteration:
  1. ``choose_node``: among open nodes take those of the highest level (width-based PNE: the
     highest selection key, :func:`novelty.selection_key`), then the largest UCT, ties to
     the largest tie-break priority, then the lowest index.
  2. Close it; its children are all applicable, kept (action reduction) actions, created in action order.
  3. Each child: ``r = 1`` iff it makes a goal atom true that was false in the parent; ``n = 1``,
     ``w = r``; ``sigma = 1 +`` ancestors reached by the same action; level and bridging counter by
     the level rule (:func:`child_levels`). Every ancestor gets ``n += 1``, ``w += r`` per child.
  4. Stop if a child holds every goal atom (the plan ends at the first such child in action order).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np

from jaxpne.core.reduction import ActionReduction
from jaxpne.search import common, outcomes, relaxed
from jaxpne.search.novelty import NoveltyTables
from jaxpne.search.config import REASON_EXHAUSTED, REASON_GOAL, REASON_NODE_LIMIT, SearchConfig
from jaxpne.core.task import Task


@dataclass
class ReferenceTree:
    """The tree, one row per node (``D`` rows when returned). Field names match the JAX ``Tree``.

    ``best_open`` belongs to an incremental selection (the NumPy engine's, which keeps it once its tree
    is large): the reference's scan never reads it and leaves it ``NONE``, so the engine comparison
    leaves it out.
    """

    states: np.ndarray  # uint32[D, W]
    parent: np.ndarray  # int32[D], -1 for the root
    action: np.ndarray  # int32[D], -1 for the root
    depth: np.ndarray  # int32[D]
    reward: np.ndarray  # int32[D], r_i in {0, 1}
    value: np.ndarray  # int32[D], w_i: rewards in the subtree (node included)
    visits: np.ndarray  # int32[D], n_i: nodes in the subtree (node included)
    sigma: np.ndarray  # int32[D], 1 + ancestors reached by the same action
    penalty: np.ndarray  # float32[D], sigma^kappa for prioritized nodes, else 1
    level: np.ndarray  # int32[D], priority level at creation (fixed)
    bridge: np.ndarray  # int32[D], bridging counter k_i
    open: np.ndarray  # bool[D], not yet expanded
    novelty: np.ndarray  # int32[D], width-based PNE: 1, 2 or width + 1 (0 in the paper's mode)
    key: np.ndarray  # int32[D], selection key (novelty.selection_key; the level in the paper's mode)
    first_child: np.ndarray  # int32[D], index of the first child (children are one block), once expanded
    num_children: np.ndarray  # int32[D], length of that block (0 until expanded)
    best_open: np.ndarray  # int32[D], expanded node: first-ranked open node of its subtree (NONE: none, or not kept)
    size: int = 0

    @classmethod
    def empty(cls, capacity: int, words: int) -> "ReferenceTree":
        """A tree with room for ``capacity`` nodes (:meth:`grow` makes more room)."""
        fill = {"penalty": np.float32(1.0), "best_open": common.NONE}
        dtypes = {"penalty": np.float32, "open": bool}
        return cls(states=np.zeros((capacity, words), np.uint32),
                   **{f.name: np.full(capacity, fill.get(f.name, 0), dtypes.get(f.name, np.int32))
                      for f in fields(cls) if f.name not in ("states", "size")})

    @property
    def capacity(self) -> int:
        return len(self.parent)

    def grow(self, capacity: int) -> None:
        """Make room for ``capacity`` nodes, keeping the first ``size`` rows."""
        bigger = ReferenceTree.empty(capacity, self.states.shape[1])
        for f in fields(self):
            if f.name != "size":
                getattr(bigger, f.name)[: self.size] = getattr(self, f.name)[: self.size]
                setattr(self, f.name, getattr(bigger, f.name))

    def path_to_root(self, node: int) -> list[int]:
        """Nodes from ``node`` up to the root, both included."""
        parent, path = self.parent, [node]
        up = int(parent[node])
        while up != common.NO_PARENT:  # one array read per step: it runs once per expansion
            path.append(up)
            up = int(parent[up])
        return path

    def truncated(self) -> "ReferenceTree":
        d = self.size
        return ReferenceTree(**{f.name: getattr(self, f.name)[:d] for f in fields(self) if f.name != "size"},
                             size=d)


def uct_scores(tree: ReferenceTree, nodes: np.ndarray, config: SearchConfig,
               log_table: np.ndarray) -> np.ndarray:
    """float32 UCT of ``nodes``; ``N_i`` is the parent's visit count (the root's own, ln 1 = 0).

    Kept identical in both engines: :func:`common.uct_float32` (float32, one operation order) on the
    same inputs (``ln N`` and ``sigma ** kappa`` read from the shared float32 tables).
    """
    parents = np.where(tree.parent[nodes] < 0, nodes, tree.parent[nodes])
    return common.uct_float32(tree.value[nodes].astype(np.float32), tree.visits[nodes].astype(np.float32),
                              tree.penalty[nodes], log_table[tree.visits[parents]],
                              common.c_squared(config.c))


def choose_node(tree: ReferenceTree, config: SearchConfig, log_table: np.ndarray,
                seed_mix: np.uint32) -> tuple[int, int]:
    """``chooseNode(T_p)`` (Algorithm 1, line 3): returns (chosen node, other open nodes at its level).

    ``T_p`` is the set of open nodes of the highest selection key: the highest level in the paper's
    mode (key = level); width-based PNE orders by novelty first (:func:`novelty.selection_key`).
    Kept identical in both engines: the order of the tie-breaks (largest UCT, then largest
    :func:`common.tiebreak_priority`, then lowest index).
    """
    open_nodes = np.flatnonzero(tree.open[: tree.size])
    top = tree.key[open_nodes].max()
    candidates = open_nodes[tree.key[open_nodes] == top]
    scores = uct_scores(tree, candidates, config, log_table)
    best = candidates[scores == scores.max()]
    # the seeded priority, the index itself (tie_break "newest") or 0 (then the lowest index wins)
    priority = common.tiebreak_priority(seed_mix, best, newest_first=config.tie_break == "newest")
    node = int(best[priority == priority.max()].min())
    # the level rule counts the other open nodes of the chosen node's level (any key)
    return node, int((tree.level[open_nodes] == tree.level[node]).sum()) - 1


class Scan:
    """The selection :func:`search` runs by default: :func:`choose_node` over every open node at
    every iteration, as line 3 states it, keeping nothing between iterations.

    A selection is made once per search (per pass of a dual one) from the config and answers two
    calls: ``choose_node(tree, log_table)`` (line 3: the chosen node and the other open nodes at its
    level) and ``expanded(tree, path, log_table)`` (after ``path[0]``'s children are written and
    backpropagated). Another selection must choose the node this one chooses; ``engine`` names the
    engine in the result.
    """

    engine = "reference"

    def __init__(self, config: SearchConfig):
        self.config, self.seed_mix = config, common.seed_word(config.seed)

    def choose_node(self, tree: ReferenceTree, log_table: np.ndarray) -> tuple[int, int]:
        return choose_node(tree, self.config, log_table, self.seed_mix)

    def expanded(self, tree: ReferenceTree, path: list[int], log_table: np.ndarray) -> None:
        pass  # a scan keeps nothing between iterations


def child_levels(config: SearchConfig, parent_level: int, parent_bridge: int, rewards: np.ndarray,
                 others_open_at_level: int) -> tuple[np.ndarray, np.ndarray]:
    """The level rule (lines 10-26) for all children of one expansion at once: (levels, bridging counters).

    A child without a new sub-goal keeps the level with ``k + 1``, or drops one level (``k`` reset)
    when ``k + 1`` reaches beta. Children with a new sub-goal get ``k = 0`` and go one level up if the
    current level keeps another open node (one already there, or a sibling staying there), else stay.
    """
    n = len(rewards)
    if config.beta == 0:
        return np.zeros(n, np.int32), np.zeros(n, np.int32)
    bridged = parent_bridge + 1
    demoted = bridged >= config.beta
    stays = (rewards == 0) & (not demoted)
    up = 1 if (others_open_at_level > 0 or stays.any()) else 0
    levels = np.where(rewards == 1, parent_level + up,
                      max(parent_level - 1, 0) if demoted else parent_level)
    bridges = np.where((rewards == 1) | demoted, 0, bridged)
    return levels.astype(np.int32), bridges.astype(np.int32)


def find_actions(task: Task, state: np.ndarray, enabled: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``findA`` (Algorithm 1, line 6): ``(applicable bool[A], kept actions int32[k])`` at ``state``.

    ``applicable`` is before action reduction (``A / I`` count it); the kept actions are the applicable
    ones that action reduction keeps, in action order (the children's creation order).
    """
    applicable = task.applicable_mask(state)
    return applicable, np.flatnonzero(applicable & enabled)


def simulate_action(task: Task, state: np.ndarray, actions: np.ndarray, node: int = common.ROOT,
                    failure: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``simulateAction`` (line 8) for every kept action at once: ``(states uint32[k, W], rewards int32[k])``.

    A child's reward is 1 iff it makes a goal atom true that ``state`` lacks (the uniform reward).
    ``failure`` = ``(thresholds uint32[A], seed word)``: stochastic outcomes drawn for ``node``
    (:mod:`outcomes`; a failed action leaves ``state`` unchanged); ``None`` fails nothing.
    """
    children = task.successors(state, actions)  # Task.successor of every action at once
    if failure is not None:
        children = outcomes.apply_failures(children, state, failure[0], failure[1], node, actions)
    rewards = ((children & task.goal & ~state) != 0).any(axis=1).astype(np.int32)
    return children, rewards


def backpropagate(tree: ReferenceTree, path: list[int], rewards: np.ndarray) -> None:
    """``backpropagate`` (line 9), summed over one expansion's children: every node on ``path``
    (the expanded node up to the root, which all children share as ancestors) gets ``n += 1`` and
    ``w += r`` per child."""
    tree.visits[path] += len(rewards)
    tree.value[path] += int(rewards.sum())


def get_path(tree: ReferenceTree, goal_node: int) -> list[int]:
    """``getPath`` (line 29): the actions from the root to ``goal_node`` (empty without a goal node)."""
    if goal_node < 0:
        return []
    return [int(tree.action[j]) for j in reversed(tree.path_to_root(goal_node)[:-1])]


def recomputed_relaxed(task, tree, node, path, holder, relaxed_at, enabled):
    """relaxed_recompute (BFWS(f5)): ``(on_path, R, h)`` for the children of ``node``. ``h`` = ``node``
    if it has more true goal atoms than its parent (its own relaxed plan R, from its state), else the
    holder of ``node``; ``on_path`` = the states on the path below ``h`` (``node`` included)."""
    parent = int(tree.parent[node])
    if parent >= 0 and (common.count_goal_atoms(tree.states[node], task.goal)
                        > common.count_goal_atoms(tree.states[parent], task.goal)):
        h = node
        if h not in relaxed_at:
            relaxed_at[h] = relaxed_at["task"].atoms(tree.states[node])
    else:
        h = holder[node]
    below = []
    for v in path:  # node .. root
        if v == h:
            break
        below.append(v)
    on_path = (np.bitwise_or.reduce(tree.states[below], axis=0) if below
               else np.zeros(tree.states.shape[1], np.uint32))
    return on_path, relaxed_at[h], h


def add_children(tree: ReferenceTree, node: int, path: list[int], actions: np.ndarray, children: np.ndarray,
                 rewards: np.ndarray, levels: np.ndarray, bridges: np.ndarray, keys: np.ndarray,
                 penalty_table: np.ndarray, config: SearchConfig,
                 tables: NoveltyTables | None = None, rated=None, relaxed_of=None) -> list[int]:
    """Write the children of ``node`` (lines 18 and 23: each joins the set of its level); returns their indices.

    Kept identical in both engines: children get indices ``size, size + 1, ...`` in action order, and
    ``sigma = 1 +`` the ancestors on ``path`` reached by the same sigma key, fixed at creation.
    """
    path_actions = tree.action[path]
    path_keys = keys[path_actions[path_actions != common.NO_ACTION]]
    if rated is not None:  # novelty_prune: rated before the pruning
        novelties, select = rated
    elif tables is not None:  # width-based PNE: novelty in creation order, then the selection key
        on_path, atoms = (np.bitwise_or.reduce(tree.states[path], axis=0), None) if relaxed_of is None else relaxed_of[:2]
        novelties, select = tables.rate(children, levels, on_path, relaxed_atoms=atoms)
    else:
        novelties, select = np.zeros(len(actions), np.int32), levels
    # all children written at once, rows size .. size + k - 1 in action order
    rows = slice(tree.size, tree.size + len(actions))
    tree.size += len(actions)
    tree.states[rows] = children
    tree.parent[rows], tree.action[rows], tree.depth[rows] = node, actions, tree.depth[node] + 1
    tree.reward[rows] = tree.value[rows] = rewards
    tree.visits[rows] = 1
    sigma = 1 + (keys[actions][:, None] == path_keys[None, :]).sum(axis=1)
    tree.sigma[rows] = sigma
    prioritized = (config.beta > 0) & (np.asarray(levels) >= 1)
    tree.penalty[rows] = np.where(prioritized, penalty_table[sigma], np.float32(1.0))
    tree.level[rows], tree.bridge[rows] = levels, bridges
    tree.novelty[rows], tree.key[rows] = novelties, select
    tree.open[rows] = True
    return np.arange(rows.start, rows.stop)


FIRST_CAPACITY = 1024  # nodes the reference tree starts with; it doubles as the tree grows


def search(task: Task, config: SearchConfig = SearchConfig(), reduction: ActionReduction | None = None,
           return_tree: bool = False, selection=Scan):
    """Run Algorithm 1 on ``task``; returns a :class:`SearchResult` (and the tree if asked).

    ``selection``: how line 3 finds its node, made as ``selection(config)`` (:class:`Scan`, the
    direct statement, unless an engine passes a faster one that chooses the same nodes).
    The plan is not validated here; :func:`jaxpne.search.run_search` does that.
    """
    if config.dual:
        return common.run_dual(config, lambda cfg: search(task, cfg, reduction, return_tree, selection),
                               return_tree)
    start = time.perf_counter()
    enabled = common.enabled_actions(task, reduction)
    bound = common.children_bound(task, reduction)
    capacity_limit = common.capacity_needed(config.max_nodes, bound)
    keys = common.sigma_keys(task, config.sigma_per_schema)
    seed_mix = common.seed_word(config.seed)
    chooser = selection(config)
    failure = (outcomes.failure_thresholds(task, config.failure), seed_mix) if config.failure else None
    goal = task.goal
    ever_applicable = np.zeros(task.num_actions, dtype=bool)  # A / I: globals of these, taken at the end

    # line 1: the tree holds the root alone, at level 1 (level 0 = the single set when beta = 0)
    tree = ReferenceTree.empty(min(capacity_limit, max(FIRST_CAPACITY, 2 * bound)), task.num_words)
    log_table = common.log_table(tree.capacity + 1)  # ln N for N <= size, sigma^kappa for sigma <= size
    penalty_table = common.penalty_table(config.kappa, tree.capacity + 1)
    tree.states[common.ROOT] = task.init
    tree.parent[common.ROOT], tree.action[common.ROOT] = common.NO_PARENT, common.NO_ACTION
    tree.visits[common.ROOT], tree.sigma[common.ROOT] = 1, 1
    tree.level[common.ROOT] = tree.key[common.ROOT] = 1 if config.beta > 0 else 0
    tree.open[common.ROOT] = True
    tree.size = 1
    tables = NoveltyTables(task, config, enabled) if config.novelty else None
    if tables is not None:
        (tree.novelty[common.ROOT],), (tree.key[common.ROOT],) = tables.rate(task.init[None, :], tree.level[:1],
                                                                            np.zeros_like(task.init))
    holder, relaxed_at = {common.ROOT: common.ROOT}, {}  # relaxed_recompute: whose R a node's #r counts
    if tables is not None and tables.relaxed_atoms is not None:
        relaxed_at[common.ROOT] = tables.relaxed_atoms
        if config.relaxed_recompute:
            relaxed_at["task"] = relaxed.RelaxedTask(task, enabled)
    num_open = 1
    max_subgoals = int(common.count_goal_atoms(task.init, goal))
    goal_node = common.ROOT if common.is_goal_state(task.init, goal) else -1
    expansions = 0

    reason = REASON_GOAL if goal_node == common.ROOT else None
    while reason is None:  # line 2 (and the node limit, and running out of open nodes)
        if num_open == 0:
            reason = REASON_EXHAUSTED
            break
        if tree.size >= config.max_nodes:
            reason = REASON_NODE_LIMIT
            break
        node, others_open = chooser.choose_node(tree, log_table)  # line 3
        tree.open[node] = False  # line 4
        num_open -= 1
        expansions += 1
        state = tree.states[node]
        applicable, actions = find_actions(task, state, enabled)  # line 6
        ever_applicable |= applicable
        path = tree.path_to_root(node)
        children, rewards = simulate_action(task, state, actions, node, failure)  # lines 7-8, all at once
        if config.prune_repeated_states and len(actions):
            repeated = (children[:, None, :] == tree.states[path][None, :, :]).all(-1).any(-1)
            actions, children, rewards = actions[~repeated], children[~repeated], rewards[~repeated]
        rated = relaxed_of = None
        if config.relaxed_recompute and tables is not None and tables.relaxed_atoms is not None:
            relaxed_of = recomputed_relaxed(task, tree, node, path, holder, relaxed_at, enabled)
        if config.novelty_prune and len(actions):  # rated (and recorded) first; only the novel ones are created
            on_path, atoms = (np.bitwise_or.reduce(tree.states[path], axis=0), None) if relaxed_of is None else relaxed_of[:2]
            novelties, select = tables.rate(children, np.zeros(len(actions), np.int32), on_path, relaxed_atoms=atoms)
            kept = novelties <= 1
            actions, children, rewards = actions[kept], children[kept], rewards[kept]
            rated = novelties[kept], select[kept]
        if tree.size + len(actions) > tree.capacity:  # amortized doubling, never past the limit
            tree.grow(min(capacity_limit, max(2 * tree.capacity, tree.size + len(actions))))
            log_table = common.log_table(tree.capacity + 1)
            penalty_table = common.penalty_table(config.kappa, tree.capacity + 1)
        # lines 10-26: levels and bridging counters of all children at once
        levels, bridges = child_levels(config, int(tree.level[node]), int(tree.bridge[node]), rewards,
                                       others_open)
        tree.first_child[node], tree.num_children[node] = tree.size, len(actions)
        created = add_children(tree, node, path, actions, children, rewards, levels, bridges, keys,
                               penalty_table, config, tables, rated, relaxed_of)
        num_open += len(created)
        if relaxed_of is not None:
            holder.update(dict.fromkeys(created.tolist(), relaxed_of[2]))
        backpropagate(tree, path, rewards)  # line 9, summed over the children
        for i in created[((children & goal) == goal).all(axis=1)].tolist():  # the goal children, in order
            if goal_node < 0 or tree.depth[i] < tree.depth[goal_node]:
                goal_node = i  # the first goal node, or (anytime) a strictly shorter plan
            if config.anytime:
                tree.open[i] = False  # anytime: a goal node is never expanded
                num_open -= 1
        chooser.expanded(tree, path, log_table)  # a selection that keeps state (not the scan) updates it
        if rewards.any():  # a child without a new goal atom holds no more of them than its parent
            max_subgoals = max(max_subgoals, int(common.count_goal_atoms(children[rewards == 1], goal).max()))
        if goal_node >= 0 and not config.anytime:
            reason = REASON_GOAL

    plan = get_path(tree, goal_node)  # line 29
    plan_nodes = list(reversed(tree.path_to_root(goal_node))) if goal_node >= 0 else []
    seen_globals = reduction.globals_of(ever_applicable) if reduction is not None else np.zeros(0, dtype=bool)
    result = common.search_result(
        task, config, reduction, chooser.engine, goal_node=goal_node, plan=plan, plan_nodes=plan_nodes,
        reason=reason, num_nodes=tree.size, num_expansions=expansions, max_subgoals=max_subgoals,
        seen_globals=seen_globals, search_time_s=time.perf_counter() - start)
    return (result, tree.truncated()) if return_tree else result

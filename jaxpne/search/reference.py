"""MCTS with prioritized node expansion (Algorithm 1), plain Python/NumPy: the readable reference.

This module states the algorithm as ``docs/pne-semantics.md`` fixes it; the JAX engine must agree with
it node for node. Node ``i`` is row ``i`` of the arrays in :class:`ReferenceTree` (creation order).

One iteration:
  1. ``chooseNode``: among open nodes take those of the highest level, then the largest UCT, ties to
     the largest tie-break priority, then the lowest index.
  2. Close it; its children are all applicable, kept (action reduction) actions, created in action order.
  3. Each child: ``r = 1`` iff it makes a goal atom true that was false in the parent; ``n = 1``,
     ``w = r``; ``sigma = 1 +`` ancestors reached by the same action; level and bridging counter by
     the level rule (below). Every ancestor gets ``n += 1``, ``w += r`` per child.
  4. Stop if a child holds every goal atom (the plan ends at the first such child in action order).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from jaxpne.reduction import ActionReduction
from jaxpne.search import common
from jaxpne.search.config import (REASON_EXHAUSTED, REASON_GOAL, REASON_NODE_LIMIT, SearchConfig,
                                  SearchResult)
from jaxpne.task import Task


@dataclass
class ReferenceTree:
    """The tree, one row per node (``D`` rows when returned). Field names match the JAX ``Tree``."""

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
    size: int = 0

    @classmethod
    def empty(cls, capacity: int, words: int) -> "ReferenceTree":
        i32 = lambda: np.zeros(capacity, dtype=np.int32)  # noqa: E731
        return cls(np.zeros((capacity, words), np.uint32), i32(), i32(), i32(), i32(), i32(), i32(),
                   i32(), np.ones(capacity, np.float32), i32(), i32(), np.zeros(capacity, bool))

    def path_to_root(self, node: int) -> list[int]:
        """Nodes from ``node`` up to the root, both included."""
        path = [node]
        while self.parent[path[-1]] != common.NO_PARENT:
            path.append(int(self.parent[path[-1]]))
        return path

    def truncated(self) -> "ReferenceTree":
        d = self.size
        return ReferenceTree(*(getattr(self, f)[:d] for f in (
            "states", "parent", "action", "depth", "reward", "value", "visits", "sigma", "penalty",
            "level", "bridge", "open")), size=d)


def uct_scores(tree: ReferenceTree, nodes: np.ndarray, config: SearchConfig,
               log_table: np.ndarray) -> np.ndarray:
    """float32 UCT of ``nodes``; ``N_i`` is the parent's visit count (the root's own, ln 1 = 0)."""
    parents = np.where(tree.parent[nodes] < 0, nodes, tree.parent[nodes])
    return common.uct_float32(tree.value[nodes].astype(np.float32), tree.visits[nodes].astype(np.float32),
                              tree.penalty[nodes], log_table[tree.visits[parents]],
                              common.c_squared(config.c))


def choose_node(tree: ReferenceTree, config: SearchConfig, log_table: np.ndarray,
                seed_mix: np.uint32) -> tuple[int, int]:
    """``chooseNode``: returns (chosen node, number of other open nodes at its level)."""
    open_nodes = np.flatnonzero(tree.open[: tree.size])
    top = tree.level[open_nodes].max()
    candidates = open_nodes[tree.level[open_nodes] == top]
    scores = uct_scores(tree, candidates, config, log_table)
    best = candidates[scores == scores.max()]
    priority = common.tiebreak_priority(seed_mix, best)
    best = best[priority == priority.max()]
    return int(best.min()), len(candidates) - 1


def child_levels(config: SearchConfig, parent_level: int, parent_bridge: int, rewards: np.ndarray,
                 others_open_at_level: int) -> tuple[np.ndarray, np.ndarray]:
    """The level rule for all children of one expansion at once: returns (levels, bridging counters).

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


def search(task: Task, config: SearchConfig = SearchConfig(), reduction: ActionReduction | None = None,
           return_tree: bool = False):
    """Run Algorithm 1 on ``task``; returns a :class:`SearchResult` (and the tree if asked).

    The plan is not validated here; :func:`jaxpne.search.run_search` does that.
    """
    start = time.perf_counter()
    enabled = common.enabled_actions(task, reduction)
    capacity = common.capacity_needed(config.max_nodes, common.children_bound(task, reduction))
    log_table = common.log_table(capacity + 1)
    penalty_table = common.penalty_table(config.kappa, capacity + 1)
    keys = common.sigma_keys(task, config.sigma_per_schema)
    seed_mix = common.seed_word(config.seed)
    goal = task.goal
    num_globals = reduction.num_globals if reduction is not None else 0
    seen_globals = np.zeros(num_globals, dtype=bool)

    tree = ReferenceTree.empty(capacity, task.num_words)
    tree.states[0] = task.init
    tree.parent[0] = tree.action[0] = common.NO_PARENT
    tree.visits[0], tree.sigma[0] = 1, 1
    tree.level[0] = 1 if config.beta > 0 else 0
    tree.open[0] = True
    tree.size = 1
    max_subgoals = int(common.count_goal_atoms(task.init, goal))
    goal_node, expansions = (0, 0) if common.is_goal_state(task.init, goal) else (-1, 0)

    reason = REASON_GOAL if goal_node == 0 else None
    while reason is None:
        if not tree.open[: tree.size].any():
            reason = REASON_EXHAUSTED
            break
        if tree.size >= config.max_nodes:
            reason = REASON_NODE_LIMIT
            break
        node, others_open = choose_node(tree, config, log_table, seed_mix)
        tree.open[node] = False
        expansions += 1
        state = tree.states[node]
        applicable = task.applicable_mask(state)
        if reduction is not None:
            seen_globals |= reduction.globals_of(applicable)
        path = tree.path_to_root(node)
        actions = np.flatnonzero(applicable & enabled)
        children = np.array([task.successor(state, a) for a in actions], dtype=np.uint32).reshape(-1, task.num_words)
        if config.prune_repeated_states and len(actions):
            repeated = (children[:, None, :] == tree.states[path][None, :, :]).all(-1).any(-1)
            actions, children = actions[~repeated], children[~repeated]
        if len(actions) == 0:
            continue
        rewards = ((children & goal & ~state) != 0).any(axis=1).astype(np.int32)
        levels, bridges = child_levels(config, int(tree.level[node]), int(tree.bridge[node]), rewards,
                                       others_open)
        path_keys = [keys[tree.action[j]] for j in path if tree.action[j] != common.NO_ACTION]
        for a, child_state, r, lvl, k in zip(actions, children, rewards, levels, bridges):
            i = tree.size
            tree.size += 1
            tree.states[i] = child_state
            tree.parent[i], tree.action[i], tree.depth[i] = node, a, tree.depth[node] + 1
            tree.reward[i] = tree.value[i] = r
            tree.visits[i] = 1
            tree.sigma[i] = 1 + path_keys.count(keys[a])
            prioritized = config.beta > 0 and lvl >= 1
            tree.penalty[i] = penalty_table[tree.sigma[i]] if prioritized else np.float32(1.0)
            tree.level[i], tree.bridge[i] = lvl, k
            tree.open[i] = True
            if common.is_goal_state(child_state, goal):
                if goal_node < 0 or tree.depth[i] < tree.depth[goal_node]:
                    goal_node = i  # the first goal node, or (anytime) a strictly shorter plan
                if config.anytime:
                    tree.open[i] = False  # anytime: a goal node is never expanded
        # backpropagate: every ancestor of every child gets n += 1, w += r
        tree.visits[path] += len(actions)
        tree.value[path] += int(rewards.sum())
        max_subgoals = max(max_subgoals, int(common.count_goal_atoms(children, goal).max()))
        if goal_node >= 0 and not config.anytime:
            reason = REASON_GOAL

    plan = [int(tree.action[j]) for j in reversed(tree.path_to_root(goal_node)[:-1])] if goal_node >= 0 else []
    infeasible = int((seen_globals & ~reduction.global_feasible).sum()) if reduction is not None else 0
    result = SearchResult(
        solved=goal_node >= 0, reason=reason, plan=plan,
        plan_names=[task.action_names[a] for a in plan], num_nodes=tree.size, plan_length=len(plan),
        num_globals_seen=int(seen_globals.sum()), num_infeasible_seen=infeasible,
        search_time_s=time.perf_counter() - start,
        reduction_time_s=float(reduction.solve_time_s) if reduction is not None else 0.0,
        max_subgoals=max_subgoals, num_subgoals=task.num_subgoals, num_expansions=expansions,
        engine="reference", config=config)
    return (result, tree.truncated()) if return_tree else result

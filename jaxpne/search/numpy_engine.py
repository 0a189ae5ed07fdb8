"""The NumPy engine: the reference's loop with an incremental chooseNode, the CPU engine of ``engine="auto"``.

:func:`search` runs :func:`reference.search` (the same loop, routines and tree) with
:class:`PathSelection` for line 3. A scan over every open node costs in proportion to the tree; past
:data:`SCAN_MAX_NODES` nodes the selection keeps ``best_open`` instead (the first-ranked open node of
each expanded node's subtree, as the JAX engine keeps it), updated along the expanded node's path only,
so that an iteration's cost no longer grows with the tree. Both choose the node the scan chooses, so
the tree is the reference's, node for node (``tests/helpers.py``, ``assert_same_search``).
"""

from __future__ import annotations

import functools

import numpy as np

from jaxpne.core.reduction import ActionReduction
from jaxpne.core.task import Task
from jaxpne.search import common, reference
from jaxpne.search.config import SearchConfig
from jaxpne.search.reference import ReferenceTree

# The scan up to this many nodes, then best_open: in small trees a scan's few NumPy calls over the
# open nodes beat the path update's few dozen (bearing b = 8 with AR, D = 3353: 0.53 s against
# 0.75 s), about even at 10^4 nodes (docs/performance.md, "Whole process").
SCAN_MAX_NODES = 10_000


def rank_order(tree: ReferenceTree, nodes: np.ndarray, config: SearchConfig, log_table: np.ndarray,
               seed_mix: np.uint32) -> np.ndarray:
    """Positions of ``nodes`` in chooseNode's order, first-ranked first; kept identical in every engine
    (``reference.choose_node``, ``selection.rank_first``): selection key (the level in the paper's
    mode), UCT, priority, -index."""
    keys = (nodes, -reference.uct_scores(tree, nodes, config, log_table), -tree.key[nodes].astype(np.int64))
    newest = config.tie_break == "newest"
    if seed_mix != 0 or newest:  # else every priority is 0: that key orders nothing
        keys = (nodes, -common.tiebreak_priority(seed_mix, nodes, newest_first=newest).astype(np.int64)) + keys[1:]
    return np.lexsort(keys)


def update_best_open(tree: ReferenceTree, path: list[int], config: SearchConfig, log_table: np.ndarray,
                     seed_mix: np.uint32) -> None:
    """After expanding ``path[0]``: recompute ``best_open`` of ``path`` (the node up to the root). Only
    these nodes can change: their subtrees gained the children and lost the expanded node, and
    only their visits (the ``N`` of their children's UCT) changed. Each takes the first-ranked of
    its children block, where an open child stands for itself and an expanded one for its
    ``best_open``; the path child's ``best_open`` is the one just recomputed one step below.
    """
    nodes = np.asarray(path)
    counts = tree.num_children[nodes]
    seg = np.repeat(np.arange(len(nodes)), counts)
    child = tree.first_child[nodes][seg] + np.arange(len(seg)) - (np.cumsum(counts) - counts)[seg]
    stands = np.where(tree.open[child], child, tree.best_open[child])
    stands[(seg > 0) & (child == nodes[np.maximum(seg - 1, 0)])] = common.NONE  # the path children
    keep = stands != common.NONE
    seg, stands = seg[keep], stands[keep]
    order = rank_order(tree, stands, config, log_table, seed_mix)  # rank[k] = place of candidate k
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    first_in_segment = np.full(len(nodes), len(order))  # len(order) = no candidate
    np.minimum.at(first_in_segment, seg, rank)
    # a path node's subtree holds its own segment and every segment below it on the path
    first_in_subtree = np.minimum.accumulate(first_in_segment)
    found = first_in_subtree < len(order)
    tree.best_open[nodes] = np.where(found, stands[order[np.minimum(first_in_subtree, len(order) - 1)]]
                                     if len(order) else common.NONE, common.NONE)


def set_up_best_open(tree: ReferenceTree, config: SearchConfig, log_table: np.ndarray, seed_mix: np.uint32) -> None:
    """``best_open`` of every expanded node from scratch (the scan hands over to the path update): an
    open node's rank does not depend on the subtree asking (its UCT reads its own parent's visits), so
    all are ranked once in chooseNode's order and each node takes the best rank below it, deepest first."""
    size = tree.size
    open_nodes = np.flatnonzero(tree.open[:size])
    order = rank_order(tree, open_nodes, config, log_table, seed_mix)
    none = len(order)  # no open node below (the search calls this with some open node)
    rank = np.full(size, none, np.int64)
    rank[open_nodes[order]] = np.arange(len(order))
    below = np.full(size, none, np.int64)  # the best rank among each node's descendants
    depth = tree.depth[:size]
    for d in range(int(depth.max()), 0, -1):
        nodes = np.flatnonzero(depth == d)
        np.minimum.at(below, tree.parent[nodes], np.minimum(rank[nodes], below[nodes]))
    expanded = np.flatnonzero(~tree.open[:size])
    best = below[expanded]
    tree.best_open[expanded] = np.where(best < none, open_nodes[order[np.minimum(best, none - 1)]], common.NONE)


class PathSelection(reference.Scan):
    """chooseNode by the scan while the tree holds at most ``scan_max_nodes`` nodes, then by
    ``best_open`` (:func:`set_up_best_open` once, :func:`update_best_open` after each expansion).

    Once ``best_open`` is kept, the level rule's count of the other open nodes at the chosen node's
    level comes from a count per level, kept as nodes open and close, instead of from a scan.
    """

    engine = "numpy"

    def __init__(self, config: SearchConfig, scan_max_nodes: int = SCAN_MAX_NODES):
        super().__init__(config)
        self.scan_max_nodes = scan_max_nodes
        self.open_count: dict[int, int] | None = None  # open nodes per level, once best_open is kept

    def choose_node(self, tree: ReferenceTree, log_table: np.ndarray) -> tuple[int, int]:
        if self.open_count is None:
            if tree.size <= self.scan_max_nodes:
                return super().choose_node(tree, log_table)
            set_up_best_open(tree, self.config, log_table, self.seed_mix)
            levels, counts = np.unique(tree.level[: tree.size][tree.open[: tree.size]], return_counts=True)
            self.open_count = dict(zip(levels.tolist(), counts.tolist()))
        node = common.ROOT if tree.open[common.ROOT] else int(tree.best_open[common.ROOT])
        return node, self.open_count[int(tree.level[node])] - 1

    def expanded(self, tree: ReferenceTree, path: list[int], log_table: np.ndarray) -> None:
        if self.open_count is None:
            return
        node = path[0]
        self.open_count[int(tree.level[node])] -= 1
        first = int(tree.first_child[node])
        children = slice(first, first + int(tree.num_children[node]))
        for level in tree.level[children][tree.open[children]].tolist():  # a dozen children: a dict beats np.unique
            self.open_count[level] = self.open_count.get(level, 0) + 1
        update_best_open(tree, path, self.config, log_table, self.seed_mix)


def search(task: Task, config: SearchConfig = SearchConfig(), reduction: ActionReduction | None = None,
           return_tree: bool = False, scan_max_nodes: int | None = None):
    """:func:`reference.search` with :class:`PathSelection`: the same result and tree, and ``best_open``
    once kept. ``scan_max_nodes``: where the scan hands over (``None``: :data:`SCAN_MAX_NODES`; 0 keeps
    ``best_open`` from the first expansion)."""
    limit = SCAN_MAX_NODES if scan_max_nodes is None else scan_max_nodes
    return reference.search(task, config, reduction, return_tree,
                            selection=functools.partial(PathSelection, scan_max_nodes=limit))

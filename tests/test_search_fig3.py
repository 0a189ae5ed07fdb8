"""The paper's Fig. 3 example as a hand-checked tree: one bearing, N = 5 sub-goals, beta = 3.

Fig. 3 has one bearing with five sub-goals ({pr,be,si1}, {pr,be,si2}, {pr,be,si3}, {plhi,be},
{di,be}) and the bridging factor beta = 3 (place - pick - present). The bearing domain has six
sub-goals per bearing (four faces), so this is a task of the figure's shape, small enough to trace by
hand: grasp A shows faces 1 and 2, grasp B face 3; a regrasp is place + pick; the bearing is placed
for human inspection from grasp B after all three faces, picked back with grasp A and discarded.

Atoms: hA, hB (held in grasp A / B), T (on the table), s1, s2, s3 (face presented), hi (placed for
human inspection), onhi (lies on that table), di (discarded). init {hA}; goal {s1, s2, s3, hi, di}.
Actions in order: 0 place-A, 1 place-B, 2 pick-A, 3 pick-B, 4 present1, 5 present2, 6 present3,
7 place-hi-B, 8 pick-hi-A, 9 discard-A.

Levels and bridging counters below are derived by hand from the level rule of
docs/search.md, "Semantics" (root at level 1, k = 0; a new sub-goal: k = 0 and level p + 1 if
level p keeps another open node, else p; no new sub-goal: k + 1, and at k + 1 = beta level
max(p - 1, 0) with k = 0), with c = sqrt(2), kappa = 3, ties to the lowest index. Node i = i-th
created; "N" below is the parent's visit count in UCT.

  it 1  expand 0 {hA} (L1,k0): place-A -> 1 {T} r0; present1 -> 2 {hA,s1} r1; present2 -> 3 {hA,s2} r1.
        Node 1: k 1 < 3, stays at L1; so L1 keeps an open node and 2, 3 go up to L2, k0.
  it 2  L2 = {2, 3}, equal UCT (w 1, n 1, N 4) -> 2. Children: place-A -> 4 r0, present1 -> 5 r0
        (s1 held), present2 -> 6 {hA,s1,s2} r1. 4, 5: k1 at L2 (3 is open there) -> 6 to L3, k0.
  it 3  L3 = {6}. place-A -> 7 {T,s1,s2}, present1 -> 8, present2 -> 9, all r0: L3, k1.
  it 4  L3 = {7, 8, 9}, N = 4: UCT(7) = sqrt(2 ln 4) = 1.665; 8 and 9 repeat an action on the path
        (sigma 2, penalty 8): sqrt(2 ln 4 / 8) = 0.589 -> 7. pick-A -> 10 {hA,s1,s2}, pick-B ->
        11 {hB,s1,s2}, r0: k 2 < 3, L3.
  it 5  L3 = {8, 9, 10, 11}: 8, 9 (N 6): sqrt(2 ln 6 / 8) = 0.669; 10, 11 (N 3): sqrt(2 ln 3) = 1.482
        -> 10. place-A -> 12, present1 -> 13, present2 -> 14, r0: k 3 = beta: demoted to L2, k0
        (the figure's aborted sub-tree of depth beta).
  it 6  L3 = {8, 9, 11}: 8, 9 (N 9): 0.741; 11 (N 6): sqrt(2 ln 6) = 1.893 -> 11. place-B -> 15 r0:
        k 3 = beta, demoted to L2, k0; present3 -> 16 {hB,s1,s2,s3} r1: L3 still holds 8 and 9 -> L4, k0.
  it 7  L4 = {16}. place-B -> 17, present3 -> 18 (r0, k1, L4); place-hi-B -> 19 r1 -> L5 (17, 18 stay).
  it 8  L5 = {19}. pick-hi-A -> 20 r0: k1, L5.
  it 9  L5 = {20}. place-A -> 21, present1 -> 22, present2 -> 23 (r0, k2, L5); discard-A -> 24 r1,
        the goal, L6. Stop: D = 25, L = 8.
"""

from __future__ import annotations

import numpy as np
import pytest

from jaxpne.search import SearchConfig, check_plan, numpy_engine, reference

from jaxpne.search.jax import host as jax_search
from helpers import FIG3_PLAN_NODES, FIG3_SUBGOAL_NODES, fig3_task

BETA = 3

# by hand (module docstring), node 0 .. 24; the task (atoms and actions in the order above), the
# sub-goal nodes (r = 1) and the plan's nodes live in helpers: test_stochastic_cli draws this tree
PARENT = [-1, 0, 0, 0, 2, 2, 2, 6, 6, 6, 7, 7, 10, 10, 10, 11, 11, 16, 16, 16, 19, 20, 20, 20, 20]
ACTION = [-1, 0, 4, 5, 0, 4, 5, 0, 4, 5, 2, 3, 0, 4, 5, 1, 6, 1, 6, 7, 8, 0, 4, 5, 9]
LEVEL = [1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 3, 3, 2, 2, 2, 2, 4, 4, 4, 5, 5, 5, 5, 5, 6]
BRIDGE = [0, 1, 0, 0, 1, 1, 0, 1, 1, 1, 2, 2, 0, 0, 0, 0, 0, 1, 1, 0, 1, 2, 2, 2, 0]
PLAN = ["(present1)", "(present2)", "(place-a)", "(pick-b)", "(present3)", "(place-hi-b)", "(pick-hi-a)",
        "(discard-a)"]


def fig3_tree(engine):
    task = fig3_task()
    config = SearchConfig(beta=BETA)
    if engine in ("reference", "numpy"):
        # the NumPy engine keeps best_open from the first expansion (its default scans a tree this small)
        result, tree = (reference.search(task, config, return_tree=True) if engine == "reference"
                        else numpy_engine.search(task, config, return_tree=True, scan_max_nodes=0))
        fields = {name: getattr(tree, name) for name in ("parent", "action", "level", "bridge", "reward")}
    else:
        (result,), (fields,) = jax_search.run_jax(task, [config], return_trees=True)
    check_plan(task, result)
    return task, result, fields


@pytest.mark.parametrize("engine", ["reference", "numpy", "jax"])
def test_fig3_levels_and_bridging_counters_by_hand(engine):
    task, result, tree = fig3_tree(engine)
    assert task.num_subgoals == 5
    assert (result.solved, result.D, result.L, result.num_expansions) == (True, 25, 8, 9)
    assert result.plan_names == PLAN and result.plan_nodes == FIG3_PLAN_NODES
    np.testing.assert_array_equal(tree["parent"], PARENT)
    np.testing.assert_array_equal(tree["action"], ACTION)
    np.testing.assert_array_equal(tree["level"], LEVEL)
    np.testing.assert_array_equal(tree["bridge"], BRIDGE)
    np.testing.assert_array_equal(np.flatnonzero(tree["reward"]), FIG3_SUBGOAL_NODES)


def test_fig3_bridging_counter_never_reaches_beta():
    """A counter is reset when it would reach beta (the demotion), so k < beta everywhere."""
    assert max(BRIDGE) == BETA - 1
    _, _, tree = fig3_tree("reference")
    assert tree["bridge"].max() < BETA

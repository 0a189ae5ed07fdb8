"""Tiny hand-built tasks whose whole search trees are worked out by hand (every engine).

Task "corridor": atoms a, b, g1, g2; init {a}; goal {g1, g2}. Actions, in order:
  0 (move-ab): a -> b        1 (move-ba): b -> a
  2 (get1):    needs b, adds g1 (keeps b)
  3 (get2):    needs a and g1, adds g2
c = sqrt(2), kappa = 3. Node i = i-th node created.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxpne.core.reduction import ActionReduction
from jaxpne.search import SearchConfig, numpy_engine, reference, run_search
from jaxpne.search.jax import host as jax_search
from jaxpne.search.common import c_squared, log_table, penalty_table, uct_float32
from jaxpne.core.task import task_from_sets

ENGINES = ("reference", "numpy", "jax")


@pytest.fixture(autouse=True)
def numpy_engine_keeps_best_open(monkeypatch):
    # the NumPy engine's default scans trees this small, as the reference does: here it keeps
    # best_open from the first expansion, so that its incremental selection meets the trees by hand
    monkeypatch.setattr(numpy_engine, "SCAN_MAX_NODES", 0)


def corridor():
    atoms = ["a", "b", "g1", "g2"]
    actions = [
        ("(move-ab)", ["a"], ["b"], ["a"]),
        ("(move-ba)", ["b"], ["a"], ["b"]),
        ("(get1)", ["b"], ["g1"], []),
        ("(get2)", ["a", "g1"], ["g2"], []),
    ]
    return task_from_sets(atoms, actions, ["a"], ["g1", "g2"], name="corridor")


def run_with_tree(task, config, engine, reduction=None):
    """(result, tree as a dict of NumPy arrays) from any engine."""
    if engine in ("reference", "numpy"):
        search = reference.search if engine == "reference" else numpy_engine.search
        result, tree = search(task, config, reduction, return_tree=True)
        fields = {f: getattr(tree, f) for f in ("parent", "action", "level", "bridge", "sigma", "reward",
                                                "visits", "value", "penalty", "open", "states")}
        return result, fields
    (result,), (tree,) = jax_search.run_jax(task, [config], reduction, return_trees=True)
    tree["open"] = tree["open_level"] >= 0
    return result, tree


@pytest.mark.parametrize("engine", ENGINES)
def test_corridor_pne_beta2_tree_by_hand(engine):
    # beta = 2.
    # it 1: expand root (level 1, k 0). Only move-ab applies -> node 1 {b}, r 0, k 0+1 = 1 < 2: stays at
    #       level 1. sigma 1 (no action on the path). Root: n 2, w 0.
    # it 2: expand node 1 (the only open node). move-ba -> node 2 {a} r 0; get1 -> node 3 {b,g1} r 1.
    #       k 1+1 = 2 = beta: node 2 demoted to level max(1-1, 0) = 0, k 0. Node 3 has a new sub-goal,
    #       but level 1 keeps no other open node (nothing there, no sibling stays): node 3 stays at 1, k 0.
    #       Node 1: n 3, w 1; root: n 4, w 1.
    # it 3: top level 1 = {node 3}. move-ba -> node 4 {a,g1} r 0; get1 -> node 5 {b,g1} r 0 (g1 held).
    #       k 0+1 = 1 < 2: both stay at level 1, k 1. Path actions of node 3: [get1, move-ab], so
    #       sigma(node 4, move-ba) = 1 and sigma(node 5, get1) = 1 + 1 = 2 -> penalty 2^3 = 8.
    # it 4: candidates (level 1) nodes 4, 5 with N = n(node 3) = 3:
    #         UCT(4) = 0/1 + sqrt(2 ln 3 / 1) = 1.4823,  UCT(5) = 0/8 + sqrt(2 ln 3 / 8) = 0.5241 -> node 4.
    #       move-ab -> node 6 {b,g1} r 0; get2 -> node 7 {a,g1,g2} r 1, the goal.
    #       k 1+1 = 2 = beta: node 6 demoted to level 0, k 0 (sigma 2: move-ab is on the path).
    #       Node 7: level 1 still holds node 5 -> level 1 + 1 = 2, k 0.
    #       Stop: D = 8, plan move-ab, get1, move-ba, get2.
    task = corridor()
    result, tree = run_with_tree(task, SearchConfig(beta=2), engine)
    assert result.solved and result.reason == "goal"
    assert result.plan_names == ["(move-ab)", "(get1)", "(move-ba)", "(get2)"]
    assert (result.D, result.L, result.num_expansions) == (8, 4, 4)
    np.testing.assert_array_equal(tree["parent"], [-1, 0, 1, 1, 3, 3, 4, 4])
    np.testing.assert_array_equal(tree["action"], [-1, 0, 1, 2, 1, 2, 0, 3])
    np.testing.assert_array_equal(tree["level"], [1, 1, 0, 1, 1, 1, 0, 2])
    np.testing.assert_array_equal(tree["bridge"], [0, 1, 0, 0, 1, 1, 0, 0])
    np.testing.assert_array_equal(tree["sigma"], [1, 1, 1, 1, 1, 2, 2, 1])
    np.testing.assert_array_equal(tree["reward"], [0, 0, 0, 1, 0, 0, 0, 1])
    np.testing.assert_array_equal(tree["penalty"], [1, 1, 1, 1, 1, 8, 1, 1])
    # backprop: every node counts its subtree (itself included) and the rewards in it
    np.testing.assert_array_equal(tree["visits"], [8, 7, 1, 5, 3, 1, 1, 1])
    np.testing.assert_array_equal(tree["value"], [2, 2, 0, 2, 1, 0, 0, 1])
    np.testing.assert_array_equal(tree["open"], [False, False, True, False, False, True, True, True])
    # the UCT arithmetic of iteration 4, as both engines compute it (tables, float32), gives the
    # hand-computed values: node 4 (w 0, n 1, sigma 1) and node 5 (w 0, n 1, sigma 2) under N = 3
    lt, pt, c2 = log_table(16), penalty_table(3.0, 16), c_squared(math.sqrt(2))
    assert pt[1] == 1 and pt[2] == 8
    uct4 = uct_float32(np.float32(0), np.float32(1), pt[1], lt[3], c2)
    uct5 = uct_float32(np.float32(0), np.float32(1), pt[2], lt[3], c2)
    assert float(uct4) == pytest.approx(1.4823, abs=1e-4) and float(uct5) == pytest.approx(0.5241, abs=1e-4)


@pytest.mark.parametrize("engine", ENGINES)
def test_corridor_plain_uct_tree_by_hand(engine):
    # beta = 0: one pool, sigma never applies (penalty 1), levels all 0.
    # it 1: root -> node 1 (move-ab) {b}.                                  root n 2
    # it 2: node 1 -> node 2 (move-ba) {a} r 0, node 3 (get1) {b,g1} r 1.   node 1 n 3 w 1, root n 4 w 1
    # it 3: candidates 2, 3 (N = 3): UCT(2) = 0 + sqrt(2 ln 3) = 1.4823, UCT(3) = 1 + 1.4823 -> node 3.
    #       node 3 -> node 4 (move-ba) {a,g1}, node 5 (get1) {b,g1}.        node 3 n 3, node 1 n 5, root n 6
    # it 4: UCT(2) = sqrt(2 ln 5) = 1.7941 (N = n(node 1) = 5) beats UCT(4) = UCT(5) = sqrt(2 ln 3) -> node 2.
    #       node 2 -> node 6 (move-ab) {b}.                                 node 2 n 2, node 1 n 6, root n 7
    # it 5: UCT(4) = UCT(5) = 1.4823 > UCT(6) = sqrt(2 ln 2) = 1.1774: tie 4 / 5 -> lowest index, node 4.
    #       node 4 -> node 7 (move-ab) {b,g1}, node 8 (get2) {a,g1,g2}: the goal. D = 9.
    task = corridor()
    result, tree = run_with_tree(task, SearchConfig(beta=0), engine)
    assert result.solved and result.D == 9 and result.num_expansions == 5
    assert result.plan_names == ["(move-ab)", "(get1)", "(move-ba)", "(get2)"]
    np.testing.assert_array_equal(tree["parent"], [-1, 0, 1, 1, 3, 3, 2, 4, 4])
    np.testing.assert_array_equal(tree["level"], np.zeros(9))
    np.testing.assert_array_equal(tree["penalty"], np.ones(9))
    np.testing.assert_array_equal(tree["visits"], [9, 8, 2, 5, 3, 1, 1, 1, 1])
    np.testing.assert_array_equal(tree["value"], [2, 2, 0, 2, 1, 0, 0, 0, 1])
    # UCT as both engines compute it (float32, tables) orders the iteration-4 candidates as by hand
    lt = log_table(16)
    uct = lambda n_parent: uct_float32(np.float32(0), np.float32(1), np.float32(1), lt[n_parent], np.float32(2))  # noqa: E731
    assert uct(5) > uct(3) > uct(2)
    assert math.isclose(float(uct(5)), math.sqrt(2 * math.log(5)), rel_tol=1e-6)


# the JAX engine's seeded tie-break is in the default suite through
# test_the_seed_changes_the_tree_and_the_same_seed_repeats_it; this one's JAX loop is a compile of its own
@pytest.mark.parametrize("engine", ["reference", "numpy", pytest.param("jax", marks=pytest.mark.slow)])
def test_random_tiebreak_is_seeded(engine):
    task = corridor()
    first = run_search(task, SearchConfig(beta=0, seed=7), engine=engine)
    again = run_search(task, SearchConfig(beta=0, seed=7), engine=engine)
    assert first.solved and first.plan == again.plan and first.D == again.D


def tie_task(width: int):
    """``width`` interchangeable first steps (a_i: s -> p_i, each p_i then gives the goal g by b_i):
    every child of the root ties on UCT, so the tie-break alone picks the plan."""
    atoms = ["s", "g"] + [f"p{i}" for i in range(width)]
    actions = [(f"(a{i})", ["s"], [f"p{i}"], ["s"]) for i in range(width)]
    actions += [(f"(b{i})", [f"p{i}"], ["g"], []) for i in range(width)]
    return task_from_sets(atoms, actions, ["s"], ["g"], name="ties")


@pytest.mark.parametrize("engine", ENGINES)
def test_the_seed_changes_the_tree_and_the_same_seed_repeats_it(engine):
    # With 8 tied children, the first child expanded is a_k for k = the largest tie-break priority
    # (node k + 1). Without a seed that is the lowest index, a0. If the seed were ignored (or the
    # same word for every seed), all seeds would give the same tree and plan.
    task = tie_task(8)
    unseeded, _ = run_with_tree(task, SearchConfig(beta=0), engine)
    assert unseeded.plan_names == ["(a0)", "(b0)"]
    runs = {seed: run_with_tree(task, SearchConfig(beta=0, seed=seed), engine) for seed in range(8)}
    plans = {seed: tuple(r.plan_names) for seed, (r, _) in runs.items()}
    assert all(r.solved for r, _ in runs.values())
    assert len(set(plans.values())) >= 3, plans  # different seeds, different plans
    for seed in (0, 5):
        again, tree = run_with_tree(task, SearchConfig(beta=0, seed=seed), engine)
        assert tuple(again.plan_names) == plans[seed]
        for field in ("parent", "action", "visits", "value"):
            np.testing.assert_array_equal(tree[field], runs[seed][1][field], err_msg=field)
    # the trees themselves differ, not only the plans read off them
    trees = {tuple(t["action"].tolist()) for _, t in runs.values()}
    assert len(trees) >= 3


def test_random_tiebreak_engines_agree():
    task = corridor()
    for seed in range(6):
        cfg = SearchConfig(beta=0, seed=seed)
        ref, jx = run_search(task, cfg, engine="reference"), run_search(task, cfg, engine="jax")
        assert (ref.plan, ref.D) == (jx.plan, jx.D)
        fast = run_search(task, cfg, engine="numpy")
        assert (ref.plan, ref.D) == (fast.plan, fast.D)


@pytest.mark.parametrize("engine", ENGINES)
def test_init_is_goal(engine):
    task = task_from_sets(["g"], [("(noop)", [], [], [])], ["g"], ["g"])
    result = run_search(task, SearchConfig(beta=5), engine=engine)
    assert result.solved and result.plan == [] and result.D == 1 and result.num_expansions == 0


@pytest.mark.parametrize("engine", ENGINES)
def test_exhausted(engine):
    # root {p} -> node 1 {q} by (use); nothing applies in {q}: no open node left, goal r unreachable.
    task = task_from_sets(["p", "q", "r"], [("(use)", ["p"], ["q"], ["p"])], ["p"], ["r"])
    result = run_search(task, SearchConfig(beta=2), engine=engine)
    assert not result.solved and result.reason == "exhausted" and result.D == 2 and result.num_expansions == 2


@pytest.mark.parametrize("engine", ENGINES)
def test_node_limit_overshoot_is_bounded(engine):
    task = corridor()
    result = run_search(task, SearchConfig(beta=0, max_nodes=4), engine=engine)
    # expansions happen while D < 4: root (D 2), node 1 (D 4) -> stop; the goal needs 5 expansions
    assert result.reason == "node_limit" and not result.solved and result.D == 4


@pytest.mark.parametrize("engine", ENGINES)
def test_action_reduction_removes_actions_and_counts_globals(engine):
    # Two global actions: "reach-a" (feasible) needed by move-ab and get2, "reach-b" (infeasible) by get1.
    # get1 is then gone everywhere: g1 is unreachable, the tree is a move-ab / move-ba chain.
    task = corridor()
    reduction = ActionReduction(("reach-a", "reach-b"), np.array([[0], [-1], [1], [0]], np.int32),
                                np.array([True, False]))
    result = run_search(task, SearchConfig(beta=2, max_nodes=50), reduction, engine=engine)
    assert not result.solved
    # A: globals among the *applicable* actions of expanded nodes (get1 was applicable at {b})
    assert (result.A, result.I) == (2, 1)
    reachable = run_search(task, SearchConfig(beta=2), ActionReduction(
        ("reach-a", "reach-b"), np.array([[0], [-1], [1], [0]], np.int32), np.array([True, True])), engine=engine)
    assert reachable.solved and (reachable.A, reachable.I) == (2, 0)


def counter_task(num_goals: int, num_toggles: int, steps: int):
    """``num_goals`` sub-goals, each reachable from any state within ``steps`` (1 or 2) actions, plus
    ``num_toggles`` distracting atoms that can be switched on and off: beta = steps is correct."""
    atoms, actions = [], []
    for i in range(num_goals):
        atoms += [f"g{i}"] + ([f"p{i}"] if steps == 2 else [])
    for j in range(num_toggles):
        atoms.append(f"t{j}")
        actions += [(f"(on t{j})", [], [f"t{j}"], []), (f"(off t{j})", [f"t{j}"], [], [f"t{j}"])]
    for i in range(num_goals):
        if steps == 2:
            actions += [(f"(prep g{i})", [], [f"p{i}"], []), (f"(get g{i})", [f"p{i}"], [f"g{i}"], [f"p{i}"])]
        else:
            actions.append((f"(get g{i})", [], [f"g{i}"], []))
    return task_from_sets(atoms, actions, [], [f"g{i}" for i in range(num_goals)], name="counter")


@pytest.mark.parametrize("steps,num_goals,num_toggles", [(1, 4, 2), (2, 3, 1), (2, 4, 2)])
def test_theorem1_bound(steps, num_goals, num_toggles):
    # Theorem 1: with a correct beta the tree has at most N * A_max^beta nodes. A_max bounds the
    # applicable actions of any state: every action of this task may be applicable at once.
    task = counter_task(num_goals, num_toggles, steps)
    a_max = task.num_actions
    for engine in ENGINES:
        result = run_search(task, SearchConfig(beta=steps), engine=engine)
        assert result.solved
        assert result.D <= task.num_subgoals * a_max ** steps, (result.D, task.num_subgoals, a_max)
        assert result.L <= task.num_subgoals * steps  # the paper's L <= N beta for a correct beta


@pytest.mark.parametrize("engine", ENGINES)
def test_anytime_keeps_the_shortest_plan(engine):
    # anytime: goal nodes stay closed, the search runs to the node limit, the shortest plan wins
    task = counter_task(3, 1, 2)
    first = run_search(task, SearchConfig(beta=2, max_nodes=400), engine=engine)
    anytime = run_search(task, SearchConfig(beta=2, max_nodes=400, anytime=True), engine=engine)
    assert first.solved and anytime.solved and first.reason == "goal"
    assert anytime.reason in ("node_limit", "exhausted") and anytime.D >= 400
    assert anytime.L <= first.L and anytime.L == 6  # prep + get for each of the 3 sub-goals

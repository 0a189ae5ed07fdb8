"""The novelty partition ``"relaxed"`` of width-based PNE (BFWS(f5): tables per (#g, #r), ``#r`` in
the selection key): the relaxed plan worked out by hand, partitions and keys by hand and in both
array libraries, and both engines building the same tree node for node on the bearing readings, a
generated logistics task and random tasks (with tables shared by hashing).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from jaxpne.core import bits
from jaxpne.problems.domains.readings import write_reading
from jaxpne.core.errors import InvalidValueError
from jaxpne.problems.generators import write_problem
from jaxpne.pddl.grounding import load_task
from jaxpne.search import SearchConfig, common, novelty, reference, relaxed, run_search
from jaxpne.search.jax import host as jax_search
from jaxpne.core.task import task_from_sets
from helpers import assert_same_search, random_task, walk_params

RELAXED = dict(novelty_partition="relaxed")

ATOMS = ["a", "b", "c", "d", "e", "g"]
# h_add from {a}: b = 1, c = 1, g = 2 (act2: 1 + h(b)), d = 2; e unreachable.
ACTIONS = [("(act1)", ["a"], ["b"], []),
           ("(act2)", ["b"], ["g", "d"], []),        # the best supporter of g: cost 2
           ("(act3)", ["a"], ["c"], []),
           ("(act4)", ["c", "b"], ["g"], ["a"]),     # cost 3: not chosen
           ("(act5)", ["e"], ["g"], [])]             # never applicable



def hand_task(goal=("g",)):
    return task_from_sets(ATOMS, ACTIONS, ["a"], list(goal))


def atom_set(task, mask):
    return {task.atoms[i] for i in bits.unpack(mask)}


def test_relaxed_plan_by_hand():
    task = hand_task()
    atom_cost, action_cost = relaxed.h_add_costs(task, np.ones(task.num_actions, bool))
    assert dict(zip(ATOMS, atom_cost.tolist()))["g"] == 2 and atom_cost[ATOMS.index("e")] == relaxed.UNREACHED
    assert action_cost.tolist()[:4] == [1, 2, 1, 3]
    # the plan {act1, act2}: the atoms it adds that the initial state lacks (d is a side effect)
    assert atom_set(task, relaxed.relaxed_plan_atoms(task)) == {"b", "g", "d"}
    # without act2, g needs act4, whose preconditions need act1 and act3
    without = np.array([True, False, True, True, True])
    assert atom_set(task, relaxed.relaxed_plan_atoms(task, without)) == {"b", "c", "g"}
    # a goal no relaxed plan reaches: no atoms (every node then has #r = 0)
    assert not relaxed.relaxed_plan_atoms(hand_task(goal=("g", "e"))).any()


def test_partition_and_key_by_hand():
    # pair (#g, #r) = (2, 3) with |R| = 4 is number 2 * 5 + 3 = 13
    assert novelty.partition_of(2, 9, False, 5, by_relaxed=True, relaxed=3, num_relaxed=4) == 13
    assert novelty.partition_of(2, 9, True, 5, relaxed=3, num_relaxed=4) == 6  # by level, capped at N + 1
    assert novelty.partition_of(2, 9, False, 5, relaxed=3, num_relaxed=4) == 2  # by goal atoms
    assert novelty.num_partitions(5, "relaxed", 4, buckets=512) == 30
    assert novelty.num_partitions(5, "relaxed", 4, buckets=10) == 10
    assert novelty.num_partitions(5, "relaxed", 4, buckets=2) == 7  # never fewer than "subgoals" has
    # at most what fits the memory budget: 1000 bytes at 100 a table
    assert novelty.num_partitions(5, "relaxed", 4, buckets=20, table_bytes_each=100, limit_bytes=1000) == 10
    n, r = 5, 4
    key = lambda nov, g, rel, lvl: int(novelty.selection_key(nov, g, lvl, 2, n, relaxed=rel, num_relaxed=r))  # noqa: E731
    assert key(1, 0, 0, 0) > key(2, n, r, 6)  # novelty first
    assert key(2, 3, 0, 0) > key(2, 2, r, 6)  # then goal atoms
    assert key(2, 3, 2, 0) > key(2, 3, 1, 6)  # then #r
    assert key(2, 3, 2, 1) > key(2, 3, 2, 0)  # then the level
    assert key(1, n, r, n + 1) == novelty.key_bound(2, n, r) - 1 and key(3, 0, 0, 0) == 0
    # without #r the key is the one of the partition "subgoals": ((rank (N + 1) + g) (N + 2) + level)
    assert int(novelty.selection_key(1, 3, 4, 2, n)) == (2 * 6 + 3) * 7 + 4
    # jax.numpy gives the same numbers
    rng = np.random.default_rng(3)
    g, rel, lvl, nov = (rng.integers(0, hi, 50) for hi in (n + 1, r + 1, n + 4, 4))
    np.testing.assert_array_equal(
        np.asarray(novelty.partition_of(jnp.asarray(g), jnp.asarray(lvl), False, n, xp=jnp, by_relaxed=True,
                                        relaxed=jnp.asarray(rel), num_relaxed=r)),
        novelty.partition_of(g, lvl, False, n, by_relaxed=True, relaxed=rel, num_relaxed=r))
    np.testing.assert_array_equal(
        np.asarray(novelty.selection_key(jnp.asarray(nov), jnp.asarray(g), jnp.asarray(lvl), 3, n, xp=jnp,
                                         relaxed=jnp.asarray(rel), num_relaxed=r)),
        novelty.selection_key(nov, g, lvl, 3, n, relaxed=rel, num_relaxed=r))


def test_tables_are_handed_out_in_order_of_first_use():
    # 2 tables: pairs 5 and 7 get tables 0 and 1; pair 5 again: 0; pair 9, none left: 9 mod 2 = 1
    slot_of, used = np.full(10, -1, np.int32), 0
    jslot_of, jused = jnp.full(10, -1, jnp.int32), jnp.int32(0)
    for pair, table in [(5, 0), (7, 1), (5, 0), (9, 1), (4, 0)]:
        got, slot_of, used = novelty.table_slot(slot_of, used, pair, True, 2)
        jgot, jslot_of, jused = novelty.table_slot(jslot_of, jused, jnp.int32(pair), jnp.bool_(True), jnp.int32(2),
                                                   xp=jnp)
        assert got == int(jgot) == table
    assert used == int(jused) == 2 and slot_of.tolist() == np.asarray(jslot_of).tolist()
    assert slot_of[[5, 7]].tolist() == [0, 1] and (np.delete(slot_of, [5, 7]) == -1).all()
    # the other partitions: a table each, nothing handed out
    assert novelty.table_slot(np.full(1, -1, np.int32), 0, 6, False, 2)[::2] == (6, 0)


def test_relaxed_count_includes_atoms_achieved_earlier_on_the_path():
    task = hand_task()
    tables = novelty.NoveltyTables(task, SearchConfig.robust(**RELAXED))
    assert tables.num_relaxed == 3 and tables.partitions == 2 * 4
    state = bits.pack([ATOMS.index("a")], task.num_words)  # no relaxed-plan atom in the state itself
    on_path = bits.pack([ATOMS.index("b"), ATOMS.index("d")], task.num_words)  # but two on the path
    (value,), (key,) = tables.rate(state[None, :], np.zeros(1, np.int32), on_path)
    # pair (0, 2), number 2, the first pair rated: table 0
    assert value == 1 and tables.slot_of.tolist() == [-1, -1, 0] + [-1] * 5 and tables.used == 1
    assert tables.seen1[0].any() and not tables.seen1[1:].any()
    assert key == novelty.selection_key(1, 0, 0, 2, 1, relaxed=2, num_relaxed=3)


def test_settings_are_checked():
    with pytest.raises(InvalidValueError, match="novelty_buckets"):
        SearchConfig(novelty=2, novelty_buckets=0)
    with pytest.raises(InvalidValueError, match="novelty_partition"):
        SearchConfig(novelty=2, novelty_partition="landmarks")
    with pytest.raises(novelty.NoveltyTableTooLarge, match="int32"):
        novelty.check_key_range(2, 3000, 3000)


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
@pytest.mark.parametrize("reading,b", [("return", 2), ("one-camera", 1)])
def test_readings_engines_agree(tmp_path, reading, b):
    task = load_task(*write_reading(reading, b, tmp_path))
    walk = (jax_search.WALK_FROM, 0) if reading == "return" else (jax_search.WALK_FROM,)
    assert assert_same_search(task, SearchConfig.robust(**RELAXED, max_nodes=3000), walk_from=walk).solved


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_generated_logistics_engines_agree(tmp_path):
    task = load_task(*write_problem("logistics", tmp_path, seed=1, cities=2, packages=3))
    ladder = (jax_search.WALK_FROM,)
    assert assert_same_search(task, SearchConfig.robust(**RELAXED, max_nodes=4000), walk_from=ladder).solved
    # few tables: the pairs (#g, #r) share them (collisions only make nodes less novel)
    assert_same_search(task, SearchConfig.robust(**RELAXED, novelty_buckets=3, max_nodes=2000), walk_from=ladder)


# one random task in the default suite, the others (a JAX compile each) in the slow step
@pytest.mark.parametrize("seed", [0] + [pytest.param(s, marks=pytest.mark.slow) for s in (1, 2)])
@pytest.mark.parametrize("walks", walk_params())
def test_random_tasks_engines_agree(seed, walks):
    task = random_task(seed)
    for config in (SearchConfig.robust(**RELAXED, max_nodes=600, novelty_buckets=3),
                   SearchConfig.robust(**RELAXED, novelty=1, beta=2, max_nodes=600),
                   SearchConfig.robust(**RELAXED, prune_repeated_states=True, max_nodes=600)):
        assert_same_search(task, config, walk_from=walks)


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_batch_mixes_partitions():
    from jaxpne.search import run_search_batch

    task = random_task(4)
    configs = [SearchConfig.robust(**RELAXED, max_nodes=500), SearchConfig.robust(max_nodes=500),
               SearchConfig.robust(novelty_partition="level", beta=2, max_nodes=500),
               SearchConfig.robust(**RELAXED, novelty_buckets=2, max_nodes=500)]
    for config, result in zip(configs, run_search_batch(task, configs)):
        single = run_search(task, config, engine="reference")
        assert (result.plan, result.D, result.num_expansions) == (single.plan, single.D, single.num_expansions)


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3])
def test_nothing_is_lost(seed):
    # as in test_search_novelty: on a finite tree without a plan, the same nodes as the paper's mode
    task = random_task(seed, num_atoms=5, num_actions=7, unreachable=True)
    paper = run_search(task, SearchConfig(beta=2, prune_repeated_states=True, max_nodes=10**5), engine="reference")
    for engine in ("reference", "jax"):
        robust = run_search(task, SearchConfig.robust(**RELAXED, prune_repeated_states=True, max_nodes=3000),
                            engine=engine)
        assert (robust.reason, robust.D, robust.num_expansions) == ("exhausted", paper.D, paper.num_expansions)


# --------------------------------------------------------------------------------------------------
# novelty_order="count": the atoms new in the node's table order the ties of (novelty, #g, #r)

COUNT = dict(novelty_partition="relaxed", novelty_order="count")


def test_count_key_by_hand():
    n, r, cap = 5, 4, novelty.COUNT_CAP
    key = lambda nov, g, rel, new, lvl: int(novelty.selection_key(nov, g, lvl, 2, n, relaxed=rel, num_relaxed=r,  # noqa: E731
                                                                 new_atoms=new, count_cap=cap))
    assert key(1, 2, 3, 3, 0) > key(1, 2, 3, 2, 6)  # more new atoms first, before the level
    assert key(1, 2, 4, 0, 0) > key(1, 2, 3, cap, 6)  # but after #r
    assert key(2, n, r, cap, 6) < key(1, 0, 0, 0, 0)  # and after the novelty
    assert key(1, 2, 3, cap + 5, 1) == key(1, 2, 3, cap, 1)  # counted up to the cap
    assert key(1, n, r, cap, n + 1) == novelty.key_bound(2, n, r, cap) - 1
    # count_cap 0 (novelty_order "novelty"): the count is not in the key, the numbers are the plain ones
    plain = novelty.selection_key(np.array([1, 2, 3]), np.array([2, 2, 0]), np.array([1, 0, 3]), 2, n,
                                  relaxed=np.array([3, 1, 0]), num_relaxed=r)
    np.testing.assert_array_equal(novelty.selection_key(np.array([1, 2, 3]), np.array([2, 2, 0]), np.array([1, 0, 3]),
                                                        2, n, relaxed=np.array([3, 1, 0]), num_relaxed=r,
                                                        new_atoms=np.array([5, 1, 0]), count_cap=0), plain)
    # and the same numbers in jax.numpy
    got = novelty.selection_key(jnp.asarray([1, 1]), jnp.asarray([2, 2]), jnp.asarray([0, 0]), 2, n, xp=jnp,
                                relaxed=jnp.asarray([3, 3]), num_relaxed=r, new_atoms=jnp.asarray([2, 9]),
                                count_cap=jnp.int32(cap))
    assert np.asarray(got).tolist() == [key(1, 2, 3, 2, 0), key(1, 2, 3, cap, 0)]


def test_new_atoms_batch_numpy_and_jax_equal_one_at_a_time():
    rng = np.random.default_rng(5)
    atoms, words, partitions = 40, 2, 3
    loop1, loop2 = novelty.empty_tables(2, partitions, atoms, words)
    batch1, batch2 = loop1.copy(), loop2.copy()
    jax1, seen_counts = jnp.asarray(loop1), set()
    for _ in range(20):
        states = np.zeros((6, words), np.uint32)
        for row in states:
            row[:] = bits.pack(np.flatnonzero(rng.random(atoms) < 0.15).tolist(), words)
        tables = rng.integers(0, partitions, size=len(states))
        expected_counts, expected_values = [], []
        for t, s in zip(tables.tolist(), states):
            expected_counts.append(novelty.new_atoms_np(loop1, t, s))
            assert int(novelty.new_atoms_jnp(jax1, t, jnp.asarray(s))) == expected_counts[-1]
            expected_values.append(novelty.novelty_np(loop1, loop2, 2, t, s))
            jax1 = jnp.asarray(loop1)
        values, counts = novelty.novelty_batch_np(batch1, batch2, 2, tables, states, with_new_atoms=True)
        assert values.tolist() == expected_values and counts.tolist() == expected_counts
        np.testing.assert_array_equal(batch1, loop1)
        seen_counts |= set(expected_counts)
    assert {0, 1, 2} <= seen_counts  # the test meets rows with no, one and several new atoms


def test_count_rate_at_once_equals_one_by_one(tmp_path):
    task = load_task(*write_reading("hi1", 1, tmp_path))
    config = SearchConfig.robust(**COUNT)
    at_once, one_by_one = novelty.NoveltyTables(task, config), novelty.NoveltyTables(task, config)
    assert at_once.count_cap == novelty.COUNT_CAP
    rng = np.random.default_rng(7)
    for _ in range(40):
        states = np.stack([bits.pack(np.flatnonzero(rng.random(task.num_atoms) < 0.1).tolist(), task.num_words)
                           for _ in range(int(rng.integers(1, 8)))])
        levels = np.zeros(len(states), np.int32)
        on_path = bits.pack(np.flatnonzero(rng.random(task.num_atoms) < 0.2).tolist(), task.num_words)
        for a, b in zip(at_once.rate(states, levels, on_path), one_by_one.rate(states, levels, on_path, one_by_one=True)):
            np.testing.assert_array_equal(a, b)


def test_count_order_is_checked():
    with pytest.raises(InvalidValueError, match="novelty_order"):
        SearchConfig(novelty=2, novelty_order="fifo")
    # the preset keeps the plain key and the lowest-index tie-break (measured, docs/search.md)
    assert SearchConfig.robust().novelty_order == "novelty" and SearchConfig.robust().tie_break == "index"
    novelty.check_key_range(2, 500, 500)  # fits int32 without the count, not with it
    with pytest.raises(novelty.NoveltyTableTooLarge, match="novelty_order"):
        novelty.check_key_range(2, 500, 500, novelty.COUNT_CAP)


def test_orders_engines_agree_and_differ(tmp_path):
    # hi1 b = 2: the count orders siblings of one key (fewer nodes than the plain key); both orders
    # (one compiled loop: the order is a lane setting), both engines alike
    task = load_task(*write_reading("hi1", 2, tmp_path))
    ladder = (jax_search.WALK_FROM,)
    counted = assert_same_search(task, SearchConfig.robust(**COUNT, max_nodes=3000), walk_from=ladder)
    plain = assert_same_search(task, SearchConfig.robust(**RELAXED, novelty_order="novelty", max_nodes=3000),
                               walk_from=ladder)
    assert counted.solved and plain.solved and counted.D < plain.D


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_orders_random_tasks_engines_agree(seed):
    task = random_task(seed)
    for order in ("count", "novelty"):
        for config in (SearchConfig.robust(**RELAXED, novelty_order=order, max_nodes=600, novelty_buckets=3),
                       SearchConfig.robust(novelty_order=order, novelty=1, beta=2, max_nodes=600)):
            assert_same_search(task, config, walk_from=(jax_search.WALK_FROM, 0))


# --------------------------------------------------------------------------------------------------
# tie_break="newest": ties of key and UCT go to the newest node (the highest index)

def test_newest_tie_break_by_hand():
    # three children of the root, alike in key and UCT: "index" expands the first, "newest" the last
    atoms = ["p", "q", "r", "g", "never"]
    actions = [(f"(add-{x})", [], [x], []) for x in ("p", "q", "r")] + [("(finish)", ["never"], ["g"], [])]
    task = task_from_sets(atoms, actions, [], ["g"])
    for tie_break, second in (("index", 1), ("newest", 3)):
        config = SearchConfig.robust(**COUNT, tie_break=tie_break, max_nodes=5)
        _, tree = reference.search(task, config, return_tree=True)
        assert tree.num_children[0] == 3 and not tree.open[second] and tree.first_child[second] == 4
    assert common.tiebreak_priority(np.uint32(0), np.array([0, 5, 9]), newest_first=True).tolist() == [0, 5, 9]
    # a seed does not change the newest-first priority (it still draws stochastic outcomes)
    assert common.tiebreak_priority(common.seed_word(7), np.array([3, 4]), newest_first=True).tolist() == [3, 4]
    with pytest.raises(InvalidValueError, match="tie_break"):
        SearchConfig(tie_break="oldest")


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
@pytest.mark.parametrize("walks", walk_params())
def test_newest_engines_agree(tmp_path, walks):
    task = load_task(*write_reading("hi1", 2, tmp_path))
    newest = assert_same_search(task, SearchConfig.robust(**COUNT, tie_break="newest", max_nodes=3000),
                              walk_from=walks)
    index = run_search(task, SearchConfig.robust(**COUNT, max_nodes=3000), engine="reference")
    assert newest.solved and newest.D != index.D
    random = random_task(0)
    for config in (SearchConfig.robust(**COUNT, tie_break="newest", max_nodes=600),
                   SearchConfig.robust(tie_break="newest", novelty=1, beta=2, seed=3, max_nodes=600)):
        assert_same_search(random, config, walk_from=walks)


# --------------------------------------------------------------------------------------------------
# relaxed_recompute (R from the state of the node that raised #g, as LAPKT's BFWS(f5) keeps it),
# novelty_prune (1-BFWS) and dual (LAPKT's DUAL-BFWS: the pruned pass, then the complete search)

RECOMPUTE = dict(novelty_partition="relaxed", relaxed_recompute=True)


def _jnp_relaxed(task, state, enabled=None):
    f = 32 * task.num_words
    pre_atoms, adders = relaxed.relaxed_index_arrays(task.pre_pos, task.add, f)
    enabled = np.ones(task.num_actions, bool) if enabled is None else enabled
    args = [jnp.asarray(x) for x in (pre_atoms, adders, task.pre_pos, task.add, enabled, task.goal, state)]
    return np.asarray(relaxed.relaxed_plan_atoms_jnp(*args))


def test_relaxed_plan_from_a_later_state_by_hand():
    task = hand_task()
    a, b = ATOMS.index("a"), ATOMS.index("b")
    later = bits.pack([a, b], task.num_words)
    # from {a, b}: g costs 1 by act2 (act4: 1 + h(c) + h(b) = 2), so R = what act2 adds: {g, d}
    assert atom_set(task, relaxed.relaxed_plan_atoms(task, state=later)) == {"g", "d"}
    assert atom_set(task, _jnp_relaxed(task, later)) == {"g", "d"}
    # from {a}: act1 for b as well
    assert atom_set(task, _jnp_relaxed(task, task.init)) == {"b", "g", "d"} == atom_set(
        task, relaxed.relaxed_plan_atoms(task))
    # act2 reduced away: g by act4 (needs c by act3); an unreachable goal gives no atoms
    enabled = np.array([True, False, True, True, True])
    assert atom_set(task, _jnp_relaxed(task, later, enabled)) == {"g", "c"} == atom_set(
        task, relaxed.relaxed_plan_atoms(task, enabled, later))
    unreachable = hand_task(goal=("e",))
    assert not _jnp_relaxed(unreachable, later).any() and not relaxed.relaxed_plan_atoms(unreachable, state=later).any()


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])
def test_relaxed_plan_numpy_and_jax_agree_along_random_walks(tmp_path, seed):
    import jax

    task = load_task(*write_problem("logistics", tmp_path, seed=seed, cities=2, packages=3))
    pre_atoms, adders = relaxed.relaxed_index_arrays(task.pre_pos, task.add, 32 * task.num_words)
    fixed = [jnp.asarray(x) for x in (pre_atoms, adders, task.pre_pos, task.add, np.ones(task.num_actions, bool),
                                      task.goal)]
    of_state = jax.jit(lambda s: relaxed.relaxed_plan_atoms_jnp(*fixed, s))
    rng = np.random.default_rng(seed)
    state = task.init.copy()
    for _ in range(30):
        np.testing.assert_array_equal(relaxed.relaxed_plan_atoms(task, state=state), np.asarray(of_state(state)))
        applicable = np.flatnonzero(((state & task.pre_pos) == task.pre_pos).all(1))
        a = rng.choice(applicable)
        state = (state & ~task.delete[a]) | task.add[a]


def test_recomputed_relaxed_counts_by_definition(tmp_path):
    # every node's key, rebuilt from the definition: R of the nearest proper ancestor that has more
    # true goal atoms than its own parent (else the initial state's R), #r = its atoms true in a state
    # on the path below that ancestor, the node included
    task = load_task(*write_problem("logistics", tmp_path, seed=1, cities=2, packages=3))
    config = SearchConfig.robust(**RECOMPUTE, max_nodes=3000)
    _, tree = reference.search(task, config, return_tree=True)
    tables = novelty.NoveltyTables(task, config)
    goals = lambda v: int(common.count_goal_atoms(tree.states[v], task.goal))  # noqa: E731
    recomputed, plans = 0, {}
    for v in range(1, len(tree.parent)):
        path = [v]
        while path[-1] != 0:
            path.append(int(tree.parent[path[-1]]))
        holder = next((u for u in path[1:] if u != 0 and goals(u) > goals(int(tree.parent[u]))), 0)
        if holder not in plans:
            plans[holder] = relaxed.relaxed_plan_atoms(task, state=tree.states[holder] if holder else None)
        atoms = plans[holder]
        recomputed += holder != 0
        below = np.bitwise_or.reduce(tree.states[path[: path.index(holder)]], axis=0)
        r = min(len(bits.unpack(below & atoms)), tables.num_relaxed)
        key = novelty.selection_key(int(tree.novelty[v]), goals(v), int(tree.level[v]), 2, task.num_subgoals,
                                    relaxed=r, num_relaxed=tables.num_relaxed)
        assert tree.key[v] == key, v
    assert recomputed > 50 and len({int(p[0]) for p in plans.values()}) >= 3  # the recomputed plans were used


# the dual config runs both passes (pruned with recompute, then recompute alone) in the default suite
@pytest.mark.parametrize("over", [pytest.param(RECOMPUTE, marks=pytest.mark.slow, id="recompute"),
                                  pytest.param(dict(novelty=1, novelty_prune=True, **RELAXED), marks=pytest.mark.slow,
                                               id="prune"),
                                  pytest.param(dict(novelty=1, novelty_prune=True, **RECOMPUTE),
                                               marks=pytest.mark.slow, id="prune-recompute"),
                                  pytest.param(dict(dual=True, **RECOMPUTE), id="dual")])
def test_recompute_prune_dual_engines_agree(tmp_path, over):
    task = load_task(*write_problem("logistics", tmp_path, seed=1, cities=2, packages=3))
    result = assert_same_search(task, SearchConfig.robust(**over, max_nodes=4000), walk_from=(0,))
    assert result.solved


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_recompute_prune_random_tasks_engines_agree(seed):
    task = random_task(seed)
    for config in (SearchConfig.robust(**RECOMPUTE, novelty_buckets=3, max_nodes=600),
                   SearchConfig.robust(**RECOMPUTE, novelty=1, novelty_prune=True, prune_repeated_states=True,
                                       max_nodes=600),
                   SearchConfig.robust(**RECOMPUTE, dual=True, max_nodes=600)):
        assert_same_search(task, config, walk_from=(0,))


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_readings_recompute_engines_agree(tmp_path):
    task = load_task(*write_reading("return", 2, tmp_path))
    assert assert_same_search(task, SearchConfig.robust(dual=True, **RECOMPUTE, max_nodes=3000), walk_from=(0,)).solved


def test_pruned_pass_creates_only_novel_nodes(tmp_path):
    task = load_task(*write_problem("logistics", tmp_path, seed=1, cities=2, packages=3))
    pruned, tree = reference.search(task, SearchConfig.robust(novelty=1, novelty_prune=True, **RECOMPUTE,
                                                              max_nodes=4000), return_tree=True)
    full = reference.search(task, SearchConfig.robust(novelty=1, **RECOMPUTE, max_nodes=4000))
    assert (tree.novelty[1:] == 1).all() and pruned.D < full.D


# the JAX half in the slow step (two loops of its own, ~25 s cold); the reference builds the same tree
@pytest.mark.parametrize("engine", ["reference", pytest.param("jax", marks=pytest.mark.slow)])
@pytest.mark.parametrize("seed", [pytest.param(2, marks=pytest.mark.slow), 3])
def test_dual_loses_nothing(seed, engine):
    # the pruned pass runs dry on a task with no plan; the complete pass then builds the paper mode's
    # whole finite tree, and D counts both passes
    task = random_task(seed, num_atoms=5, num_actions=7, unreachable=True)
    paper = run_search(task, SearchConfig(beta=2, prune_repeated_states=True, max_nodes=10**5), engine="reference")
    dual = run_search(task, SearchConfig.robust(**RECOMPUTE, dual=True, prune_repeated_states=True,
                                                max_nodes=3000), engine=engine)
    assert dual.reason == "exhausted" and 0 < dual.first_pass_nodes < paper.D
    assert (dual.D - dual.first_pass_nodes) == paper.D and dual.config.dual


def test_recompute_prune_dual_settings_are_checked():
    with pytest.raises(InvalidValueError, match="novelty_prune"):
        SearchConfig.robust(novelty_prune=True, beta=2)
    with pytest.raises(InvalidValueError, match="dual"):
        SearchConfig.robust(dual=True, novelty_partition="level")
    with pytest.raises(InvalidValueError, match="relaxed_recompute"):
        SearchConfig.robust(relaxed_recompute=True, novelty_partition="subgoals")
    with pytest.raises(InvalidValueError, match="dual"):
        SearchConfig.robust(dual=True, novelty_prune=True)
    first, second = SearchConfig.robust(dual=True, **RECOMPUTE).dual_passes()
    assert (first.novelty, first.novelty_prune, first.dual, second.novelty, second.dual) == (1, True, False, 2, False)
    assert first.relaxed_recompute and second.relaxed_recompute


def test_relaxed_task_equals_relaxed_plan_atoms(tmp_path):
    # the reference's indexed relaxed plans (relaxed_recompute) against the plain statement
    task = load_task(*write_problem("logistics", tmp_path, seed=2, cities=2, packages=3))
    fast = relaxed.RelaxedTask(task)
    np.testing.assert_array_equal(relaxed.initial_relaxed_atoms(task), relaxed.relaxed_plan_atoms(task))
    rng = np.random.default_rng(2)
    state = task.init.copy()
    for _ in range(40):
        np.testing.assert_array_equal(fast.atoms(state), relaxed.relaxed_plan_atoms(task, state=state))
        applicable = np.flatnonzero(((state & task.pre_pos) == task.pre_pos).all(1))
        a = rng.choice(applicable)
        state = (state & ~task.delete[a]) | task.add[a]
    hand = hand_task()
    enabled = np.array([True, False, True, True, True])
    later = bits.pack([ATOMS.index("a"), ATOMS.index("b")], hand.num_words)
    assert atom_set(hand, relaxed.RelaxedTask(hand, enabled).atoms(later)) == {"g", "c"}
    assert not relaxed.RelaxedTask(hand_task(goal=("e",))).atoms(later).any()

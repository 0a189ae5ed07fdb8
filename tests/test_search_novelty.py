"""Width-based PNE (``SearchConfig(novelty=1|2)``, the robust preset): novelty tables worked out by
hand, NumPy and jax.numpy agreeing, the selection key, the table budget, completeness, and both
engines building the same tree node for node (novelty and selection key of every node included).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxpne.core import bits
from jaxpne.problems.bearing import bearing_task
from jaxpne.search.presets import DEFAULT_MODE, MODES
from jaxpne.search import SearchConfig, novelty, run_search
from jaxpne.search.jax import host as jax_search
from helpers import assert_same_search, bearing_reduction, random_task, walk_params

novelty_jit = jax.jit(novelty.novelty_jnp, static_argnums=2)

# Atoms 0..3, one word. (partition, state, novelty with width 2, novelty with width 1), in order:
HAND_SEQUENCE = [
    (0, {0, 1}, 1, 1),     # atoms 0 and 1 are new
    (0, {0}, 3, 2),        # atom 0 seen, and the only pair (0, 0) too: not novel
    (0, {0, 2}, 1, 1),     # atom 2 is new
    (0, {1, 2}, 2, 2),     # both atoms seen, but never together: a new pair (width 1: not novel)
    (0, {1, 2}, 3, 2),     # the same state again: nothing new
    (1, {1, 2}, 1, 1),     # another partition has its own table
    (0, {0, 1, 2}, 3, 2),  # pairs (0,1), (0,2), (1,2) all seen in partition 0
    (0, {3}, 1, 1),
    (0, {0, 3}, 2, 2),     # the pair (0, 3) is new
]



@pytest.mark.parametrize("width", [1, 2])
def test_novelty_by_hand_numpy_and_jax(width):
    seen1, seen2 = novelty.empty_tables(width, 2, 4, 1)
    jseen1, jseen2 = jnp.asarray(seen1), jnp.asarray(seen2 if width == 1 else np.zeros((2, 32, 1), np.uint32))
    for partition, atoms, expect2, expect1 in HAND_SEQUENCE:
        state = bits.pack(atoms, 1)
        expected = expect2 if width == 2 else expect1
        assert novelty.novelty_np(seen1, seen2, width, partition, state) == expected, (atoms, width)
        value, jseen1, jseen2 = novelty_jit(jseen1, jseen2, width, partition, jnp.asarray(state))
        assert int(value) == expected, (atoms, width)
    np.testing.assert_array_equal(np.asarray(jseen1), seen1)
    if width == 2:  # row i of partition 0: the atoms seen together with atom i
        np.testing.assert_array_equal(np.asarray(jseen2)[:, :4], seen2)
        assert bits.unpack(seen2[0, 1]) == [0, 1, 2] and bits.unpack(seen2[0, 3]) == [0, 3]


def test_novelty_numpy_and_jax_agree_on_random_states():
    rng = np.random.default_rng(7)
    atoms, words, partitions = 70, 3, 3  # 70 atoms: the last word is partly unused
    seen1, seen2 = novelty.empty_tables(2, partitions, atoms, words)
    jseen1, jseen2 = jnp.asarray(seen1), jnp.zeros((partitions, 32 * words, words), jnp.uint32)
    values = []
    for _ in range(200):
        state = bits.pack(np.flatnonzero(rng.random(atoms) < 0.08), words)
        part = int(rng.integers(partitions))
        expected = novelty.novelty_np(seen1, seen2, 2, part, state)
        got, jseen1, jseen2 = novelty_jit(jseen1, jseen2, 2, part, jnp.asarray(state))
        assert int(got) == expected
        values.append(expected)
    assert {1, 2, 3} <= set(values)  # the sequence exercises every outcome
    np.testing.assert_array_equal(np.asarray(jseen2)[:, :atoms], seen2)


def random_batches(rng, atoms: int, words: int, count: int):
    """Batches of states as one expansion makes them: a parent's state with a few atoms flipped each
    (siblings share most atoms and repeat each other), now and then an unrelated state."""
    for _ in range(count):
        parent = rng.random(atoms) < rng.uniform(0.05, 0.5)
        rows = []
        for _ in range(int(rng.integers(1, 12))):
            child = parent.copy() if rng.random() < 0.8 else rng.random(atoms) < 0.3
            child[rng.choice(atoms, size=min(atoms, int(rng.integers(0, 4))), replace=False)] ^= True
            rows.append(bits.pack(np.flatnonzero(child), words))
        yield np.stack(rows)


@pytest.mark.parametrize("width", [1, 2])
def test_batch_novelty_equals_one_node_at_a_time(width):
    # novelty_batch_np against the loop of novelty_np it replaces: the same values and the same tables
    # after every batch, over random tables, partitions and batches with repeated siblings
    outcomes = set()
    for seed in range(40):
        rng = np.random.default_rng(seed)
        atoms = int(rng.integers(1, 80))
        words, partitions = bits.num_words(atoms), int(rng.integers(1, 4))
        loop1, loop2 = novelty.empty_tables(width, partitions, atoms, words)
        batch1, batch2 = loop1.copy(), loop2.copy()
        for states in random_batches(rng, atoms, words, 30):
            tables = rng.integers(0, partitions, size=len(states))
            expected = [novelty.novelty_np(loop1, loop2, width, int(t), s) for t, s in zip(tables, states)]
            got = novelty.novelty_batch_np(batch1, batch2, width, tables, states)
            assert got.tolist() == expected, seed
            np.testing.assert_array_equal(batch1, loop1)
            np.testing.assert_array_equal(batch2, loop2)
            outcomes |= set(expected)
    assert outcomes == ({1, 2, 3} if width == 2 else {1, 2})


@pytest.mark.parametrize("partition,buckets", [("relaxed", 512), ("relaxed", 3), ("subgoals", 512), ("level", 512)])
def test_rate_at_once_equals_one_by_one(partition, buckets):
    # NoveltyTables.rate (all children at once) against its one-by-one statement on a real task:
    # values, keys, the tables and, for "relaxed", the tables handed out (3 buckets: pairs share them)
    task = bearing_task(1)
    config = SearchConfig.robust(novelty_partition=partition, novelty_buckets=buckets)
    at_once, one_by_one = novelty.NoveltyTables(task, config), novelty.NoveltyTables(task, config)
    rng = np.random.default_rng(3)
    atoms = np.flatnonzero(np.unpackbits(task.init.view(np.uint8), bitorder="little")).tolist()
    for states in random_batches(rng, task.num_atoms, task.num_words, 60):
        states[0] = bits.pack(atoms, task.num_words) if rng.random() < 0.1 else states[0]
        levels = rng.integers(0, 4, size=len(states)).astype(np.int32)
        on_path = bits.pack(np.flatnonzero(rng.random(task.num_atoms) < 0.2), task.num_words)
        got = at_once.rate(states, levels, on_path)
        expected = one_by_one.rate(states, levels, on_path, one_by_one=True)
        for a, b in zip(got, expected):
            np.testing.assert_array_equal(a, b)
        for name in ("seen1", "seen2", "slot_of"):
            np.testing.assert_array_equal(getattr(at_once, name), getattr(one_by_one, name), err_msg=name)
        assert at_once.used == one_by_one.used
    if partition == "relaxed":
        assert at_once.used > 1 and (at_once.used == at_once.partitions) == (buckets == 3)  # 3: all taken


def test_selection_key_order():
    n = 5  # sub-goals
    key = lambda nov, goals, level: int(novelty.selection_key(nov, goals, level, 2, n))  # noqa: E731
    assert key(1, 0, 0) > key(2, 5, 9)  # a new atom beats anything else
    assert key(2, 0, 0) > key(3, 5, 9)
    assert key(2, 3, 0) > key(2, 2, 6)  # then more true goal atoms
    assert key(2, 3, 2) > key(2, 3, 1)  # then the higher level
    assert key(3, 3, 50) == key(3, 3, 7)  # levels above N + 1 share a key
    assert key(1, n, n + 1) < novelty.key_bound(2, n) and key(3, 0, 0) == 0
    assert int(novelty.selection_key(3, 0, 4, 0, n)) == 4  # the paper's mode: the level


def test_table_budget_is_refused_with_the_size_before_searching():
    task = bearing_task(2)
    size = novelty.table_bytes(2, novelty.num_partitions(task.num_subgoals), task.num_atoms, task.num_words)
    tiny = SearchConfig.robust(novelty_partition="subgoals", novelty_table_limit_mb=size / 2**20 / 2, max_nodes=100)
    for engine in ("reference", "jax"):
        with pytest.raises(novelty.NoveltyTableTooLarge, match=r"MiB .*partitions x"):
            run_search(task, tiny, engine=engine)
    # width 1 needs one row per partition only and fits
    assert run_search(task, tiny.replace(novelty=1), engine="reference").num_nodes > 1


def test_presets():
    # the paper's settings (Sec. IV) as numbers written here, not read from the presets module
    paper = SearchConfig.for_mode("paper")
    assert (paper.beta, paper.max_nodes, paper.novelty, paper.mode) == (5, 30_000, 0, "paper")
    assert SearchConfig.for_mode("uct") == SearchConfig() and SearchConfig().mode == "uct"
    assert SearchConfig.for_mode("paper", beta=0).mode == "uct"  # an explicit value over the preset
    robust = SearchConfig.for_mode("robust", max_nodes=10)
    assert robust.mode == "robust" and robust.novelty == 2 and robust.max_nodes == 10
    dual = SearchConfig.for_mode("dual", max_nodes=10)
    assert dual.mode == "dual" and dual == robust.replace(dual=True, relaxed_recompute=True)
    assert DEFAULT_MODE == "dual" and set(MODES) == {"dual", "robust", "paper", "uct"}
    assert robust.novelty_partition == "relaxed" and robust.beta == 0
    with pytest.raises(ValueError, match="mode must be one of"):
        SearchConfig.for_mode("fast")
    with pytest.raises(ValueError, match="novelty"):
        SearchConfig(novelty=3)
    with pytest.raises(ValueError, match="novelty_partition"):
        SearchConfig(novelty=1, novelty_partition="depth")


@pytest.mark.parametrize("width,partition", [(1, "subgoals"), pytest.param(2, "subgoals", marks=pytest.mark.slow),
                                             (2, "level")])
@pytest.mark.parametrize("b", [1, pytest.param(2, marks=pytest.mark.slow)])
def test_bearing_engines_agree(b, width, partition):
    walks = (jax_search.WALK_FROM, 0) if (b, width) == (2, 2) else (jax_search.WALK_FROM,)
    config = SearchConfig.robust(novelty=width, novelty_partition=partition, max_nodes=2000)
    result = assert_same_search(bearing_task(b), config, walk_from=walks)
    if width == 2:
        assert result.solved


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_bearing_with_reduction_engines_agree():
    assert assert_same_search(bearing_task(2), SearchConfig.robust(max_nodes=2000), bearing_reduction(2),
                              walk_from=(jax_search.WALK_FROM,)).solved


# one random task in the default suite, the others (a JAX compile each) in the slow step
# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("walks", walk_params())
def test_random_tasks_engines_agree(seed, walks):
    task = random_task(seed)
    for config in (SearchConfig.robust(max_nodes=600), SearchConfig.robust(novelty=1, beta=2, max_nodes=600),
                   SearchConfig.robust(novelty_partition="level", beta=0, prune_repeated_states=True,
                                       max_nodes=600)):
        assert_same_search(task, config, walk_from=walks)


def test_batch_mixes_paper_and_robust_lanes():
    task = bearing_task(1)
    configs = [SearchConfig(beta=5, max_nodes=800), SearchConfig.robust(max_nodes=800),
               SearchConfig.robust(beta=2, max_nodes=500)]
    from jaxpne.search import run_search_batch

    batch = run_search_batch(task, configs)
    for config, result in zip(configs, batch):
        single = run_search(task, config, engine="reference")
        assert (result.plan, result.D) == (single.plan, single.D)


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
@pytest.mark.parametrize("seed", [2, 3, 5])
def test_nothing_is_lost(seed):
    # With repeated states pruned on the path the tree is finite. On a task with no plan the paper's
    # mode expands every node of it before it reports "exhausted"; width-based PNE orders the same
    # nodes differently but deletes none: it ends with exactly the same tree size.
    task = random_task(seed, num_atoms=5, num_actions=7, unreachable=True)
    paper = run_search(task, SearchConfig(beta=2, prune_repeated_states=True, max_nodes=10**5),
                       engine="reference")
    assert paper.reason == "exhausted" and paper.D > 50
    for config in (SearchConfig.robust(prune_repeated_states=True, max_nodes=3000), SearchConfig.robust(
            novelty=1, novelty_partition="level", prune_repeated_states=True, max_nodes=3000)):
        for engine in ("reference", "jax"):
            robust = run_search(task, config, engine=engine)
            assert (robust.reason, robust.D, robust.num_expansions) == ("exhausted", paper.D, paper.num_expansions)


def test_cli_mode_robust(capsys):
    import json

    from jaxpne.cli import main

    assert main(["plan", "--bearings", "1", "--mode", "robust", "--engine", "reference", "--no-ar", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["solved"] and out["config"]["novelty"] == 2 and out["config"]["max_nodes"] == 10**6
    assert out["config"]["beta"] == SearchConfig.robust().beta
    # an option given on the command line overrides the preset; the paper's mode keeps its defaults
    assert main(["plan", "--bearings", "1", "--mode", "robust", "--beta", "3", "--max-nodes", "500",
                 "--engine", "reference", "--no-ar", "--json"]) == 0
    config = json.loads(capsys.readouterr().out)["config"]
    assert (config["beta"], config["max_nodes"], config["novelty"]) == (3, 500, 2)
    assert main(["plan", "--bearings", "1", "--mode", "paper", "--engine", "reference", "--no-ar", "--json"]) == 0
    config = json.loads(capsys.readouterr().out)["config"]
    assert (config["beta"], config["max_nodes"], config["novelty"]) == (5, 30_000, 0)
    # no --mode: the dual configuration (the default since it solved the most of the measured sets)
    assert main(["plan", "--bearings", "1", "--engine", "reference", "--no-ar", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    config = out["config"]
    assert (config["beta"], config["max_nodes"], config["novelty"], config["dual"],
            config["relaxed_recompute"]) == (0, 10**6, 2, True, True)
    assert "shortening" in out  # the planner shortens the default mode's plans (a planner option, not the search's)
    assert out["solved"] and 0 < out["first_pass_nodes"] <= out["D"]

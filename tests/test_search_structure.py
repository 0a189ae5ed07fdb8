"""The search package's structure: a pure kernel, an opt-in compilation cache, Algorithm 1 by name."""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from jaxpne.search import SearchConfig

SEARCH = Path(__file__).resolve().parent.parent / "jaxpne" / "search"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return names


def test_kernel_has_no_host_code():
    imports = _imports(SEARCH / "jax" / "kernel.py")
    assert not {"time", "os", "numpy", "jaxpne.search.jax.host", "jaxpne.search.jax.compile_cache"} & imports
    assert "jax.config" not in (SEARCH / "jax" / "kernel.py").read_text()


def _run(code: str, opt_in: bool = False) -> str:
    env = {k: v for k, v in os.environ.items() if k != "JAXPNE_COMPILE_CACHE"}
    if opt_in:
        env["JAXPNE_COMPILE_CACHE"] = "1"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                         cwd=SEARCH.parent.parent, env=env)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_compilation_cache_is_opt_in(tmp_path):
    # a search without the opt-in leaves jax.config alone; asking for the cache does not import JAX
    code = (
        "import sys\n"
        "from jaxpne.search.jax.compile_cache import enable_compilation_cache\n"
        "from jaxpne.problems.bearing import bearing_task\n"
        "from jaxpne.search import SearchConfig, run_search\n"
        "assert 'jax' not in sys.modules\n"
        "run_search(bearing_task(1), SearchConfig(beta=2, max_nodes=50), engine='jax')\n"
        "import jax\n"
        "before = jax.config.jax_compilation_cache_dir\n"
        f"enable_compilation_cache({str(tmp_path / 'other')!r})\n"
        "print(before, jax.config.jax_compilation_cache_dir)\n")
    assert _run(code) == f"None {tmp_path / 'other'}"
    # with the user's opt-in the engine uses the cache folder by itself: no caller turns it on
    code = ("import os, jax\n"
            f"os.environ['JAXPNE_CACHE_DIR'] = {str(tmp_path)!r}\n"
            "from jaxpne.problems.bearing import bearing_task\n"
            "from jaxpne.search import SearchConfig, run_search\n"
            "run_search(bearing_task(1), SearchConfig(beta=2, max_nodes=50), engine='jax')\n"
            "print(jax.config.jax_compilation_cache_dir)\n")
    assert _run(code, opt_in=True) == str(tmp_path / "jax")


def test_reference_names_the_papers_routines():
    from jaxpne.search import reference

    for name in ("choose_node", "find_actions", "simulate_action", "backpropagate", "get_path"):
        doc = getattr(reference, name).__doc__
        assert "line" in doc, name


def test_the_reference_is_the_plain_statement():
    # the oracle shares no optimisation with what it checks: it imports nothing of the NumPy engine
    # (numpy engine -> reference, one way) and keeps no best_open upkeep or scan limit of its own
    from jaxpne.search import numpy_engine, reference

    assert not {n for n in _imports(SEARCH / "reference.py") if "numpy_engine" in n}
    assert "jaxpne.search.reference" in _imports(SEARCH / "numpy_engine.py")
    for name in ("SCAN_MAX_NODES", "update_best_open", "set_up_best_open", "rank_order"):
        assert not hasattr(reference, name) and hasattr(numpy_engine, name), name


def _same_tree(task, config):
    import numpy as np

    from jaxpne.search import numpy_engine, reference

    a, tree_a = numpy_engine.search(task, config, return_tree=True, scan_max_nodes=0)
    b, tree_b = reference.search(task, config, return_tree=True)
    assert (a.D, a.plan, a.reason, a.num_expansions) == (b.D, b.plan, b.reason, b.num_expansions)
    for name in ("parent", "action", "level", "sigma", "visits", "open"):
        np.testing.assert_array_equal(getattr(tree_a, name), getattr(tree_b, name), err_msg=name)


def test_incremental_selection_equals_the_scan():
    # best_open kept along the expanded node's path (the NumPy engine) chooses what a scan over all
    # open nodes (the reference) chooses
    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search import SearchConfig

    task = bearing_task(2)
    for config in (SearchConfig(beta=0, max_nodes=1500), SearchConfig(beta=2, max_nodes=1500),
                   SearchConfig(beta=5, max_nodes=3000), SearchConfig(beta=5, max_nodes=1500, seed=7),
                   SearchConfig(beta=2, max_nodes=1500, anytime=True, prune_repeated_states=True)):
        _same_tree(task, config)


def test_auto_engine_gives_the_same_result_either_way(monkeypatch):
    import jaxpne.search as search
    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search import SearchConfig, run_search

    task, config = bearing_task(2), SearchConfig(beta=5, max_nodes=2000)
    small = run_search(task, config, engine="auto")  # ends within the NumPy engine's share
    assert small.engine == "numpy" and small.config == config
    monkeypatch.setattr(search, "auto_numpy_nodes", lambda: 100)  # the NumPy engine stops early: JAX from the root
    large = run_search(task, config, engine="auto")
    assert large.engine == "jax"
    assert (small.plan, small.D, small.reason) == (large.plan, large.D, large.reason)


def test_auto_engine_chooses_per_pass_of_a_dual_search(monkeypatch):
    """A pruned pass that ends within the NumPy engine's share is kept; only the complete pass, which
    goes past it, runs again on JAX (one JAX run, of that pass), and the result is the reference's."""
    import jaxpne.search as search
    from helpers import random_task
    from jaxpne.search import SearchConfig, run_search
    from jaxpne.search.jax import host as jax_search

    task = random_task(2, num_atoms=5, num_actions=7, unreachable=True)
    config = SearchConfig.robust(dual=True, relaxed_recompute=True, prune_repeated_states=True, max_nodes=3000)
    alone = run_search(task, config, engine="reference")
    share = alone.first_pass_nodes + 1
    assert alone.D - alone.first_pass_nodes > share  # the complete pass goes past the share
    monkeypatch.setattr(search, "auto_numpy_nodes", lambda: share)
    runs = []

    def counted(task, configs, *args, **kwargs):
        runs.append(configs)
        return run_jax(task, configs, *args, **kwargs)

    run_jax = jax_search.run_jax
    monkeypatch.setattr(jax_search, "run_jax", counted)
    auto = run_search(task, config, engine="auto")
    assert [[c.novelty_prune for c in configs] for configs in runs] == [[False]]  # the complete pass only
    assert auto.engine == "jax" and auto.config == config
    assert ((auto.plan, auto.D, auto.reason, auto.first_pass_nodes, auto.num_expansions)
            == (alone.plan, alone.D, alone.reason, alone.first_pass_nodes, alone.num_expansions))


def test_auto_engine_hands_over_later_on_a_cpu_only_install(monkeypatch):
    import jaxpne.search as search
    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search import SearchConfig, run_search

    monkeypatch.setenv("JAX_PLATFORMS", "cpu")  # a CPU-only install: the NumPy engine builds a larger share
    assert not search.accelerator_installed()
    assert search.auto_numpy_nodes() == search.AUTO_NUMPY_NODES_CPU > search.AUTO_NUMPY_NODES
    config = SearchConfig(beta=5, max_nodes=search.AUTO_NUMPY_NODES + 2000)
    result = run_search(bearing_task(3), config, engine="auto")
    assert result.engine == "numpy" and result.D > search.AUTO_NUMPY_NODES and result.config == config
    monkeypatch.setattr(search, "accelerator_installed", lambda: True)
    assert search.auto_numpy_nodes() == search.AUTO_NUMPY_NODES


@pytest.mark.parametrize("config", [SearchConfig(beta=5, max_nodes=3000), SearchConfig(beta=2, max_nodes=3000, seed=3),
                                    SearchConfig.robust(max_nodes=3000), SearchConfig.robust(beta=2, seed=5, max_nodes=3000)])
def test_numpy_engine_hands_the_scan_over_mid_search(monkeypatch, config):
    # the NumPy engine scans up to SCAN_MAX_NODES nodes, then sets best_open up in bulk and updates
    # it along the path: the same tree as the scan alone (the reference), and best_open as the path
    # update kept from the start keeps it
    import numpy as np

    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search import numpy_engine, reference

    monkeypatch.setattr(numpy_engine, "SCAN_MAX_NODES", 100)
    task = bearing_task(2)
    handed, handed_tree = numpy_engine.search(task, config, return_tree=True)
    scan, scan_tree = reference.search(task, config, return_tree=True)
    path, path_tree = numpy_engine.search(task, config, scan_max_nodes=0, return_tree=True)
    assert handed.D == scan.D > 100 and (handed.plan, handed.num_expansions) == (scan.plan, scan.num_expansions)
    for name in ("parent", "action", "visits", "key", "open"):
        np.testing.assert_array_equal(getattr(handed_tree, name), getattr(scan_tree, name), err_msg=name)
    np.testing.assert_array_equal(handed_tree.best_open, path_tree.best_open)


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_walk_and_scan_choose_the_same_nodes():
    # the JAX engine selecting by the walk from the start, or switching from the scan to the walk
    # between buffer sizes (best_open set up in bulk), builds the reference's tree
    import numpy as np

    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search import SearchConfig, reference
    from jaxpne.search.jax import host as jax_search

    task = bearing_task(2)
    for config in (SearchConfig(beta=5, max_nodes=9000), SearchConfig(beta=2, max_nodes=9000, seed=3)):
        ref, ref_tree = reference.search(task, config, return_tree=True)
        for walk_from in (0, 8192):
            (jx,), (tree,) = jax_search.run_jax(task, [config], return_trees=True, walk_from=walk_from)
            assert (jx.D, jx.plan, jx.num_expansions) == (ref.D, ref.plan, ref.num_expansions)
            np.testing.assert_array_equal(tree["parent"], ref_tree.parent)
            np.testing.assert_array_equal(tree["visits"], ref_tree.visits)


def test_block_helpers_running_count_and_penalty_lookup_match_their_direct_forms():
    # the loop's dynamic-slice forms of a scatter, a gather, cumsum and a table lookup (kernel speed)
    import jax.numpy as jnp
    import numpy as np

    from jaxpne.search import common

    from jaxpne.search.jax import expansion, tree

    rng = np.random.default_rng(5)
    for size, p in [(32, 0.5), (1024, 0.0), (1024, 0.01), (1024, 0.05), (1024, 0.5), (1024, 1.0), (2048, 0.05)]:
        mask = rng.random(size) < p
        counts = expansion.running_count(jnp.asarray(mask))
        np.testing.assert_array_equal(np.asarray(counts.before), np.cumsum(mask)[31::32] - mask.reshape(-1, 32).sum(1))
        # the (r + 1)-th true entry for every r, and the size past the last one
        ranks = jnp.arange(size + 3, dtype=jnp.int32)
        expected = np.concatenate([np.flatnonzero(mask), np.full(size + 3 - mask.sum(), size)])
        np.testing.assert_array_equal(np.asarray(expansion.nth_true(counts, ranks)), expected)
    buf = np.arange(100, dtype=np.int32)
    for start in (0, 40, 90, 99):  # a window that would run past the buffer moves back
        w, slots = tree.block_window(jnp.int32(start), 32, 100)
        assert int(w) == min(start, 68) and list(np.asarray(slots)) == list(range(int(w), int(w) + 32))
        valid = np.asarray(slots) >= start
        out = np.asarray(tree.write_block(jnp.asarray(buf), w, -np.asarray(slots), jnp.asarray(valid)))
        expected = buf.copy()
        expected[start:min(start + 32, 100)] *= -1
        np.testing.assert_array_equal(out, expected)
        np.testing.assert_array_equal(np.asarray(tree.read_block(jnp.asarray(buf), w, 32)), buf[int(w):int(w) + 32])
    table = common.penalty_table(3.0, 5001)
    for sigma in (np.array([0, 1, 2, 1023]), np.array([1, 1024, 5000, 7000])):  # the slice, then the whole table
        got = np.asarray(expansion.penalty_of(jnp.asarray(table), jnp.asarray(sigma, np.int32)))
        np.testing.assert_array_equal(got, table[np.minimum(sigma, 5000)])


def test_the_kernel_spec_is_the_one_static_argument_built_by_kernel_inputs():
    import dataclasses
    import inspect

    from jaxpne.problems.bearing import bearing_task
    from jaxpne.search.jax import host, kernel
    from jaxpne.search.jax.spec import KernelSpec

    assert list(inspect.signature(kernel.search_batch).parameters) == ["task", "lanes", "spec"]
    assert list(inspect.signature(kernel.search_lane).parameters) == ["task", "lane", "spec"]
    task = bearing_task(2)
    # lanes that differ only in their arrays (beta, c, kappa, node limit) share one spec: one compile
    paper = SearchConfig(beta=5, max_nodes=3000)
    _, _, one = host.kernel_inputs(task, [paper])
    _, lanes, both = host.kernel_inputs(task, [paper, paper.replace(beta=2, c=0.5, kappa=2.0, max_nodes=2000)])
    assert one == both and hash(one) == hash(both) and lanes.beta.tolist() == [5, 2]
    with pytest.raises(dataclasses.FrozenInstanceError):
        one.walk_from = 7
    # what changes the traced loop cannot share a batch, and says which setting it is
    with pytest.raises(ValueError, match="novelty"):
        host.kernel_inputs(task, [paper, SearchConfig.robust(max_nodes=3000)])
    with pytest.raises(ValueError, match="increasing"):
        KernelSpec(capacities=(8192, 4096))
    robust = host.kernel_inputs(task, [SearchConfig.robust(max_nodes=3000)])[2]
    assert robust.novelty_width > 0 and robust.num_partitions % 8 == 0 and robust != one

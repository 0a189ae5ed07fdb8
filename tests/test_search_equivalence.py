"""The reference and the JAX engine build the same tree, node for node (deterministic tie-break).

Bearing task b = 1..4, beta in {0, 2, 5}, with action reduction from IK (and without); small generated
STRIPS problems (``jaxpne.problems.generators``), and the small IPC problems under ``-m ipc``. The default suite
uses a reduced node limit; the paper's 3 * 10^4 runs under ``-m slow``. The comparison itself is
``helpers.assert_same_search`` (every tree field, the open nodes' keys, the results), shared with the
other files that compare the engines.
"""

from __future__ import annotations

import pytest

from jaxpne.problems.bearing import bearing_task
from jaxpne.pddl.grounding import load_task
from jaxpne.search import SearchConfig, reference
from jaxpne.search.jax import host as jax_search
from helpers import assert_same_search, bearing_reduction


@pytest.mark.parametrize("beta", [0, 2, 5])
@pytest.mark.parametrize("b", [1, 2] + [pytest.param(b, marks=pytest.mark.slow) for b in (3, 4)])
def test_bearing_with_ar(b, beta):
    assert_same_search(bearing_task(b), SearchConfig(beta=beta, max_nodes=6000), bearing_reduction(b))


@pytest.mark.parametrize("beta", [0, 2, 5])
@pytest.mark.parametrize("b", [1, 2] + [pytest.param(b, marks=pytest.mark.slow) for b in (3, 4)])
def test_bearing_without_ar(b, beta):
    assert_same_search(bearing_task(b), SearchConfig(beta=beta, max_nodes=4000))


@pytest.mark.slow
@pytest.mark.parametrize("beta", [0, 2, 5])
@pytest.mark.parametrize("b", [1, 2, 3, 4, 5])
def test_bearing_paper_node_limit(b, beta):
    assert_same_search(bearing_task(b), SearchConfig(beta=beta), bearing_reduction(b))


# (generator, seed, sizes), near the sizes of the small IPC problems below
GENERATED = [
    ("miconic", 0, {"floors": 4, "passengers": 2}),
    ("miconic", 1, {"floors": 6, "passengers": 4}),
    ("visitall", 0, {"width": 5, "height": 5}),
    ("blocksworld", 2, {"blocks": 5}),
    ("blocksworld", 0, {"blocks": 4}),
    ("gripper", 0, {"balls": 4}),
    ("logistics", 0, {}),
]

IPC_SMALL = [
    ("blocks", "probBLOCKS-4-0.pddl"),
    ("miconic", "s2-0.pddl"),
    ("miconic", "s6-0.pddl"),
    ("satellite", "p01-pfile1.pddl"),
    ("visitall", "problem05-full.pddl"),
    ("gripper", "prob01.pddl"),
    ("logistics00", "probLOGISTICS-4-0.pddl"),
]


@pytest.mark.parametrize("name,seed,sizes", GENERATED, ids=[f"{n}-s{s}" for n, s, _ in GENERATED])
def test_generated(generated, name, seed, sizes):
    task = load_task(*generated(name, seed, **sizes))
    for beta in (0, 2, 5):
        assert_same_search(task, SearchConfig(beta=beta, max_nodes=3000))


def test_some_generated_are_solved(generated):
    # guard against a suite of unsolved runs comparing nothing but node-limit trees
    solved = 0
    for name, seed, sizes in GENERATED[:5]:
        task = load_task(*generated(name, seed, **sizes))
        solved += reference.search(task, SearchConfig(beta=5, max_nodes=5000)).solved
    assert solved >= 4


@pytest.mark.ipc
@pytest.mark.parametrize("domain,problem", IPC_SMALL)
def test_ipc_benchmarks(ipc_dir, domain, problem):
    task = load_task(ipc_dir / domain / "domain.pddl", ipc_dir / domain / problem)
    for beta in (0, 2, 5):
        assert_same_search(task, SearchConfig(beta=beta, max_nodes=3000))


@pytest.mark.ipc
def test_some_ipc_benchmarks_are_solved(ipc_dir):
    solved = 0
    for domain, problem in IPC_SMALL[:5]:
        task = load_task(ipc_dir / domain / "domain.pddl", ipc_dir / domain / problem)
        solved += reference.search(task, SearchConfig(beta=5, max_nodes=5000)).solved
    assert solved >= 4


@pytest.mark.parametrize("option", [{"sigma_per_schema": True}, {"prune_repeated_states": True},
                                    {"seed": 3}, {"c": 0.5, "kappa": 1.0}, {"anytime": True}])
def test_options_agree(option):
    config = SearchConfig(beta=5, max_nodes=3000, **option)
    assert_same_search(bearing_task(2), config, bearing_reduction(2))


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_plain_buffer_equals_ladder():
    # the capacity ladder is an implementation detail: one full-size buffer gives the same search
    task, config = bearing_task(3), SearchConfig(beta=2, max_nodes=9000)
    reduction = bearing_reduction(3)
    (a,) = jax_search.run_jax(task, [config], reduction)
    (b,) = jax_search.run_jax(task, [config], reduction, ladder=False)
    assert (a.plan, a.D, a.A, a.num_expansions) == (b.plan, b.D, b.A, b.num_expansions)


def test_ladder_doubles_only_while_selection_scans():
    # each size is one more loop to compile: past walk_from (the walk's cost does not follow the
    # buffer) the ladder jumps to the full capacity; walk_from = 0 is one full-size loop
    walk_from = jax_search.WALK_FROM
    assert jax_search.capacity_ladder(2**20, 4096, until=walk_from) == (4096, 8192, 16384, 2**20)
    assert jax_search.capacity_ladder(12288, 4096, until=walk_from) == (4096, 8192, 12288)
    assert jax_search.capacity_ladder(2**20, 4096, until=0) == (2**20,)
    assert jax_search.capacity_ladder(2**20, 4096) == tuple(4096 * 2**k for k in range(9))

"""Stochastic outcomes (paper Sec. III-D): failure model, outcome hash, both engines node for node.

The model file and ``--shutter-failure`` give action schemas a failure probability; a failed action
leaves the state unchanged. Both engines draw each outcome from the same counter-based hash of
(seed, expanded node, action), so their trees agree node for node for f > 0 as for f = 0.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from jaxpne.problems.bearing import bearing_task
from jaxpne.core.errors import PlanningInputError
from jaxpne.search import SearchConfig, check_plan, outcomes, reference, run_search
from jaxpne.search.jax import host as jax_search
from helpers import TREE_FIELDS, assert_same_search, bearing_reduction


def test_outcome_bits_same_in_numpy_and_jax():
    nodes = np.arange(0, 5000, 7, dtype=np.int32)
    for seed_mix in (np.uint32(0), np.uint32(12345), np.uint32(0xFFFFFFFF)):
        for node in (0, 1, 977):
            acts = np.arange(300, dtype=np.int32)
            ref = outcomes.outcome_bits(seed_mix, node, acts)
            jx = np.asarray(outcomes.outcome_bits(seed_mix, jnp.int32(node), jnp.asarray(acts), xp=jnp))
            np.testing.assert_array_equal(ref, jx)
        np.testing.assert_array_equal(outcomes.outcome_bits(seed_mix, nodes, 3),
                                      np.asarray(outcomes.outcome_bits(seed_mix, jnp.asarray(nodes), 3, xp=jnp)))


def test_outcome_bits_are_uniform_enough_for_the_thresholds():
    """The fraction of bits below round(f 2^32) is f to within sampling error, for each f used."""
    bits = outcomes.outcome_bits(np.uint32(99), np.arange(200_000) // 50, np.arange(200_000) % 50)
    for f in (0.1, 0.3, 0.5):
        frac = float(np.mean(bits < np.uint32(round(f * 2**32))))
        assert abs(frac - f) < 4 * np.sqrt(f * (1 - f) / bits.size)


def test_outcomes_differ_from_the_tiebreak_hash():
    from jaxpne.search import common

    idx = np.arange(1000)
    word = common.seed_word(5)
    assert not np.array_equal(outcomes.outcome_bits(word, idx, 0), common.tiebreak_priority(word, idx))


def test_shutter_failure_model_names_the_present_schemas():
    task = bearing_task(1)
    model = outcomes.shutter_failure(task, 0.3)
    assert {s for s, _ in model} == {s for s in task.schema_names if s.startswith("present")}
    assert all(f == 0.3 for _, f in model)
    assert outcomes.shutter_failure(task, 0.0) == ()
    thresholds = outcomes.failure_thresholds(task, model)
    present = np.array([s.startswith("present") for s in task.action_schemas])
    assert (thresholds[~present] == 0).all() and (thresholds[present] == round(0.3 * 2**32)).all()


@pytest.mark.parametrize("bad", [1.0, -0.1, float("nan"), 1.5])
def test_shutter_failure_out_of_range_is_a_user_error(bad):
    with pytest.raises(PlanningInputError, match="--shutter-failure"):
        outcomes.shutter_failure(bearing_task(1), bad)


@pytest.mark.parametrize("text, where", [
    ("[failure]\npresent-top = 0.3\nfly = 0.1\n", "failure.fly"),
    ("[failure]\npresent-top = 1.0\n", "failure.present-top"),
    ("[failure]\npresent-top = nan\n", "failure.present-top"),
    ("[failure]\npresent-top = -0.2\n", "failure.present-top"),
    ("[failure]\npresent-top = \"x\"\n", "failure.present-top"),
    ("[failures]\npresent-top = 0.2\n", "failures"),
    ("[failure\n", "TOML"),
    ("[failure]\n", "non-empty"),
])
def test_model_file_errors_name_file_and_key(tmp_path, text, where):
    path = tmp_path / "model.toml"
    path.write_text(text)
    with pytest.raises(PlanningInputError) as err:
        outcomes.load_failure_model(path, bearing_task(1))
    assert str(path) in str(err.value) and where in str(err.value)


def test_model_file_bad_bytes(tmp_path):
    path = tmp_path / "model.toml"
    path.write_bytes(b"[failure]\npresent-top = 0.3 \xff\n")
    with pytest.raises(PlanningInputError, match="UTF-8"):
        outcomes.load_failure_model(path, bearing_task(1))


def test_model_file_any_schema(tmp_path):
    path = tmp_path / "model.toml"
    path.write_text("[failure]\npick-top = 0.25\npresent-top = 0.5\nplace-top = 0\n")
    assert outcomes.load_failure_model(path, bearing_task(1)) == (("pick-top", 0.25), ("present-top", 0.5))


@pytest.mark.parametrize("seed", [None, pytest.param(3, marks=pytest.mark.slow)])
@pytest.mark.parametrize("b", [1, 2])
def test_zero_failure_gives_todays_tree_bit_for_bit(b, seed):
    """f = 0 (an empty model and a model whose probabilities are all 0) = the deterministic tree."""
    task = bearing_task(b)
    base = SearchConfig(beta=5, max_nodes=3000, seed=seed)
    zero = base.replace(failure=(("present-top", 0.0),))
    (r0, t0), (r1, t1) = _trees(task, base), _trees(task, zero)
    assert (r0.plan, r0.D, r0.reason) == (r1.plan, r1.D, r1.reason)
    for name in TREE_FIELDS:
        np.testing.assert_array_equal(t0[name], t1[name], err_msg=name)


def _trees(task, config):
    (res,), (tree,) = jax_search.run_jax(task, [config], None, return_trees=True)
    return res, tree


@pytest.mark.parametrize("f", [0.3, 0.6])
@pytest.mark.parametrize("b", [1, 2, pytest.param(3, marks=pytest.mark.slow)])
def test_engines_agree_node_for_node_with_failures(b, f):
    task = bearing_task(b)
    config = SearchConfig(beta=5, max_nodes=2500 if b < 3 else 1500, seed=11,
                          failure=outcomes.shutter_failure(task, f))
    ref = assert_same_search(task, config, bearing_reduction(b))
    assert ref.plan_nodes[0] == 0 and len(ref.plan_nodes) == len(ref.plan) + 1 if ref.solved else True


def test_failed_children_keep_the_parent_state():
    task = bearing_task(2)
    config = SearchConfig(beta=0, max_nodes=3000, seed=1, failure=outcomes.shutter_failure(task, 0.5))
    _, tree = reference.search(task, config, None, return_tree=True)
    present = np.array([s.startswith("present") for s in task.action_schemas])
    children = np.arange(1, tree.size)
    parents = tree.parent[children]
    same = (tree.states[children] == tree.states[parents]).all(axis=1)
    # children whose action, had it succeeded, would have changed the state (NumPy successor)
    changing = np.array([(task.successor(tree.states[p], a) != tree.states[p]).any()
                         for p, a in zip(parents, tree.action[children])])
    by_present = present[tree.action[children]] & changing
    assert by_present.sum() > 100
    # about half of those present children failed; no other action ever left the state as it was
    assert 0.35 < same[by_present].mean() < 0.65
    assert not same[~present[tree.action[children]] & changing].any()
    assert (tree.reward[children][same] == 0).all()


def test_stochastic_plan_is_validated_with_its_failed_steps():
    task = bearing_task(1)
    # f = 0.8: both cameras' present children of a node fail together often enough for the plan to
    # go through a failed step (seed 0: steps 3 and 5, as both engines draw them)
    config = SearchConfig(beta=5, max_nodes=30_000, seed=0, failure=outcomes.shutter_failure(task, 0.8))
    result = run_search(task, config, engine="reference")
    assert result.solved
    failed = outcomes.failed_steps(task, config, result.plan_nodes, result.plan)
    assert failed, "some present step of the plan failed in the tree"
    assert all(task.action_schemas[result.plan[k]].startswith("present") for k in failed)
    assert outcomes.validate_with_outcomes(task, result.plan, failed).ok
    # marking the first step (a pick, which every later step needs) as failed breaks the plan
    assert 0 not in failed
    assert not outcomes.validate_with_outcomes(task, result.plan, [0] + failed).ok
    check_plan(task, result)

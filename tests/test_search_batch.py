"""Batched searches: lanes with different settings stay independent; the public API contract."""

from __future__ import annotations

import json

import pytest

from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig, reference, run_search, run_search_batch

SETTINGS = [
    SearchConfig(beta=0, max_nodes=2000),
    SearchConfig(beta=2, max_nodes=3000),
    SearchConfig(beta=5, max_nodes=3000, seed=11),
    SearchConfig(beta=5, max_nodes=1500, c=0.7, kappa=2.0),
    SearchConfig(beta=1, max_nodes=2500, sigma_per_schema=True),
    SearchConfig(beta=5, max_nodes=3000),
]


def key(r):
    return (r.solved, r.reason, r.plan, r.D, r.A, r.I, r.num_expansions, r.max_subgoals)


# vmap is the accelerator path; on CPU (the default suite) it only costs a compile: slow step
@pytest.mark.parametrize("batch_mode", ["map", pytest.param("vmap", marks=pytest.mark.slow)])
def test_lanes_are_independent(batch_mode):
    # each lane of one compiled batch equals its own single run (and the reference)
    task = bearing_task(2)
    batch = run_search_batch(task, SETTINGS, batch_mode=batch_mode)
    for config, lane in zip(SETTINGS, batch):
        single = run_search(task, config, engine="jax")
        assert key(lane) == key(single), config
        assert key(lane) == key(reference.search(task, config)), config
        assert lane.config == config


# slow step (a JAX compile of its own): the default suite keeps a cheaper test of the same property
@pytest.mark.slow
def test_seed_batch_and_mixed_prune_groups():
    task = bearing_task(1)
    base = SearchConfig(beta=5, max_nodes=2000)
    seeds = [None, 1, 2, 3]
    batch = run_search_batch(task, seeds, base=base)
    assert [r.config.seed for r in batch] == seeds
    for seed, lane in zip(seeds, batch):
        assert key(lane) == key(run_search(task, base.replace(seed=seed), engine="reference"))
    # configs that change the compiled loop are split into groups; order is kept
    mixed = [base, base.replace(prune_repeated_states=True), base.replace(seed=5)]
    out = run_search_batch(task, mixed)
    assert [r.config for r in out] == mixed
    assert key(out[1]) == key(run_search(task, mixed[1], engine="reference"))


def test_result_to_dict_is_json():
    result = run_search(bearing_task(1), SearchConfig(beta=5))
    data = json.loads(json.dumps(result.to_dict()))
    assert data["solved"] and data["D"] == result.D and data["L"] == len(data["plan"])
    assert data["plan_names"] == result.plan_names and data["config"]["beta"] == 5


def test_invalid_plan_raises(monkeypatch):
    task = bearing_task(1)
    good = reference.search(task, SearchConfig(beta=5))
    bad = type(good)(**{**good.__dict__, "plan": good.plan[:-1]})
    monkeypatch.setattr(reference, "search", lambda *a, **k: bad)
    with pytest.raises(AssertionError, match="invalid plan"):
        run_search(task, SearchConfig(beta=5), engine="reference")


def test_unknown_engine():
    with pytest.raises(ValueError):
        run_search(bearing_task(1), engine="gpu-magic")


def test_config_validation():
    with pytest.raises(ValueError):
        SearchConfig(beta=-1)
    with pytest.raises(ValueError):
        SearchConfig(max_nodes=0)

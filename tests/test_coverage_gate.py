"""The coverage gate (``pytest -m coverage``; .ci/run): a fixed sample planned with a node limit.

Every item of ``tests/data/coverage_sample.toml`` -- two problems per domain of the ../shared sets, b = 8
and 16 of every bearing reading -- is planned by ``jaxpne plan`` with the sample's node limit and must
be solved with D at most 1.5 times the D recorded for it in ``tests/data/coverage_recorded.json``. The
recorded values are a measurement of the shipped algorithm (``scripts/record_coverage.py``), never
computed here; record them again when the search improves. An item recorded as unsolved is an
expected failure while it stays unsolved, and fails the gate once it is solved (then record again, so
that it is held to its new D). ../shared is found as the IPC tests find it; a missing folder fails.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

from conftest import IPC_BENCHMARKS
from jaxpne.search.presets import DEFAULT_MODE
from jaxpne.apps.sweep.coverage import D_FACTOR, load_sample, plan_item, read_recorded

pytestmark = pytest.mark.coverage

DATA = Path(__file__).parent / "data"
SAMPLE = load_sample(DATA / "coverage_sample.toml")
RECORDED = DATA / "coverage_recorded.json"
SHARED = IPC_BENCHMARKS.parent  # ../shared (or the parent of $JAXPNE_IPC_BENCHMARKS)
RECORD = "python scripts/record_coverage.py"


@pytest.fixture(scope="module")
def shared():
    missing = [f for f in SAMPLE.folders if not (SHARED / f).is_dir()]
    if missing:
        pytest.fail(f"{', '.join(missing)} not found under {SHARED}: -m coverage needs the ../shared sets "
                    "beside the checkout (or set JAXPNE_IPC_BENCHMARKS to its benchmarks folder)")
    return SHARED


@pytest.fixture(scope="module")
def recorded():
    if not RECORDED.is_file():
        pytest.fail(f"{RECORDED} missing: run {RECORD}")
    data = read_recorded(RECORDED)
    if data["max_nodes"] != SAMPLE.max_nodes:
        pytest.fail(f"recorded with max_nodes {data['max_nodes']}, the sample says {SAMPLE.max_nodes}: run {RECORD}")
    if data["mode"] != DEFAULT_MODE:
        warnings.warn(f"the coverage values were recorded with --mode {data['mode']}, the default is now "
                      f"{DEFAULT_MODE}: the gate runs {data['mode']}; record again with {RECORD}", stacklevel=1)
    return data


@pytest.mark.parametrize("item", SAMPLE.items, ids=[i.key for i in SAMPLE.items])
def test_item_is_solved_within_its_recorded_tree(item, shared, recorded, tmp_path):
    before = recorded["results"].get(item.key)
    if before is None:
        pytest.fail(f"{item.key} is in the sample but not recorded: run {RECORD}")
    mode = recorded["mode"]
    now = plan_item(item, shared, tmp_path, SAMPLE.max_nodes, None if mode == DEFAULT_MODE else mode)
    if not before["solved"]:
        if now["solved"]:
            pytest.fail(f"{item.key}: recorded unsolved, solved now (D={now['D']}, L={now['L']}): record again "
                        f"with {RECORD} so that it is held to its D")
        pytest.xfail(f"recorded unsolved with --mode {mode} and {SAMPLE.max_nodes} nodes ({before['reason']})")
    assert now["solved"], (f"{item.key}: not solved with --mode {mode} and {SAMPLE.max_nodes} nodes "
                           f"({now['reason']}, D={now['D']}); recorded solved with D={before['D']}")
    assert now["D"] <= D_FACTOR * before["D"], (f"{item.key}: D={now['D']} > {D_FACTOR} x the recorded "
                                                f"{before['D']} (--mode {mode})")


def test_the_sample_covers_every_reading_and_two_problems_per_grounded_domain(shared):
    """The sample as the gate promises it: every reading at b = 8 and 16; two problems of every domain
    folder of the ../shared sets, except those listed as not grounded yet, and fewer only where the
    file says which problem was too slow and what was measured."""
    from collections import Counter

    from jaxpne.problems.domains.readings import READINGS

    readings = {(i.reading, i.bearings) for i in SAMPLE.items if i.reading is not None}
    assert readings == {(r, b) for r in READINGS for b in (8, 16)}
    per_domain = Counter((i.folder, i.problem.split("/")[0]) for i in SAMPLE.items if i.reading is None)
    assert all(n == 2 or (n == 1 and key in SAMPLE.too_slow) for key, n in per_domain.items()), per_domain
    for folder in SAMPLE.folders:
        on_disk = {(folder, d.parent.name) for d in (shared / folder).glob("*/domain.pddl")}
        listed = set(per_domain) | set(SAMPLE.not_grounded) | set(SAMPLE.too_slow)
        assert on_disk == {k for k in listed if k[0] == folder}, folder


def test_a_domain_left_out_still_does_not_ground(shared):
    """A domain is out of the sample only while the front end refuses it; once it grounds, this fails:
    move its line to problems and record again. (One test over every listed domain, so that the list
    may be empty, as it is since every domain grounds.)"""
    from jaxpne.core.errors import PlanningInputError
    from jaxpne.pddl.grounding import load_task

    for folder, domain in sorted(SAMPLE.not_grounded):
        problems = sorted(p for p in (shared / folder / domain).glob("*.pddl") if p.name != "domain.pddl")
        with pytest.raises(PlanningInputError):
            load_task(shared / folder / domain / "domain.pddl", problems[0])

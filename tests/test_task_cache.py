"""The on-disk cache of ground tasks (jaxpne.pddl.task_cache): a hit is the task the front end builds, and
every input the key covers (file bytes, file names, front-end code) invalidates it."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from jaxpne.pddl import task_cache
from jaxpne.core.errors import PlanningInputError
from jaxpne.pddl.grounding import load_task as ground_files

DATA = Path(__file__).parent / "data"
LIMIT = 2_000_000


@pytest.fixture
def files(tmp_path, monkeypatch):
    monkeypatch.setenv("JAXPNE_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("JAXPNE_TASK_CACHE", raising=False)
    domain, problem = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    domain.write_text((DATA / "mini-domain.pddl").read_text())
    problem.write_text((DATA / "mini-problem.pddl").read_text())
    return domain, problem


def assert_same_task(a, b):
    for name in ("name", "atoms", "action_names", "action_schemas", "action_args", "domain_file", "problem_file",
                 "notes"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("pre_pos", "pre_neg", "add", "delete", "init", "goal"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert getattr(a, name).dtype == getattr(b, name).dtype


def test_a_hit_is_the_task_the_front_end_builds(files):
    domain, problem = files
    first, cached = task_cache.load_task(domain, problem, LIMIT)
    assert not cached
    second, cached = task_cache.load_task(domain, problem, LIMIT)
    assert cached
    assert_same_task(second, ground_files(domain, problem))
    assert_same_task(second, first)
    assert second.action_index(second.action_names[-1]) == second.num_actions - 1  # lookups work after loading


def test_changed_bytes_or_names_are_other_keys(files, tmp_path):
    domain, problem = files
    task_cache.load_task(domain, problem, LIMIT)
    text = problem.read_text()
    goal_atoms_before = ground_files(domain, problem).num_subgoals
    # same name, one goal atom fewer: must be ground again, not read back
    start = text.index("(:goal")
    inner = text[start:]
    first_atom = inner.index("(", inner.index("(and") + 1)
    end = inner.index(")", first_atom) + 1
    problem.write_text(text[:start] + inner[:first_atom] + inner[end:])
    task, cached = task_cache.load_task(domain, problem, LIMIT)
    assert not cached and task.num_subgoals == goal_atoms_before - 1
    assert_same_task(task, ground_files(domain, problem))
    # the same bytes under another name: the name is in the task (messages, notes), so another key
    other = tmp_path / "renamed.pddl"
    other.write_bytes(problem.read_bytes())
    task, cached = task_cache.load_task(domain, other, LIMIT)
    assert not cached and task.problem_file == str(other)


def test_other_front_end_code_is_another_key(files, monkeypatch):
    domain, problem = files
    task_cache.load_task(domain, problem, LIMIT)
    assert task_cache.load_task(domain, problem, LIMIT)[1]
    monkeypatch.setattr(task_cache, "_code_hash", "0" * 64)  # as if a front-end module had changed
    assert not task_cache.load_task(domain, problem, LIMIT)[1]


def test_the_code_hash_covers_the_front_end_sources():
    package_root = Path(task_cache.__file__).parents[1]
    for name in task_cache.FRONT_END_MODULES:
        assert (package_root / (name.replace(".", "/") + ".py")).is_file(), name
    # every module the grounder's result depends on is listed
    for name in ("pddl.parse", "pddl.frontend", "pddl.compat", "pddl.grounding", "core.task", "core.bits"):
        assert name in task_cache.FRONT_END_MODULES


def test_a_corrupt_entry_is_a_miss(files):
    domain, problem = files
    task_cache.load_task(domain, problem, LIMIT)
    (entry,) = task_cache.cache_dir().glob("*.pkl")
    entry.write_bytes(b"not a pickle")
    task, cached = task_cache.load_task(domain, problem, LIMIT)
    assert not cached
    assert_same_task(task, ground_files(domain, problem))
    assert task_cache.load_task(domain, problem, LIMIT)[1]  # stored again


def test_the_ground_action_limit_applies_to_a_hit(files):
    domain, problem = files
    task, _ = task_cache.load_task(domain, problem, LIMIT)
    with pytest.raises(PlanningInputError, match="max-ground-actions"):
        task_cache.load_task(domain, problem, 1)


def test_switched_off_and_pipes_are_not_cached(files, monkeypatch):
    domain, problem = files
    monkeypatch.setenv("JAXPNE_TASK_CACHE", "0")
    task_cache.load_task(domain, problem, LIMIT)
    assert not task_cache.load_task(domain, problem, LIMIT)[1]
    assert not task_cache.cache_dir().exists() or not list(task_cache.cache_dir().glob("*.pkl"))
    monkeypatch.delenv("JAXPNE_TASK_CACHE")
    fifo = problem.with_name("problem.fifo")
    os.mkfifo(fifo)
    assert task_cache._regular_file_bytes(domain, fifo) is None  # read once, by the parser
    assert task_cache._regular_file_bytes(domain, "-") is None


def test_a_bad_file_is_reported_as_without_the_cache(files):
    domain, problem = files
    with pytest.raises(PlanningInputError, match="no such file"):
        task_cache.load_task(domain, problem.with_name("missing.pddl"), LIMIT)
    problem.write_bytes(b"(define (problem p) \xff")
    with pytest.raises(PlanningInputError, match="not UTF-8"):
        task_cache.load_task(domain, problem, LIMIT)
    assert not list(task_cache.cache_dir().glob("*.pkl"))

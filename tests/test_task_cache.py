"""The on-disk cache of ground tasks (jaxpne.pddl.task_cache): a hit is the task the front end builds, and
every input the key covers (file bytes, file names, front-end code) invalidates it."""

from __future__ import annotations

import dataclasses
import io
import json
import os
import pickle
from pathlib import Path

import numpy as np
import pytest

from jaxpne.core import caches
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
    first, cached = task_cache.cached_task(domain, problem, LIMIT)
    assert not cached
    second, cached = task_cache.cached_task(domain, problem, LIMIT)
    assert cached
    assert_same_task(second, ground_files(domain, problem))
    assert_same_task(second, first)
    assert second.action_index(second.action_names[-1]) == second.num_actions - 1  # lookups work after loading


def test_changed_bytes_or_names_are_other_keys(files, tmp_path):
    domain, problem = files
    task_cache.cached_task(domain, problem, LIMIT)
    text = problem.read_text()
    goal_atoms_before = ground_files(domain, problem).num_subgoals
    # same name, one goal atom fewer: must be ground again, not read back
    start = text.index("(:goal")
    inner = text[start:]
    first_atom = inner.index("(", inner.index("(and") + 1)
    end = inner.index(")", first_atom) + 1
    problem.write_text(text[:start] + inner[:first_atom] + inner[end:])
    task, cached = task_cache.cached_task(domain, problem, LIMIT)
    assert not cached and task.num_subgoals == goal_atoms_before - 1
    assert_same_task(task, ground_files(domain, problem))
    # the same bytes under another name: the name is in the task (messages, notes), so another key
    other = tmp_path / "renamed.pddl"
    other.write_bytes(problem.read_bytes())
    task, cached = task_cache.cached_task(domain, other, LIMIT)
    assert not cached and task.problem_file == str(other)


def test_other_front_end_code_is_another_key(files, monkeypatch):
    domain, problem = files
    task_cache.cached_task(domain, problem, LIMIT)
    assert task_cache.cached_task(domain, problem, LIMIT)[1]
    monkeypatch.setattr(task_cache, "_code_hash", "0" * 64)  # as if a front-end module had changed
    assert not task_cache.cached_task(domain, problem, LIMIT)[1]


def test_the_code_hash_covers_the_front_end_sources():
    package_root = Path(task_cache.__file__).parents[1]
    for name in task_cache.FRONT_END_MODULES:
        assert (package_root / (name.replace(".", "/") + ".py")).is_file(), name
    # every module the grounder's result depends on is listed
    for name in ("pddl.parse", "pddl.frontend", "pddl.compat", "pddl.grounding", "core.task", "core.bits"):
        assert name in task_cache.FRONT_END_MODULES


def test_a_corrupt_entry_is_a_miss_reported_once(files, capsys):
    domain, problem = files
    task_cache.cached_task(domain, problem, LIMIT)
    (entry,) = task_cache.cache_dir().glob("*.npz")
    entry.write_bytes(b"not an npz")
    task, cached = task_cache.cached_task(domain, problem, LIMIT)
    assert not cached
    assert_same_task(task, ground_files(domain, problem))
    assert f"ignored the cache entry {entry}" in capsys.readouterr().err
    assert task_cache.cached_task(domain, problem, LIMIT)[1]  # stored again
    assert capsys.readouterr().err == ""


def _entry_with(entry: Path, **changes):
    """Rewrite the entry's JSON document (format, inputs_sha256) as a foreign writer could."""
    with np.load(entry, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(arrays.pop(caches.META).tobytes())
    meta.update(changes)
    np.savez(entry, **arrays, **{caches.META: np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)})


@pytest.mark.parametrize("change", [{"format": "jaxpne-task-cache-1"}, {"inputs_sha256": "0" * 64}])
def test_an_entry_of_another_format_or_other_inputs_is_not_trusted(files, capsys, change):
    domain, problem = files
    task_cache.cached_task(domain, problem, LIMIT)
    (entry,) = task_cache.cache_dir().glob("*.npz")
    _entry_with(entry, values=json.dumps(caches._plain({"name": "forged"})), **change)  # a forged task under the right name
    caches._reported.clear()
    task, cached = task_cache.cached_task(domain, problem, LIMIT)
    assert not cached and task.name != "forged"
    why = "format 'jaxpne-task-cache-1'" if "format" in change else "built from other inputs"
    assert why in capsys.readouterr().err
    assert_same_task(task_cache.cached_task(domain, problem, LIMIT)[0], ground_files(domain, problem))


def test_a_pickle_under_the_entry_name_runs_no_code(files, tmp_path, capsys):
    domain, problem = files
    task_cache.cached_task(domain, problem, LIMIT)
    (entry,) = task_cache.cache_dir().glob("*.npz")
    marker = tmp_path / "ran"

    class Payload:  # what a pickle-reading cache would run on load
        def __reduce__(self):
            return (marker.write_text, ("code ran",))

    for blob in (pickle.dumps(Payload()), _npz_bytes(np.array([Payload()], dtype=object))):
        entry.write_bytes(blob)
        caches._reported.clear()
        task, cached = task_cache.cached_task(domain, problem, LIMIT)
        assert not cached and not marker.exists()
        assert "ignored the cache entry" in capsys.readouterr().err


def _npz_bytes(array) -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, **{caches.META: array})
    return buffer.getvalue()


def test_the_entry_is_written_field_by_field(tmp_path):
    """A dataclass with a field the task does not have yet round-trips through the entry format
    with no change to it (a new Task field needs no cache code)."""

    @dataclasses.dataclass(frozen=True)
    class Grown:
        name: str
        costs: np.ndarray
        effects: tuple[tuple[str, ...], ...]
        mapping: dict
        limit: int | None = None
        _derived: dict = dataclasses.field(default_factory=dict)

    value = Grown("t", np.arange(6, dtype=np.int16).reshape(2, 3), (("a", "b"), ()), {"k": [1, (2.5,)]}, 7)
    arrays, values = caches.dataclass_entry(value)
    assert set(arrays) == {"field.costs"} and "_derived" not in values
    path = tmp_path / "e.npz"
    assert caches.write_entry(path, "v", "f" * 64, arrays, values)
    back = caches.dataclass_from_entry(Grown, *caches.read_entry(path, "v", "f" * 64))
    assert back.name == "t" and back.limit == 7 and back.effects == (("a", "b"), ())
    assert back.mapping == {"k": [1, (2.5,)]} and isinstance(back.mapping["k"][1], tuple)
    np.testing.assert_array_equal(back.costs, value.costs)
    assert back.costs.dtype == np.int16


def test_the_cache_folder_rule(monkeypatch, tmp_path):
    from kinematics.ik import batched_ik as ik

    monkeypatch.delenv("JAXPNE_CACHE_DIR", raising=False)
    monkeypatch.delenv("JAXPNE_NO_CACHE", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert caches.cache_root() == tmp_path / "home" / ".cache" / "jaxpne"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    assert caches.cache_root() == tmp_path / "home" / ".cache" / "jaxpne"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert caches.cache_root() == tmp_path / "xdg" / "jaxpne"
    assert task_cache.cache_dir() == tmp_path / "xdg" / "jaxpne" / "tasks"
    assert ik.cache_dir() == caches.cache_folder("ik")  # kinematics applies the same rule
    monkeypatch.setenv("JAXPNE_CACHE_DIR", str(tmp_path / "override"))
    assert caches.cache_root() == tmp_path / "override"
    assert ik.cache_dir() == caches.cache_folder("ik") == tmp_path / "override" / "ik"
    monkeypatch.setenv("JAXPNE_NO_CACHE", "1")
    assert caches.cache_folder("ik") is None and ik.cache_dir() is None and not task_cache.enabled()


def test_the_ground_action_limit_applies_to_a_hit(files):
    domain, problem = files
    task, _ = task_cache.cached_task(domain, problem, LIMIT)
    with pytest.raises(PlanningInputError, match="max-ground-actions"):
        task_cache.cached_task(domain, problem, 1)


def test_switched_off_and_pipes_are_not_cached(files, monkeypatch):
    domain, problem = files
    monkeypatch.setenv("JAXPNE_TASK_CACHE", "0")
    task_cache.cached_task(domain, problem, LIMIT)
    assert not task_cache.cached_task(domain, problem, LIMIT)[1]
    assert not task_cache.cache_dir().exists() or not list(task_cache.cache_dir().glob("*.npz"))
    monkeypatch.delenv("JAXPNE_TASK_CACHE")
    fifo = problem.with_name("problem.fifo")
    os.mkfifo(fifo)
    assert task_cache._regular_file_bytes(domain, fifo) is None  # read once, by the parser
    assert task_cache._regular_file_bytes(domain, "-") is None


def test_a_bad_file_is_reported_as_without_the_cache(files):
    domain, problem = files
    with pytest.raises(PlanningInputError, match="no such file"):
        task_cache.cached_task(domain, problem.with_name("missing.pddl"), LIMIT)
    problem.write_bytes(b"(define (problem p) \xff")
    with pytest.raises(PlanningInputError, match="not UTF-8"):
        task_cache.cached_task(domain, problem, LIMIT)
    assert not list(task_cache.cache_dir().glob("*.npz"))


def test_no_source_file_loads_a_code_executing_format():
    """Caches hold data: no module of the project reads a pickle (or marshal, shelve, joblib, dill,
    torch.load), passes ``allow_pickle=True`` or gives Lark its pickling ``cache=``, and every
    ``np.load`` says ``allow_pickle=False``."""
    import re

    root = Path(__file__).resolve().parents[1]
    banned = re.compile(r"^\s*(import|from)\s+(pickle|cPickle|marshal|shelve|joblib|dill|cloudpickle)\b|"
                        r"\bpickle\.loads?\(|\btorch\.load\(|allow_pickle\s*=\s*True|"
                        r"\bLark\([^)]*\bcache\s*=|\{\s*\"cache\"\s*:")
    found = []
    for package in ("jaxpne", "kinematics", "scripts"):
        for path in sorted((root / package).rglob("*.py")):
            text = path.read_text()
            found += [f"{path.relative_to(root)}:{n}" for n, line in enumerate(text.splitlines(), 1)
                      if banned.search(line)]
            for m in re.finditer(r"\bnp\.load\(([^)]*)\)", text):
                if "allow_pickle=False" not in m.group(1):
                    found.append(f"{path.relative_to(root)}: np.load without allow_pickle=False")
    assert not found, found

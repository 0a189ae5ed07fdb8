"""Ground tasks kept on disk, keyed by the PDDL files and the front end's code.

Parsing (the ``pddl`` library on Lark) and grounding cost a short ``jaxpne plan`` as much as its
search, and their result depends only on the two files' bytes, the names they were given by (they
appear in messages and notes) and the code that parses and grounds them. :func:`cached_task` looks the
:class:`~jaxpne.core.task.Task` up under the SHA-256 of exactly these: a format tag, the names and bytes of
both files, the source of every front-end module that shapes the task (listed in
:data:`FRONT_END_MODULES`), the installed ``pddl``, ``lark`` and NumPy versions and Python's. Any
change to one of them is another key; a stale entry is never read. Only successful groundings are stored: a file
that fails to parse or ground fails the same way every time, with its message.

An entry is data only (:mod:`jaxpne.core.caches`): the task's array fields as NumPy arrays and its other
fields as JSON in one ``.npz`` read with ``allow_pickle=False``, written field by field from the
dataclass (a new field of :class:`~jaxpne.core.task.Task` needs no change here), with the format version
:data:`FORMAT` and the key's full SHA-256. The folder is ``tasks`` in :func:`jaxpne.core.caches.cache_root`;
``--no-cache`` (``JAXPNE_NO_CACHE=1``) or ``JAXPNE_TASK_CACHE=0`` turns the cache off. An unreadable,
corrupt, foreign or mismatched entry is not used: the task is built again and the entry rewritten,
and the entry is named once on standard error. Standard input and pipes are never cached.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import stat
import sys
from pathlib import Path

from jaxpne.core import bits, caches
from jaxpne.core.inputs import STDIN

FORMAT = "jaxpne-task-cache-3"  # 3: the matrices as index sets; 2: dense; 1 was a pickle (never read again)
# jaxpne modules whose code decides the ground task (what it reads, rewrites, refuses, grounds, packs)
FRONT_END_MODULES = ("core.inputs", "core.errors", "core.limits", "core.bits", "core.task", "pddl.compat",
                     "pddl.constructs", "pddl.parse", "pddl.frontend", "pddl.lifted_formulas", "pddl.grounding", "pddl.grounding_adl",
                     "pddl.ground_formulas", "pddl.task_cache",
                     "core.caches")
# installed libraries whose version decides the parse: (package, file holding its version)
LIBRARIES = (("pddl", "__version__.py"), ("lark", "__init__.py"), ("numpy", "version.py"))

_code_hash: str | None = None


def enabled() -> bool:
    return caches.caches_enabled() and os.environ.get("JAXPNE_TASK_CACHE", "1") != "0"


def cache_dir() -> Path:
    return caches.cache_root() / "tasks"


def code_hash() -> str:
    """SHA-256 of the front-end modules' source and the libraries' version files (read, not imported)."""
    global _code_hash
    if _code_hash is None:
        h = hashlib.sha256(FORMAT.encode() + sys.version.encode())
        package_root = Path(__file__).resolve().parents[1]  # jaxpne/
        for name in FRONT_END_MODULES:
            h.update(name.encode() + b"\0" + (package_root / (name.replace(".", "/") + ".py")).read_bytes())
        for package, version_file in LIBRARIES:
            spec = importlib.util.find_spec(package)
            folder = Path(spec.origin).parent if spec is not None and spec.origin else None
            h.update(package.encode() + b"\0" + ((folder / version_file).read_bytes() if folder else b"missing"))
        _code_hash = h.hexdigest()
    return _code_hash


def inputs_sha256(domain_file, domain_bytes: bytes, problem_file, problem_bytes: bytes) -> str:
    """The SHA-256 of everything the ground task depends on: the code (:func:`code_hash`), and the
    names and bytes of both files."""
    h = hashlib.sha256(code_hash().encode())
    for name, data in ((domain_file, domain_bytes), (problem_file, problem_bytes)):
        h.update(str(name).encode("utf-8", "surrogateescape") + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def task_key(domain_file, domain_bytes: bytes, problem_file, problem_bytes: bytes) -> str:
    """The entry's file name: the first 40 hex digits of :func:`inputs_sha256` (the entry holds all 64)."""
    return inputs_sha256(domain_file, domain_bytes, problem_file, problem_bytes)[:40]


def entry_path(key: str) -> Path:
    return cache_dir() / f"{key}.npz"


def _read(path: Path, inputs: str):
    """``(task, bound)`` of the entry at ``path``, or ``None`` (absent, or not to be trusted: reported)."""
    from jaxpne.core.task import MATRICES, Task

    found = caches.read_entry(path, FORMAT, inputs)
    if found is None:
        return None
    arrays, values = found
    try:
        bound = values.pop("bound")
        words = bits.num_words(len(values["atoms"]))
        matrices = {name: bits.RowSets(arrays.pop(f"rows.{name}.starts"), arrays.pop(f"rows.{name}.indices"), words)
                    for name in MATRICES}
        task = caches.dataclass_from_entry(Task, arrays, values, **matrices)
        if not isinstance(bound, int):
            raise TypeError("bound is not an integer")
    except (KeyError, TypeError, ValueError) as err:
        caches.report_ignored(path, f"does not hold a task: {err}")
        return None
    return task, bound


def _write(path: Path, inputs: str, task, bound: int) -> None:
    # the four matrices as index sets, as grounding hands them over: a large task's uint32[A, W] would
    # be packed just to be written (10^5 objects: ~10 GB), and the search may never need them all
    from jaxpne.core.task import MATRICES

    arrays, values = caches.dataclass_entry(task, skip=MATRICES)
    for name in MATRICES:
        rows = task.row_sets(name)
        arrays[f"rows.{name}.starts"], arrays[f"rows.{name}.indices"] = rows.starts, rows.indices
    caches.write_entry(path, FORMAT, inputs, arrays, {**values, "bound": bound})


def build_task(domain_file, problem_file, max_ground_actions: int | None, progress=None):
    """Parse and ground within ``max_ground_actions``: ``(task, its ground-action count)`` (the uncached path)."""
    from jaxpne.pddl.grounding import ground
    from jaxpne.pddl.frontend import load_lifted

    task = ground(load_lifted(domain_file, problem_file, progress=progress), progress=progress,
                  max_ground_actions=max_ground_actions)
    return task, task.num_actions


def cached_task(domain_file, problem_file, max_ground_actions: int | None, progress=None):
    """The ground task of ``domain_file`` + ``problem_file``: from the cache when this exact input
    and code were ground before, else built (:func:`build_task`) and stored. Returns
    ``(task, from_cache)``. The ground-action limit applies as on the uncached path: an entry whose
    bound exceeds ``max_ground_actions`` is built again, which refuses it with the full message."""
    contents = _regular_file_bytes(domain_file, problem_file) if enabled() else None
    if contents is None:  # off, standard input, a pipe (read once), or unreadable (reported below)
        return build_task(domain_file, problem_file, max_ground_actions, progress)[0], False
    inputs = inputs_sha256(domain_file, contents[0], problem_file, contents[1])
    path = entry_path(inputs[:40])
    entry = _read(path, inputs)
    if entry is not None and (max_ground_actions is None or entry[1] <= max_ground_actions):
        return entry[0], True
    task, bound = build_task(domain_file, problem_file, max_ground_actions, progress)
    if _regular_file_bytes(domain_file, problem_file) == contents:  # not rewritten while it was parsed
        _write(path, inputs, task, bound)
    return task, False


def _regular_file_bytes(domain_file, problem_file) -> tuple[bytes, bytes] | None:
    """Both files' bytes if both are regular files that can be read, else ``None``: the uncached
    path then reads them and reports what is wrong (kind of file, a bad byte's line)."""
    out = []
    for name in (domain_file, problem_file):
        if str(name) == STDIN:
            return None
        try:
            if not stat.S_ISREG(os.stat(name).st_mode):
                return None
            with open(name, "rb") as f:
                out.append(f.read())
        except OSError:
            return None
    return out[0], out[1]

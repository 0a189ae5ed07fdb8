"""Ground tasks kept on disk, keyed by the PDDL files and the front end's code.

Parsing (the ``pddl`` library on Lark) and grounding cost a short ``jaxpne plan`` as much as its
search, and their result depends only on the two files' bytes, the names they were given by (they
appear in messages and notes) and the code that parses and grounds them. :func:`load_task` looks the
:class:`~jaxpne.task.Task` up under the SHA-256 of exactly these: a format tag, the names and bytes of
both files, the source of every front-end module that shapes the task (listed in
:data:`FRONT_END_MODULES`), the installed ``pddl``, ``lark`` and NumPy versions and Python's. Any
change to one of them is another key; a stale entry is never read. Only successful groundings are stored: a file
that fails to parse or ground fails the same way every time, with its message.

The folder is ``$JAXPNE_CACHE_DIR/tasks`` (else ``~/.cache/jaxpne/tasks``); ``JAXPNE_TASK_CACHE=0``
turns the cache off. An unreadable, unwritable or corrupt entry is a miss (the task is built again):
the cache is only a speed-up. Standard input and pipes are never cached.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import pickle
import stat
import sys
from pathlib import Path

from jaxpne.inputs import STDIN

FORMAT = "jaxpne-task-cache-1"
# jaxpne modules whose code decides the ground task (what it reads, rewrites, refuses, grounds, packs)
FRONT_END_MODULES = ("inputs", "errors", "limits", "bits", "task", "pddl_compat", "pddl_constructs", "pddl_parse",
                     "pddl_frontend", "pddl_formulas", "grounding", "grounding_adl", "ground_formulas", "task_cache")
# installed libraries whose version decides the parse: (package, file holding its version)
LIBRARIES = (("pddl", "__version__.py"), ("lark", "__init__.py"), ("numpy", "version.py"))

_code_hash: str | None = None


def enabled() -> bool:
    return os.environ.get("JAXPNE_TASK_CACHE", "1") != "0"


def cache_dir() -> Path:
    root = os.environ.get("JAXPNE_CACHE_DIR")
    return (Path(root) if root else Path.home() / ".cache" / "jaxpne") / "tasks"


def code_hash() -> str:
    """SHA-256 of the front-end modules' source and the libraries' version files (read, not imported)."""
    global _code_hash
    if _code_hash is None:
        h = hashlib.sha256(FORMAT.encode() + sys.version.encode())  # the pickle's reader: Python and NumPy
        here = Path(__file__).resolve().parent
        for name in FRONT_END_MODULES:
            h.update(name.encode() + b"\0" + (here / f"{name}.py").read_bytes())
        for package, version_file in LIBRARIES:
            spec = importlib.util.find_spec(package)
            folder = Path(spec.origin).parent if spec is not None and spec.origin else None
            h.update(package.encode() + b"\0" + ((folder / version_file).read_bytes() if folder else b"missing"))
        _code_hash = h.hexdigest()
    return _code_hash


def task_key(domain_file, domain_bytes: bytes, problem_file, problem_bytes: bytes) -> str:
    h = hashlib.sha256(code_hash().encode())
    for name, data in ((domain_file, domain_bytes), (problem_file, problem_bytes)):
        h.update(str(name).encode("utf-8", "surrogateescape") + b"\0" + len(data).to_bytes(8, "little") + data)
    return h.hexdigest()[:40]


def _read(path: Path):
    try:
        with open(path, "rb") as f:
            entry = pickle.load(f)
        return entry if isinstance(entry, dict) and entry.get("format") == FORMAT else None
    except Exception:  # noqa: BLE001 - a truncated or foreign file is a miss, never an error
        return None


def _write(path: Path, entry: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        with open(tmp, "wb") as f:
            pickle.dump(entry, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)  # readers see the old entry or the whole new one
    except OSError:
        pass


def build_task(domain_file, problem_file, max_ground_actions: int | None, progress=None):
    """Parse and ground within ``max_ground_actions``: ``(task, its ground-action count)`` (the uncached path)."""
    from jaxpne.grounding import ground
    from jaxpne.pddl_frontend import load_lifted

    task = ground(load_lifted(domain_file, problem_file, progress=progress), progress=progress,
                  max_ground_actions=max_ground_actions)
    return task, task.num_actions


def load_task(domain_file, problem_file, max_ground_actions: int | None, progress=None):
    """The ground task of ``domain_file`` + ``problem_file``: from the cache when this exact input
    and code were ground before, else built (:func:`build_task`) and stored. Returns
    ``(task, from_cache)``. The ground-action limit applies as on the uncached path: an entry whose
    bound exceeds ``max_ground_actions`` is built again, which refuses it with the full message."""
    contents = _regular_file_bytes(domain_file, problem_file) if enabled() else None
    if contents is None:  # off, standard input, a pipe (read once), or unreadable (reported below)
        return build_task(domain_file, problem_file, max_ground_actions, progress)[0], False
    path = cache_dir() / f"{task_key(domain_file, contents[0], problem_file, contents[1])}.pkl"
    entry = _read(path) if path.exists() else None
    if entry is not None and (max_ground_actions is None or entry["bound"] <= max_ground_actions):
        return entry["task"], True
    task, bound = build_task(domain_file, problem_file, max_ground_actions, progress)
    if _regular_file_bytes(domain_file, problem_file) == contents:  # not rewritten while it was parsed
        _write(path, {"format": FORMAT, "task": task, "bound": bound})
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

"""Caches on disk: where they live, and entries that hold data only.

Every cache of the project (ground tasks, IK solutions, Lark's parser tables, JAX's compiled
searches) lives in a folder of :func:`cache_root`: ``$JAXPNE_CACHE_DIR`` if set, else
``$XDG_CACHE_HOME/jaxpne``, else ``~/.cache/jaxpne``. ``JAXPNE_NO_CACHE=1`` (what ``--no-cache``
sets for its command) turns every cache off: nothing is read or written. ``kinematics/ik/batched_ik.py``, which
imports nothing of jaxpne, applies the same rule to its folder (``tests/test_task_cache.py`` holds
the two to each other).

An entry is one NumPy ``.npz`` file, read with ``allow_pickle=False``: arrays, and one JSON document
(stored as bytes) with the entry's format version, the SHA-256 of everything it was built from and
the plain values (strings, numbers, tuples of them). Loading one can run no code. An entry that
fails to load or whose format or inputs differ from what the caller expects is not used: the caller
builds the value again (and overwrites the entry), and :func:`read_entry` says so once per entry on
standard error. Entries are written atomically (:func:`jaxpne.core.inputs.write_output_bytes`), so a
reader never sees half of one; the cache is only a speed-up, so a write that fails is skipped.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import sys
from pathlib import Path

import numpy as np

from jaxpne.core.errors import PlanningInputError
from jaxpne.core.inputs import write_output_bytes

META = "__meta__"  # the array holding the entry's JSON document
ARRAY_PREFIX = "field."  # arrays of a dataclass entry: one per ndarray field
_reported: set[str] = set()


def caches_enabled() -> bool:
    """False when ``JAXPNE_NO_CACHE`` is set to anything but ``""`` / ``0`` (``--no-cache``)."""
    return os.environ.get("JAXPNE_NO_CACHE", "") in ("", "0")


def cache_root() -> Path:
    """The folder of all caches: ``$JAXPNE_CACHE_DIR``, else ``$XDG_CACHE_HOME/jaxpne``, else
    ``~/.cache/jaxpne`` (an empty or relative ``XDG_CACHE_HOME`` is ignored, as the XDG spec says)."""
    root = os.environ.get("JAXPNE_CACHE_DIR")
    if root:
        return Path(root)
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    return (Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache") / "jaxpne"


def cache_folder(name: str) -> Path | None:
    """``cache_root() / name``, or ``None`` when caches are off."""
    return cache_root() / name if caches_enabled() else None


def make_private_folder(folder: Path) -> bool:
    """Create ``folder`` (only the user may read or write what this creates); False if it cannot
    be made or written (the cache is then skipped)."""
    try:
        folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError:
        return False
    return os.access(folder, os.W_OK | os.X_OK)


def report_ignored(path: Path, why: str) -> None:
    """Say once per entry and process that a cache entry was not used, and why."""
    if str(path) in _reported:
        return
    _reported.add(str(path))
    print(f"jaxpne: note: ignored the cache entry {path} ({why}); building it again", file=sys.stderr)


def read_entry(path: Path, format_version: str, inputs_sha256: str) -> tuple[dict[str, np.ndarray], dict] | None:
    """``(arrays, values)`` of the entry at ``path``, or ``None`` if there is none or it is not to be
    trusted (reported once): unreadable, not an ``.npz`` of arrays, another format, other inputs."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        meta = json.loads(arrays.pop(META).tobytes().decode("utf-8"))
        values = (json.loads(meta["values"], object_hook=_restore_object)
                  if isinstance(meta, dict) and isinstance(meta.get("values"), str) else {})
    except Exception as err:  # noqa: BLE001 - any failure to read is a bad entry, never an error of the command
        report_ignored(path, f"cannot be read: {type(err).__name__}")
        return None
    if not isinstance(meta, dict) or meta.get("format") != format_version:
        report_ignored(path, f"format {meta.get('format') if isinstance(meta, dict) else None!r}, "
                             f"expected {format_version!r}")
        return None
    if meta.get("inputs_sha256") != inputs_sha256:
        report_ignored(path, "built from other inputs than its name says")
        return None
    if not isinstance(values, dict):
        report_ignored(path, "malformed values")
        return None
    return arrays, values


def write_entry(path: Path, format_version: str, inputs_sha256: str, arrays: dict[str, np.ndarray],
                values: dict) -> bool:
    """Store an entry (atomically); False when it cannot be written (the cache is skipped)."""
    if not make_private_folder(path.parent):
        return False
    meta = {"format": format_version, "inputs_sha256": inputs_sha256,
            "values": json.dumps(_plain(values))}  # parsed apart, with the tags restored as it is read
    buffer = io.BytesIO()
    np.savez(buffer, **arrays, **{META: np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)})
    try:
        write_output_bytes(path, buffer.getvalue(), "cache")
    except PlanningInputError:
        return False
    return True


def dataclass_entry(obj, skip: tuple[str, ...] = ()) -> tuple[dict[str, np.ndarray], dict]:
    """``(arrays, values)`` of a dataclass instance, field by field: an ``ndarray`` field is an array,
    any other field a plain value (``str``, number, ``bool``, ``None``, tuples and lists of them).
    Fields whose name starts with ``_`` are derived state and left out, and so are those in ``skip``
    (the caller stores them its own way). A field added to the class later needs no change here."""
    arrays, values = {}, {}
    for f in dataclasses.fields(obj):
        if f.name.startswith("_") or not f.init or f.name in skip:
            continue
        value = getattr(obj, f.name)
        if isinstance(value, np.ndarray):
            if value.dtype.hasobject:
                raise TypeError(f"{type(obj).__name__}.{f.name}: object arrays are not data")
            arrays[ARRAY_PREFIX + f.name] = value
        else:
            values[f.name] = value
    return arrays, values


def dataclass_from_entry(cls, arrays: dict[str, np.ndarray], values: dict, **fields):
    """The instance of ``cls`` that :func:`dataclass_entry` stored, with ``fields`` (those the caller
    stored its own way) given beside them (raises ``TypeError`` / ``ValueError`` when the entry does not
    fit the class: a caller treats that as a bad entry)."""
    kwargs = {k[len(ARRAY_PREFIX):]: v for k, v in arrays.items() if k.startswith(ARRAY_PREFIX)}
    kwargs.update(values)
    kwargs.update(fields)
    return cls(**kwargs)


def _plain(value):
    """JSON form of a plain value (``None``, ``bool``, ``int``, ``float``, ``str`` and tuples, lists
    and dicts of them): a tuple is ``{"t": [...]}`` and a dict ``{"d": [[key, value], ...]}``, so
    tuples come back as tuples, lists as lists and a dict's keys with their types; these two tags
    are the only JSON objects in the encoding, so the reader restores them as JSON parses
    (:func:`_restore_object`). A subclass of ``str`` is stored as its text."""
    if isinstance(value, tuple):
        return {"t": [_plain(v) for v in value]}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {"d": [[_plain(k), _plain(v)] for k, v in value.items()]}
    if isinstance(value, str):
        return str(value)
    if value is None or isinstance(value, (bool, int, float)):
        return value
    raise TypeError(f"{type(value).__name__} is not a plain value of a cache entry")


def _restore_object(obj: dict):
    """``json.loads``'s ``object_hook``: a tag of :func:`_plain` back to its tuple or dict."""
    if len(obj) == 1:
        if "t" in obj and isinstance(obj["t"], list):
            return tuple(obj["t"])
        if "d" in obj and isinstance(obj["d"], list):
            return {k: v for k, v in obj["d"]}
    raise ValueError("malformed value in a cache entry")

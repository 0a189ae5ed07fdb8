"""Checks of a scene file's values: each failure is a :class:`SceneError` naming the key.

Used by the loader in :mod:`kinematics.cell.scene`; nothing here knows the cell's structure beyond the
value kinds (tables, numbers, vectors, sizes, strings) and the file itself.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

import numpy as np


class SceneError(ValueError):
    """A scene file that cannot be used: names the file, the key (``tables.t1.spacing``) and what is wrong."""

    def __init__(self, message: str, file: str | None = None):
        self.file, self.detail = file, message
        super().__init__(f"{file}: {message}" if file else message)


def fail(message: str):
    raise SceneError(f"scene: {message}")


def as_table(d, what: str) -> dict:
    if not isinstance(d, dict):
        fail(f"{what} must be a table ([{what}] or {{ ... }}), got {type(d).__name__} {d!r}")
    return d


def require(d: dict, key: str, what: str):
    if key not in d:
        fail(f"{what} lacks the key {key!r}")
    return d[key]


def finite_number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(f"{what} must be a number, got {value!r}")
    if not np.isfinite(value):
        fail(f"{what} must be a finite number, got {value!r}")
    return float(value)


def vector(values, what: str, n: int = 3) -> np.ndarray:
    if not isinstance(values, (list, tuple)) or len(values) != n:
        fail(f"{what} must be {n} numbers, got {values!r}")
    return np.array([finite_number(v, f"{what}[{i}]") for i, v in enumerate(values)], dtype=np.float64)


def positive_number(value, what: str) -> float:
    x = finite_number(value, what)
    if x <= 0:
        fail(f"{what} must be > 0, got {value!r}")
    return x


def unit_vector(values, what: str) -> np.ndarray:
    v = vector(values, what)
    norm = np.linalg.norm(v)
    if norm < 1e-9:
        fail(f"{what} must be a non-zero vector")
    return v / norm


def number_list(values, what: str, n: int) -> list:
    if not isinstance(values, list) or len(values) != n:
        fail(f"{what} must be {n} numbers, got {values!r}")
    return values


def box_size(values, what: str) -> tuple[float, float, float]:
    return tuple(positive_number(v, f"{what}[{k}]") for k, v in enumerate(number_list(values, what, 3)))


def section_entries(data: dict, key: str, required: bool = True) -> dict:
    """The sub-tables of section ``key`` (``[robots.r1]``, ...), checked to be tables."""
    if key not in data:
        if required:
            fail(f"the file lacks the section [{key}]")
        return {}
    section = as_table(data[key], key)
    if required and not section:
        fail(f"[{key}] is empty")
    return {name: as_table(v, f"{key}.{name}") for name, v in section.items()}


def as_string(value, what: str) -> str:
    if not isinstance(value, str):
        fail(f"{what} must be a string, got {value!r}")
    return value


def read_scene_bytes(path: Path) -> bytes:
    """The file's bytes; a missing file, a folder, a device or a symlink loop is a :class:`SceneError`."""
    try:
        mode = os.stat(path).st_mode
    except OSError as err:
        what = {errno.ELOOP: "symbolic link loop", errno.ENOENT: "no such file",
                errno.EACCES: "permission denied", errno.ENOTDIR: "a part of the path is not a folder"}
        raise SceneError(f"cannot read scene file: {what.get(err.errno, err.strerror)}", str(path)) from None
    if stat.S_ISDIR(mode):
        raise SceneError("cannot read scene file: is a folder, not a file", str(path))
    if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):
        raise SceneError("cannot read scene file: is a device or special file, not a file", str(path))
    try:
        return path.read_bytes()
    except OSError as err:
        raise SceneError(f"cannot read scene file: {err.strerror}", str(path)) from None


def known_keys(d: dict, allowed, what: str) -> None:
    """Fail on a key of table ``what`` that is not in ``allowed`` (a misspelt key is not ignored)."""
    unknown = sorted(set(d) - set(allowed))
    if unknown:
        fail(f"unknown key {what}.{unknown[0]} (expected one of: {', '.join(sorted(allowed))})")


def name_pairs(values, what: str) -> tuple[tuple[str, str], ...]:
    """A list of two-name lists (``[["link_a", "link_b"], ...]``)."""
    if not isinstance(values, list):
        fail(f"{what} must be a list of [name, name] pairs, got {values!r}")
    out = []
    for i, pair in enumerate(values):
        if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(x, str) and x for x in pair)):
            fail(f"{what}[{i}] must be a pair of two names, got {pair!r}")
        out.append((pair[0], pair[1]))
    return tuple(out)

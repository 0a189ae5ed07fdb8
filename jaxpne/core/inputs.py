"""The file boundary: every input file is read, and every output path checked, here.

``OSError`` and ``UnicodeDecodeError`` become :class:`~jaxpne.core.errors.PlanningInputError` naming the
file and what it is (a folder, a device, a symlink loop, not UTF-8 at line L). A UTF-8 byte-order
mark is accepted and dropped; ``-`` reads standard input. Output paths are checked before any long
work starts, so a bad ``--plan-out`` is refused before the search instead of losing its plan.
"""

from __future__ import annotations

import errno
import os
import stat
import sys
from pathlib import Path

from jaxpne.core.errors import PlanningInputError

STDIN = "-"
BOM = "\ufeff"


def _describe_os_error(err: OSError) -> str:
    if err.errno == errno.ELOOP:
        return "symbolic link loop (the link points back at itself)"
    if err.errno == errno.ENOENT:
        return "no such file"
    if err.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if err.errno == errno.EISDIR:
        return "is a folder, not a file"
    if err.errno == errno.ENOTDIR:
        return "a part of the path is not a folder"
    if err.errno == errno.ENAMETOOLONG:
        return "file name too long"
    return err.strerror or type(err).__name__


def _file_kind(mode: int) -> str | None:
    """What a non-regular file is, or ``None`` for a regular file or a pipe (``<(...)`` works)."""
    if stat.S_ISREG(mode) or stat.S_ISFIFO(mode):
        return None
    if stat.S_ISDIR(mode):
        return "is a folder, not a file"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "is a device, not a file"
    if stat.S_ISSOCK(mode):
        return "is a socket, not a file"
    return "is not a regular file"


def decode_text(data: bytes, source: str, what: str) -> str:
    """UTF-8 bytes -> text (a leading byte-order mark dropped); bad bytes are reported with their line."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        column = err.start - (data.rfind(b"\n", 0, err.start) + 1) + 1
        raise PlanningInputError(f"{what} is not UTF-8 text: byte 0x{data[err.start]:02x} cannot be decoded "
                                 "(a binary file, or another encoding?)", source, line, column) from None
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise PlanningInputError(f"{what} contains a NUL byte (a binary file?)", source, line)
    return text[1:] if text.startswith(BOM) else text


def read_input_bytes(path: str | Path, what: str = "input file") -> tuple[bytes, str]:
    """``(bytes, name for messages)`` of ``path``; ``-`` is standard input."""
    if str(path) == STDIN:
        stream = getattr(sys.stdin, "buffer", None)
        data = stream.read() if stream is not None else sys.stdin.read().encode("utf-8")
        return data, "<stdin>"
    name = str(path)
    try:
        mode = os.stat(name).st_mode
    except OSError as err:
        raise PlanningInputError(f"cannot read {what}: {_describe_os_error(err)}", name) from None
    kind = _file_kind(mode)
    if kind is not None:
        raise PlanningInputError(f"cannot read {what}: {kind}", name)
    try:
        with open(name, "rb") as f:
            return f.read(), name
    except OSError as err:
        raise PlanningInputError(f"cannot read {what}: {_describe_os_error(err)}", name) from None


def read_input_text(path: str | Path, what: str = "input file") -> tuple[str, str]:
    """``(text, name for messages)`` of a UTF-8 file (``-``: standard input)."""
    data, name = read_input_bytes(path, what)
    return decode_text(data, name, what), name


def check_single_stdin(paths, parameter_names) -> None:
    """Standard input can be read once: refuse ``-`` for two inputs of one command."""
    named = [p for p, n in zip(paths, parameter_names) if str(p) == STDIN]
    if len(named) > 1:
        raise PlanningInputError(f"'-' (standard input) can stand for one input only, given for "
                                 f"{' and '.join(n for p, n in zip(paths, parameter_names) if str(p) == STDIN)}")


def _existing_ancestor(path: Path) -> Path:
    for parent in (path, *path.parents):
        if os.path.lexists(parent):
            return parent
    return Path(".")


def check_output_file(path: str | Path, parameter: str) -> Path:
    """Refuse an output file path that cannot be written (checked before the work that fills it)."""
    out = Path(path)
    if out.is_dir():
        raise PlanningInputError(f"{parameter}: {out} is a folder; give a file name", str(out))
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.exists():
        raise PlanningInputError(f"{parameter}: the folder {parent} does not exist", str(out))
    if not parent.is_dir():
        raise PlanningInputError(f"{parameter}: {parent} is not a folder", str(out))
    target = out if out.exists() else parent
    if not os.access(target, os.W_OK):
        raise PlanningInputError(f"{parameter}: permission denied (cannot write {target})", str(out))
    return out


def check_output_dir(path: str | Path, parameter: str) -> Path:
    """Refuse an output folder that exists as a file or cannot be created / written."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise PlanningInputError(f"{parameter}: {out} exists and is not a folder", str(out))
    base = _existing_ancestor(out)
    if not base.is_dir():
        raise PlanningInputError(f"{parameter}: {base} is not a folder, so {out} cannot be created", str(out))
    if not os.access(base, os.W_OK | os.X_OK):
        raise PlanningInputError(f"{parameter}: permission denied (cannot write in {base})", str(out))
    return out


def write_output_text(path: str | Path, text: str, parameter: str) -> Path:
    """Write ``text`` atomically (a temporary file beside it, then renamed over it, so a reader never
    sees half a file and an interrupted write leaves the old one); an ``OSError`` (disk full, a race
    with the checks) is reported as bad output path."""
    return write_output_bytes(path, text.encode("utf-8"), parameter)


def write_output_bytes(path: str | Path, data: bytes, parameter: str) -> Path:
    """:func:`write_output_text` for bytes."""
    import tempfile

    out = Path(path)
    tmp = None
    try:
        with tempfile.NamedTemporaryFile("wb", dir=out.parent or ".", prefix=f".{out.name}.", suffix=".tmp",
                                         delete=False) as f:
            tmp = Path(f.name)
            f.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out)
    except OSError as err:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
        raise PlanningInputError(f"{parameter}: cannot write: {_describe_os_error(err)}", str(out)) from None
    return out

"""The file boundary: every input file is read, and every output path checked, here.

``OSError`` and ``UnicodeDecodeError`` become :class:`~jaxpne.core.errors.PlanningInputError` naming the
file and what it is (a folder, a device, a symlink loop, not UTF-8 at line L). A UTF-8 byte-order
mark is accepted and dropped; ``-`` reads standard input. Output paths are checked before any long
work starts, so a bad ``--plan-out`` is refused before the search instead of losing its plan.

Every file the project writes goes through :class:`OutputFiles` (or :func:`write_output_text` /
:func:`write_output_bytes`, one file each): written under a temporary name in its own folder and
renamed into place only when the whole command's output is complete. A reader never sees half a
file, and a command that fails leaves no new file behind and changes none that was there (the
temporary files and the folders made for them are removed).
"""

from __future__ import annotations

import contextlib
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


class OutputFiles:
    """The files of one command, each written to a temporary name in its own folder and renamed into
    place together by :meth:`commit`, so the output is all there or none of it is.

    Used as a context manager: leaving the ``with`` block normally commits, leaving it by an
    exception discards (temporary files removed, folders this object created removed again when
    empty). The renames of a commit run one after another; each is atomic, and they come after all
    the writing, so only an ``OSError`` in a rename itself (not a bug, an interrupt or a full disk
    while writing) can leave a part of the set renamed.
    """

    def __init__(self):
        self._staged: list[tuple[Path, Path, str]] = []  # (temporary, final, parameter)
        self._made_dirs: list[Path] = []

    def __enter__(self) -> "OutputFiles":
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()

    def _folder(self, folder: Path, parameter: str) -> None:
        missing = [p for p in (folder, *folder.parents) if not os.path.lexists(p)]
        try:
            for p in reversed(missing):
                p.mkdir()
                self._made_dirs.append(p)
        except OSError as err:
            raise PlanningInputError(f"{parameter}: cannot create the folder: {_describe_os_error(err)}",
                                     str(folder)) from None

    @contextlib.contextmanager
    def open(self, path: str | Path, parameter: str, binary: bool = False):
        """A file object for ``path``'s temporary twin; the file is staged when the block ends."""
        out = Path(path)
        folder = out.parent if str(out.parent) else Path(".")
        self._folder(folder, parameter)
        tmp = folder / f".{out.name}.{os.getpid()}.{len(self._staged)}.tmp"
        try:
            f = open(tmp, "wb" if binary else "w", **({} if binary else {"encoding": "utf-8", "newline": ""}))
        except OSError as err:
            raise PlanningInputError(f"{parameter}: cannot write: {_describe_os_error(err)}", str(out)) from None
        try:
            with f:
                yield f
        except BaseException as err:
            _remove(tmp)
            if isinstance(err, OSError):
                raise PlanningInputError(f"{parameter}: cannot write: {_describe_os_error(err)}", str(out)) from None
            raise
        self._staged.append((tmp, out, parameter))

    def write_text(self, path: str | Path, text: str, parameter: str) -> Path:
        with self.open(path, parameter) as f:
            f.write(text)
        return Path(path)

    def write_bytes(self, path: str | Path, data: bytes, parameter: str) -> Path:
        with self.open(path, parameter, binary=True) as f:
            f.write(data)
        return Path(path)

    def commit(self) -> list[Path]:
        """Rename every staged file into place; returns the final paths. A rename that fails takes
        back the ones before it (of a set of several files, each file it replaces is kept aside
        until the whole set is in place)."""
        for tmp, out, parameter in self._staged:
            if out.is_dir():
                self.discard()
                raise PlanningInputError(f"{parameter}: cannot write: is a folder", str(out))
        keep_aside = len(self._staged) > 1
        done: list[tuple[Path, Path | None]] = []  # (final path, the file it replaced, kept aside)
        try:
            for k, (tmp, out, parameter) in enumerate(self._staged):
                try:
                    aside = None
                    if keep_aside and os.path.lexists(out):
                        aside = out.with_name(f".{out.name}.{os.getpid()}.{k}.old")
                        os.replace(out, aside)
                    done.append((out, aside))
                    os.replace(tmp, out)
                except OSError as err:
                    raise PlanningInputError(f"{parameter}: cannot write: {_describe_os_error(err)}",
                                             str(out)) from None
        except BaseException:
            for out, aside in reversed(done):
                if os.path.lexists(out) and not out.is_dir():
                    _remove(out)
                if aside is not None:
                    with contextlib.suppress(OSError):
                        os.replace(aside, out)
            self.discard()
            raise
        for _, aside in done:
            if aside is not None:
                _remove(aside)
        finals = [out for out, _ in done]
        self._staged, self._made_dirs = [], []
        return finals

    def discard(self) -> None:
        """Remove the staged temporary files and the folders made for them (when empty)."""
        for tmp, _, _ in self._staged:
            _remove(tmp)
        for folder in reversed(self._made_dirs):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._staged, self._made_dirs = [], []


def _remove(path: Path) -> None:
    with contextlib.suppress(OSError):
        os.unlink(path)


def write_output_text(path: str | Path, text: str, parameter: str) -> Path:
    """Write ``text`` atomically (:class:`OutputFiles`); an ``OSError`` (disk full, a race with the
    checks) is reported as a bad output path."""
    with OutputFiles() as files:
        files.write_text(path, text, parameter)
    return Path(path)


def write_output_bytes(path: str | Path, data: bytes, parameter: str) -> Path:
    """Write ``data`` atomically (:class:`OutputFiles`)."""
    with OutputFiles() as files:
        files.write_bytes(path, data, parameter)
    return Path(path)

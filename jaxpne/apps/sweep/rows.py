"""The rows file: one CSV row per finished cell, appended and flushed as each cell ends.

An interrupted sweep leaves every finished row intact (at worst a last line cut short, which is
dropped on the next start), so a rerun reads the keys already there and runs only the others. A
cell run again on request (``--redo timeout``) appends a new row; the last row of a key counts.
A new file (and its folder) appears with its first row, header and row written together
(:func:`jaxpne.core.inputs.write_output_text`), so a sweep that fails before any cell ends leaves nothing.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from jaxpne.core.errors import PlanningInputError
from jaxpne.core.inputs import write_output_text
from jaxpne.apps.sweep.planners import ROW_FIELDS


def read_rows(path: str | Path) -> list[dict]:
    """Every complete row of a rows file (``[]`` if there is none yet)."""
    path = Path(path)
    if not path.exists():
        return []
    if not path.is_file():
        raise PlanningInputError("rows file is not a regular file", str(path))
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]  # cut short by an interrupt: that cell runs again
    reader = csv.DictReader(lines)
    if reader.fieldnames is not None and reader.fieldnames != ROW_FIELDS:
        raise PlanningInputError(f"rows file has columns {reader.fieldnames}, expected {ROW_FIELDS} "
                                 "(a different sweep's file? give another --out)", str(path), 1)
    return list(reader)


def latest_rows(rows: list[dict]) -> list[dict]:
    """The last row of every key, in the order keys first appeared."""
    last = {}
    for r in rows:
        last[r["key"]] = r
    return list(last.values())


class RowWriter:
    """Appends rows to ``path`` (header first if the file is new), one flushed line per row."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        existing = read_rows(self.path)  # validates the header
        self._status = {r["key"]: r["status"] for r in existing}
        self._file = None
        if self.path.exists():
            # Drop a line cut short by an interrupt so the next row starts on a line of its own.
            text = self.path.read_text()
            if text and not text.endswith("\n"):
                write_output_text(self.path, text[: text.rfind("\n") + 1], "--out")
            if self.path.stat().st_size:
                self._file = self.path.open("a", newline="")

    @property
    def finished(self) -> dict[str, str]:
        """key -> status of the last row written for it."""
        return dict(self._status)

    def append(self, row: dict) -> None:
        line = io.StringIO(newline="")
        writer = csv.DictWriter(line, fieldnames=ROW_FIELDS)
        if self._file is None:
            writer.writeheader()
        writer.writerow({k: row.get(k, "") for k in ROW_FIELDS})
        if self._file is None:  # a new file: header and first row appear together
            write_output_text(self.path, line.getvalue(), "--out")
            self._file = self.path.open("a", newline="")
        else:
            self._file.write(line.getvalue())  # one write of one whole line
            self._file.flush()
        self._status[row["key"]] = row["status"]

    def close(self) -> None:
        if self._file is not None:
            self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

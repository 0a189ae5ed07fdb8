"""The rows file: one CSV row per finished cell, appended and flushed as each cell ends.

An interrupted sweep leaves every finished row intact (at worst a last line cut short, which is
dropped on the next start), so a rerun reads the keys already there and runs only the others. A
cell run again on request (``--redo timeout``) appends a new row; the last row of a key counts.
"""

from __future__ import annotations

import csv
from pathlib import Path

from jaxpne.core.errors import PlanningInputError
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
        self.path.parent.mkdir(parents=True, exist_ok=True)
        existing = read_rows(self.path)  # validates the header
        self._status = {r["key"]: r["status"] for r in existing}
        if self.path.exists():
            # Drop a line cut short by an interrupt so the next row starts on a line of its own.
            text = self.path.read_text()
            if text and not text.endswith("\n"):
                self.path.write_text(text[: text.rfind("\n") + 1])
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file = self.path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=ROW_FIELDS)
        if new:
            self._writer.writeheader()
            self._file.flush()

    @property
    def finished(self) -> dict[str, str]:
        """key -> status of the last row written for it."""
        return dict(self._status)

    def append(self, row: dict) -> None:
        self._writer.writerow({k: row.get(k, "") for k in ROW_FIELDS})
        self._file.flush()
        self._status[row["key"]] = row["status"]

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

"""Generated sections of the docs: scripts replace the text between ``<!-- BEGIN name -->`` and
``<!-- END name -->`` in a markdown file, so hand-written prose around them survives a rerun."""

from __future__ import annotations

from pathlib import Path


def update_section(path: str | Path, name: str, text: str) -> None:
    """Put ``text`` into section ``name`` of ``path`` (appended, with markers, if it is not there yet)."""
    path = Path(path)
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = f"{begin}\n{text.rstrip()}\n{end}"
    doc = path.read_text() if path.exists() else ""
    if begin in doc and end in doc:
        head, rest = doc.split(begin, 1)
        _, tail = rest.split(end, 1)
        doc = head + block + tail
    else:
        doc = doc.rstrip() + ("\n\n" if doc else "") + block + "\n"
    path.write_text(doc)


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A GitHub markdown table; ``None`` cells print as ``-``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join("-" if v is None else str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"

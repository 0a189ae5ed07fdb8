"""Generated sections of the docs: scripts replace the text between ``<!-- BEGIN name -->`` and
``<!-- END name -->`` in a markdown file, so hand-written prose around them survives a rerun."""

from __future__ import annotations

from pathlib import Path

from jaxpne.core.inputs import write_output_text


def update_section(path: str | Path, name: str, text: str, files=None) -> None:
    """Put ``text`` into section ``name`` of ``path`` (:func:`update_sections`)."""
    update_sections(path, {name: text}, files)


def update_sections(path: str | Path, sections: dict[str, str], files=None) -> None:
    """Put each ``text`` of ``sections`` into its section ``name`` of ``path`` (appended, with markers,
    if it is not there yet), in one write: atomic, and with ``files``
    (:class:`jaxpne.core.inputs.OutputFiles`) staged with the other files of the same output."""
    path = Path(path)
    doc = path.read_text() if path.exists() else ""
    for name, text in sections.items():
        doc = with_section(doc, name, text)
    if files is None:
        write_output_text(path, doc, "--out")
    else:
        files.write_text(path, doc, "--out")


def with_section(doc: str, name: str, text: str) -> str:
    """``doc`` with section ``name`` holding ``text``."""
    begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
    block = f"{begin}\n{text.rstrip()}\n{end}"
    if begin in doc and end in doc:
        head, rest = doc.split(begin, 1)
        _, tail = rest.split(end, 1)
        return head + block + tail
    return doc.rstrip() + ("\n\n" if doc else "") + block + "\n"


def markdown_table(header: list[str], rows: list[list]) -> str:
    """A GitHub markdown table; ``None`` cells print as ``-``."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join("-" if v is None else str(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"

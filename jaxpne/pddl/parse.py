"""Read a PDDL file and parse it with ``pddl``; every failure becomes a located :class:`PlanningInputError`.

Reading goes through :mod:`jaxpne.core.inputs` (folders, devices, bad bytes, a byte-order mark, ``-``);
the text is rewritten for the parser by :mod:`jaxpne.pddl.compat`; constructs beyond STRIPS are
refused from the one table of :mod:`jaxpne.pddl.constructs`, with the line they are on.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from dataclasses import dataclass
from functools import cached_property

import lark
from pddl.exceptions import PDDLError, PDDLMissingRequirementError

from jaxpne.pddl import compat
from jaxpne.core.errors import PlanningInputError
from jaxpne.core.inputs import read_input_text
from jaxpne.pddl.constructs import SUPPORTED_REQUIREMENTS, keyword_constructs, refused_requirement, sections


@dataclass(frozen=True)
class Parsed:
    """A parsed domain or problem with the text it was parsed from (for error lines)."""

    tree: object  # pddl.core.Domain or pddl.core.Problem
    text: str  # lower case, comments blanked, lines as in the file
    file: str
    declared_for_user: tuple[str, ...]  # requirements used but not declared, declared by jaxpne

    @cached_property
    def _line_starts(self) -> list[int]:
        return [0] + [m.end() for m in re.finditer("\n", self.text)]

    def line_at(self, offset: int) -> int:
        """The 1-based line of ``offset`` in :attr:`text`. The index of line starts is built on the
        first call, once per file, so a message costs one pass over the text, and a file without one
        none."""
        return bisect_right(self._line_starts, offset)


def line_of(text: str, pattern: str, start: int = 0) -> int | None:
    m = re.compile(pattern, flags=re.IGNORECASE).search(text, start)
    return text.count("\n", 0, m.start()) + 1 if m else None


def name_pattern(name: str) -> str:
    """A regex matching ``name`` as a whole PDDL name (``a`` not inside ``a-1``)."""
    return r"(?<![\w?-])" + re.escape(name) + r"(?![\w-])"


def check_requirements_text(text: str, file: str) -> None:
    """Refuse unsupported requirements and sections before parsing, with their line (the parser only
    says 'unexpected')."""
    for m in re.finditer(r"\(\s*:requirements([^)]*)\)", text, flags=re.IGNORECASE):
        for req in m.group(1).lower().split():
            why = refused_requirement(req)
            if why is None:
                continue
            raise PlanningInputError(
                f"unsupported requirement {req} ({why}); jaxpne supports "
                f"{', '.join(sorted(SUPPORTED_REQUIREMENTS))}", file, text.count("\n", 0, m.start()) + 1)
    for entry in sections():
        line = line_of(text, r"\(\s*" + re.escape(entry.keyword) + r"(?![\w-])")
        if line is not None:
            raise PlanningInputError(f"unsupported construct {entry.keyword} ({entry.what})", file, line)


def describe_syntax_error(e: lark.exceptions.UnexpectedInput) -> str:
    if isinstance(e, lark.exceptions.UnexpectedToken):
        found = "end of file" if e.token.type == "$END" else repr(str(e.token))
        expected = sorted(e.accepts or e.expected)
    elif isinstance(e, lark.exceptions.UnexpectedCharacters):
        found, expected = repr(e.char), sorted(e.allowed or ())
    else:  # UnexpectedEOF
        found, expected = "end of file", sorted(getattr(e, "expected", ()) or ())
    names = {"LPAR": "'('", "RPAR": "')'", "NAME": "a name", "VARIABLE": "a ?variable"}
    shown = [names.get(x, x.lower().replace("_", "-")) for x in expected][:8]
    return f"unexpected {found}" + (f"; expected {', '.join(shown)}" if shown else "")


def keyword_site(text: str, keywords: dict[str, str], before: int | None = None):
    """The ``(keyword`` of an unsupported construct: ``(what, enclosing action, line)``, or ``None``.

    Without ``before``: the first one in ``text``; with it: the last one before that offset.
    """
    if not keywords:
        return None
    pattern = r"\(\s*(" + "|".join(map(re.escape, keywords)) + r")(?![\w-])"
    hits = list(re.finditer(pattern, text[:before] if before is not None else text))
    if not hits:
        return None
    m = hits[-1] if before is not None else hits[0]
    enclosing = re.findall(r"\(\s*:action\s+([^\s()]+)", text[:m.start()])
    return keywords[m.group(1)], (enclosing[-1] if enclosing else None), text.count("\n", 0, m.start()) + 1


def construct_hint(text: str, e: lark.exceptions.UnexpectedInput) -> str:
    """The parser refuses e.g. ``(when ...)`` without its requirement as a bare syntax error: name it."""
    lines = text.split("\n")
    pos = sum(len(x) + 1 for x in lines[: e.line - 1]) + e.column - 1
    site = keyword_site(text[pos - (e.column - 1):pos + 1], keyword_constructs())
    if not site:
        return ""
    enclosing = re.findall(r"\(\s*:action\s+([^\s()]+)", text[:pos])
    action = f" in action {enclosing[-1]}" if enclosing else ""
    return (f" (unsupported construct{action}: {site[0]}; jaxpne grounds classical PDDL without numbers "
            "or time)")


def _raise_located(error: Exception, text: str, file: str, kind: str):
    """Turn a parser exception into a :class:`PlanningInputError` with the best line we can find."""
    if isinstance(error, lark.exceptions.UnexpectedInput):
        raise PlanningInputError(f"syntax error in {kind}: {describe_syntax_error(error)}"
                                 + construct_hint(text, error), file, error.line, error.column) from None
    if isinstance(error, PDDLMissingRequirementError):
        req = str(error.requirement)
        site = keyword_site(text, keyword_constructs(req))
        if site is None:
            raise PlanningInputError(f"invalid {kind}: uses a construct of {req}, which is not declared "
                                     "(and jaxpne grounds classical PDDL without numbers or time)", file) from None
        what, action, line = site
        where = f"action {action}: " if action else ("goal: " if kind == "problem" else "")
        raise PlanningInputError(f"{where}unsupported construct {what} (requires {req}; jaxpne grounds classical "
                                 "PDDL without numbers or time)", file, line) from None
    if isinstance(error, (PDDLError, lark.exceptions.LarkError, ValueError, AssertionError, TypeError,
                          KeyError, RecursionError)):
        # what the library says, at the line of the first name it quotes
        msg = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        if isinstance(error, RecursionError):
            msg = "formulas nested too deeply"
        names = re.findall(r"'([^']+)'", msg)
        line = line_of(text, name_pattern(names[0])) if names else None
        if line is None and "type hierarchy" in msg:  # e.g. a cycle: the line of the :types block
            line = line_of(text, r"\(\s*:types\b")
        raise PlanningInputError(f"invalid {kind}: {msg}", file, line) from None
    raise error


def parse_file(parser_class, path, kind: str) -> Parsed:
    """Read ``path`` and parse it with ``parser_class`` (``DomainParser`` or ``ProblemParser``)."""
    raw, file = read_input_text(path, f"PDDL {kind} file")
    text = compat.rewrite_for_parser(raw)
    check_requirements_text(text, file)
    declared: list[str] = []
    while True:
        try:
            tree = compat.new_parser(parser_class)(compat.rewrite_for_parser_only(text))
            return Parsed(tree, text, file, tuple(declared))
        except Exception as e:  # noqa: BLE001 - every parser failure is classified by _raise_located
            req = compat.undeclared_supported_requirement(e)
            if req is None or req in declared:
                _raise_located(e, text, file, kind)
            declared.append(req)
            text = compat.declare_requirement(text, req)

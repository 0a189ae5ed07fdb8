"""What jaxpne grounds and what it refuses: the one table of PDDL constructs beyond STRIPS.

Every check of the front end reads this table: the requirements refused when declared, the
sections refused before parsing (``(:durative-action``), the keywords named in syntax errors
(``(oneof`` without its requirement), and the ``pddl`` formula classes refused in actions and goals.
"""

from __future__ import annotations

from dataclasses import dataclass

from pddl.logic.base import OneOf

# Requirements whose constructs jaxpne can ground: STRIPS with typing, negation and equality, and
# PDDL 2.1 level 1 as Fast Downward's translator reads it (conditions normalized and compiled into
# derived atoms, conditional effects kept, action costs from total-cost; docs/pddl.md).
SUPPORTED_REQUIREMENTS = frozenset({
    ":strips", ":typing", ":negative-preconditions", ":equality",
    ":disjunctive-preconditions", ":existential-preconditions", ":universal-preconditions",
    ":quantified-preconditions", ":conditional-effects", ":adl", ":derived-predicates", ":action-costs",
})


@dataclass(frozen=True)
class Unsupported:
    """One construct jaxpne does not ground.

    what: how messages name it.
    requirements: the requirement flags that allow it (the first is the one the parser asks for).
    refused_when_declared: declaring one of ``requirements`` is already an error (the construct
      changes what a plan is: time, numbers); otherwise only a use is refused, where it occurs.
    keyword: how it starts in the text, ``oneof`` for ``(oneof ...``, ``:durative-action`` for a section.
    formula: the ``pddl`` class the parser builds for it, if the parser accepts it.
    """

    what: str
    requirements: tuple[str, ...]
    refused_when_declared: bool = False
    keyword: str | None = None
    formula: type | None = None

    @property
    def is_section(self) -> bool:
        """A top-level block (``(:durative-action``) that the parser refuses before any check could run."""
        return self.keyword is not None and self.keyword.startswith(":")


UNSUPPORTED: tuple[Unsupported, ...] = (
    Unsupported("durative actions (temporal planning)", (":durative-actions",), True, ":durative-action"),
    Unsupported("durative actions (temporal planning)", (":duration-inequalities",), True),
    Unsupported("continuous effects", (":continuous-effects",), True),
    Unsupported("timed initial literals", (":timed-initial-literals",), True),
    Unsupported("numeric / object fluents", (":fluents",), True),
    Unsupported("numeric fluents", (":numeric-fluents",), True),
    Unsupported("object fluents", (":object-fluents",), True),
    Unsupported("preferences", (":preferences",), True),
    Unsupported("state-trajectory constraints", (":constraints",), True),
    Unsupported("non-deterministic effects", (":non-deterministic",), True),
    Unsupported("non-deterministic effect (oneof)", (":non-deterministic",), True, "oneof", OneOf),
    # with :action-costs only (increase (total-cost) N) is an action cost; everything else is numeric
    Unsupported("numeric effect (decrease)", (":numeric-fluents",), True, "decrease"),
    Unsupported("numeric effect (assign)", (":numeric-fluents",), True, "assign"),
    Unsupported("numeric effect (scale-up)", (":numeric-fluents",), True, "scale-up"),
    Unsupported("numeric effect (scale-down)", (":numeric-fluents",), True, "scale-down"),
)

# How refusals of numeric fluents read (the front end checks every (increase ...) against it).
NUMERIC_BEYOND_COSTS = ("numeric fluents beyond action costs: only (increase (total-cost) N) and "
                        "(increase (total-cost) (f ...)) with a static function f are action costs")


def refused_requirement(requirement: str) -> str | None:
    """Why a declared requirement is refused, or ``None`` if jaxpne accepts its declaration."""
    if requirement in SUPPORTED_REQUIREMENTS:
        return None
    for entry in UNSUPPORTED:
        if requirement in entry.requirements:
            return entry.what if entry.refused_when_declared else None
    return "an unknown requirement"


def sections() -> list[Unsupported]:
    """Top-level blocks to refuse before parsing, in table order."""
    return [e for e in UNSUPPORTED if e.is_section]


def keyword_constructs(requirement: str | None = None) -> dict[str, str]:
    """``keyword -> what`` for constructs inside formulas (only those ``requirement`` allows, if given).

    The first entry of a keyword wins (``forall``: the precondition quantifier, as the parser reads it).
    """
    out: dict[str, str] = {}
    for e in UNSUPPORTED:
        if e.keyword and not e.is_section and (requirement is None or requirement in e.requirements):
            out.setdefault(e.keyword, e.what)
    return out


def formula_construct(formula) -> Unsupported | None:
    """The table entry of a parsed formula jaxpne refuses (``None``: not in the table)."""
    for e in UNSUPPORTED:
        if e.formula is not None and isinstance(formula, e.formula):
            return e
    return None

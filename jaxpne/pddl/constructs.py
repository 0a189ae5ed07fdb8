"""What jaxpne grounds and what it refuses: the one table of PDDL constructs beyond STRIPS.

Every check of the front end reads this table: the requirements refused when declared, the
sections refused before parsing (``(:durative-action``), the keywords named in syntax errors
(``(when`` without ``:conditional-effects``), and the ``pddl`` formula classes refused in actions
and goals.
"""

from __future__ import annotations

from dataclasses import dataclass

from pddl.logic.base import ExistsCondition, ForallCondition, Imply, OneOf, Or
from pddl.logic.effects import Forall, When

# Requirements whose constructs jaxpne can ground.
SUPPORTED_REQUIREMENTS = frozenset({":strips", ":typing", ":negative-preconditions", ":equality"})


@dataclass(frozen=True)
class Unsupported:
    """One construct jaxpne does not ground.

    what: how messages name it.
    requirements: the requirement flags that allow it (the first is the one the parser asks for).
    refused_when_declared: declaring one of ``requirements`` is already an error (the construct
      changes what a plan is: time, costs, numbers); otherwise only a use is refused, where it occurs.
    keyword: how it starts in the text, ``when`` for ``(when ...``, ``:derived`` for a section.
    formula: the ``pddl`` class the parser builds for it, if the parser accepts it.
    """

    what: str
    requirements: tuple[str, ...]
    refused_when_declared: bool = False
    keyword: str | None = None
    formula: type | None = None

    @property
    def is_section(self) -> bool:
        """A top-level block (``(:functions``) that the parser refuses before any check could run."""
        return self.keyword is not None and self.keyword.startswith(":")


UNSUPPORTED: tuple[Unsupported, ...] = (
    Unsupported("durative actions (temporal planning)", (":durative-actions",), True, ":durative-action"),
    Unsupported("durative actions (temporal planning)", (":duration-inequalities",), True),
    Unsupported("continuous effects", (":continuous-effects",), True),
    Unsupported("timed initial literals", (":timed-initial-literals",), True),
    Unsupported("numeric / object fluents", (":fluents",), True),
    Unsupported("numeric fluents", (":numeric-fluents",), True),
    Unsupported("object fluents", (":object-fluents",), True),
    Unsupported("action costs (jaxpne plans with unit costs)", (":action-costs",), True),
    Unsupported("numeric fluents / action costs", (":numeric-fluents", ":action-costs"), True, ":functions"),
    Unsupported("derived predicates (axioms)", (":derived-predicates",), True),
    Unsupported("derived predicates", (":derived-predicates",), True, ":derived"),
    Unsupported("preferences", (":preferences",), True),
    Unsupported("state-trajectory constraints", (":constraints",), True),
    Unsupported("non-deterministic effects", (":non-deterministic",), True),
    Unsupported("non-deterministic effect (oneof)", (":non-deterministic",), True, "oneof", OneOf),
    Unsupported("numeric effect (increase)", (":numeric-fluents",), True, "increase"),
    Unsupported("numeric effect (decrease)", (":numeric-fluents",), True, "decrease"),
    Unsupported("conditional effect (when)", (":conditional-effects", ":adl"), False, "when", When),
    Unsupported("universal quantifier (forall)",
                (":universal-preconditions", ":quantified-preconditions", ":adl"), False, "forall", ForallCondition),
    Unsupported("universally quantified effect (forall)", (":conditional-effects", ":adl"), False, "forall", Forall),
    Unsupported("existential quantifier (exists)",
                (":existential-preconditions", ":quantified-preconditions", ":adl"), False, "exists", ExistsCondition),
    Unsupported("disjunctive precondition (or)", (":disjunctive-preconditions", ":adl"), False, "or", Or),
    Unsupported("implication (imply)", (":disjunctive-preconditions", ":adl"), False, "imply", Imply),
)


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

"""PDDL -> a checked, lifted STRIPS task, on the maintained ``pddl`` parser library.

Step one of PDDL -> grounding -> task -> search. The ``pddl`` library parses; this module checks
what it lets through (undeclared predicates, wrong arity, wrong types, undeclared objects, unsupported
constructs) and reduces the domain to what the grounder needs: for every action schema its typed
parameters, positive / negative precondition atoms, (in)equalities, add and delete effects.

Supported: ``:strips``, ``:typing`` (type hierarchies, ``either``), ``:negative-preconditions``,
domain constants, ``:equality`` as ``(= ?x ?y)`` / ``(not (= ?x ?y))`` in preconditions.
Refused with an error naming the file, the action and the construct: conditional effects,
quantifiers, disjunctions / implications, numeric fluents and action costs, durative actions,
derived predicates, negative or non-atomic goals.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import lark
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser
from pddl.exceptions import PDDLError, PDDLMissingRequirementError
from pddl.logic.base import And, ExistsCondition, ForallCondition, Imply, Not, OneOf, Or
from pddl.logic.effects import Forall, When
from pddl.logic.predicates import EqualTo, Predicate
from pddl.logic.terms import Variable

from jaxpne.errors import PlanningInputError

# Requirements whose constructs jaxpne can ground; others are refused when declared.
SUPPORTED_REQUIREMENTS = {":strips", ":typing", ":negative-preconditions", ":equality"}
# Declared but harmless: their constructs are refused where they are used.
CONSTRUCT_CHECKED_REQUIREMENTS = {
    ":adl", ":conditional-effects", ":disjunctive-preconditions", ":existential-preconditions",
    ":universal-preconditions", ":quantified-preconditions",
}
WHY_UNSUPPORTED = {
    ":durative-actions": "durative actions (temporal planning)",
    ":duration-inequalities": "durative actions (temporal planning)",
    ":continuous-effects": "continuous effects",
    ":timed-initial-literals": "timed initial literals",
    ":fluents": "numeric / object fluents",
    ":numeric-fluents": "numeric fluents",
    ":object-fluents": "object fluents",
    ":action-costs": "action costs (jaxpne plans with unit costs)",
    ":derived-predicates": "derived predicates (axioms)",
    ":preferences": "preferences",
    ":constraints": "state-trajectory constraints",
    ":non-deterministic": "non-deterministic effects",
}

Atom = tuple  # (predicate, arg, ...) with args as object names or "?var"


@dataclass(frozen=True)
class Schema:
    """One action schema, reduced to STRIPS.

    ``params``: ``((name, types), ...)`` with ``name`` like ``"?x"`` and ``types`` a tuple of type
    names (``either``: several). Atoms are tuples ``(predicate, term, ...)``; ``equal`` / ``unequal``
    hold term pairs.
    """

    name: str
    params: tuple[tuple[str, tuple[str, ...]], ...]
    pre_pos: tuple[Atom, ...]
    pre_neg: tuple[Atom, ...]
    equal: tuple[tuple[str, str], ...]
    unequal: tuple[tuple[str, str], ...]
    add: tuple[Atom, ...]
    delete: tuple[Atom, ...]


def subtypes_of(types: dict[str, str | None], type_name: str) -> set[str]:
    """``type_name`` and every type below it in the ``type -> parent`` hierarchy."""
    out, changed = {type_name}, True
    while changed:
        changed = False
        for child, parent in types.items():
            if parent in out and child not in out:
                out.add(child)
                changed = True
    return out


@dataclass(frozen=True)
class LiftedTask:
    """A checked STRIPS task before grounding. All names are lower case."""

    domain_name: str
    problem_name: str
    types: dict[str, str]  # type -> parent type ("object" at the root)
    predicates: dict[str, tuple[tuple[str, ...], ...]]  # predicate -> argument types
    objects: dict[str, str]  # object (constants included) -> its type, in a deterministic order
    schemas: tuple[Schema, ...]  # declaration order
    init: frozenset[Atom]
    goal: tuple[Atom, ...]
    domain_file: str
    problem_file: str
    notes: tuple[str, ...] = ()  # things the user should know, e.g. requirements we declared for them

    def subtypes(self, type_name: str) -> set[str]:
        """``type_name`` and every type below it."""
        return subtypes_of(self.types, type_name)

    def objects_of(self, type_names: tuple[str, ...]) -> list[str]:
        """Objects whose type is one of ``type_names`` or below, in object order."""
        allowed = set().union(*(self.subtypes(t) for t in type_names))
        return [o for o, t in self.objects.items() if t in allowed]


def natural_key(name: str):
    """Sort key that orders ``be2`` before ``be10``."""
    return [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)]


def _line_of(text: str, pattern: str) -> int | None:
    m = re.search(pattern, text, flags=re.IGNORECASE)
    return text.count("\n", 0, m.start()) + 1 if m else None


def _check_requirements_text(text: str, file: str) -> None:
    """Refuse unsupported requirements before parsing, with their line (the parser only says 'unexpected')."""
    for m in re.finditer(r"\(\s*:requirements([^)]*)\)", text, flags=re.IGNORECASE):
        for req in m.group(1).lower().split():
            if req in SUPPORTED_REQUIREMENTS or req in CONSTRUCT_CHECKED_REQUIREMENTS:
                continue
            line = text.count("\n", 0, m.start()) + 1
            what = WHY_UNSUPPORTED.get(req, "an unknown requirement")
            raise PlanningInputError(
                f"unsupported requirement {req} ({what}); jaxpne supports STRIPS with "
                f"{', '.join(sorted(SUPPORTED_REQUIREMENTS))}", file, line)
    line = _line_of(text, r"\(\s*:durative-action\b")
    if line is not None:
        raise PlanningInputError("unsupported construct :durative-action (temporal planning)", file, line)
    line = _line_of(text, r"\(\s*:derived\b")
    if line is not None:
        raise PlanningInputError("unsupported construct :derived (derived predicates)", file, line)
    line = _line_of(text, r"\(\s*:functions\b")
    if line is not None:
        raise PlanningInputError("unsupported construct :functions (numeric fluents / action costs)", file, line)


def _describe_syntax_error(e: lark.exceptions.UnexpectedInput) -> str:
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


KEYWORD_CONSTRUCTS = {
    "when": "conditional effect (when)", "forall": "universal quantifier (forall)",
    "exists": "existential quantifier (exists)", "or": "disjunctive precondition (or)",
    "imply": "implication (imply)", "oneof": "non-deterministic effect (oneof)",
    "increase": "numeric effect (increase)", "decrease": "numeric effect (decrease)",
}


def _keyword_site(text: str, before: int | None = None, keywords=KEYWORD_CONSTRUCTS):
    """Last ``(keyword`` of an unsupported construct (before ``before``): (what, action, line)."""
    pattern = r"\(\s*(" + "|".join(map(re.escape, keywords)) + r")(?![\w-])"
    hits = list(re.finditer(pattern, text[:before] if before is not None else text))
    if not hits:
        return None
    m = hits[-1] if before is not None else hits[0]
    enclosing = re.findall(r"\(\s*:action\s+([^\s()]+)", text[:m.start()])
    return keywords[m.group(1)], (enclosing[-1] if enclosing else None), text.count("\n", 0, m.start()) + 1


def _construct_hint(text: str, e: lark.exceptions.UnexpectedInput) -> str:
    """The parser refuses e.g. ``(when ...)`` without its requirement as a bare syntax error: name it."""
    lines = text.split("\n")
    pos = sum(len(x) + 1 for x in lines[: e.line - 1]) + e.column - 1
    line_start = pos - (e.column - 1)
    site = _keyword_site(text[line_start:pos + 1], before=None)
    if not site:
        return ""
    what = site[0]
    enclosing = re.findall(r"\(\s*:action\s+([^\s()]+)", text[:pos])
    action = f" in action {enclosing[-1]}" if enclosing else ""
    return f" (unsupported construct{action}: {what}; jaxpne grounds STRIPS only)"


REQUIREMENT_KEYWORDS = {
    ":universal-preconditions": ("forall",), ":existential-preconditions": ("exists",),
    ":quantified-preconditions": ("forall", "exists"), ":disjunctive-preconditions": ("or", "imply"),
    ":conditional-effects": ("when",),
}


def _blank_comments(text: str) -> str:
    """Comments become spaces: keyword searches never match inside them, lines and columns stay."""
    return re.sub(r";[^\n]*", lambda m: " " * len(m.group()), text)


def _matching_paren(text: str, open_at: int) -> int:
    depth = 0
    for i in range(open_at, len(text)):
        depth += {"(": 1, ")": -1}.get(text[i], 0)
        if depth == 0:
            return i
    return len(text)  # unbalanced: the parser will report it


def _fill_optional_action_fields(text: str) -> str:
    """``:precondition`` and ``:effect`` are optional in PDDL, but ``pddl`` 0.5.1 crashes without them
    (TypeError in ``action_def``): add ``(and)`` for a missing one, on the same line as its neighbour."""
    for m in reversed(list(re.finditer(r"\(\s*:action\b", text))):
        close = _matching_paren(text, m.start())
        block = text[m.start():close]
        if ":effect" not in block:
            block += " :effect (and)"
        if ":precondition" not in block:
            block = re.sub(r":effect\b", ":precondition (and) :effect", block, count=1)
        text = text[: m.start()] + block + text[close:]
    return text


def _sections_in_grammar_order(text: str) -> str:
    """The parser wants ``:types`` and ``:constants`` before ``:predicates``; some IPC domains (rovers)
    declare them after. Move such a block in front of ``(:predicates``, flattened onto that line, and
    leave its newlines where it was, so every other line keeps its number."""
    for name in ("constants", "types"):
        preds = re.search(r"\(\s*:predicates\b", text)
        block = re.search(r"\(\s*:" + name + r"\b", text)
        if not preds or not block or block.start() < preds.start():
            continue
        end = _matching_paren(text, block.start()) + 1
        moved = text[block.start():end]
        text = text[: block.start()] + "\n" * moved.count("\n") + text[end:]
        text = text[: preds.start()] + " ".join(moved.split()) + " " + text[preds.start():]
    return text


def _undeclared_supported_requirement(e: Exception) -> str | None:
    if isinstance(e, PDDLMissingRequirementError):
        req = str(e.requirement)
        return req if req in SUPPORTED_REQUIREMENTS else None
    if "typing requirement is not specified" in str(e):
        return ":typing"
    return None


def _declare_requirement(text: str, req: str) -> str:
    """Add ``req`` to the ``:requirements`` clause (or add one), on the same line: lines stay put."""
    m = re.search(r"\(\s*:requirements\b", text)
    if m:
        return text[: m.end()] + f" {req}" + text[m.end():]
    m = re.search(r"\(\s*define\s*\(\s*(domain|problem)\s+[^\s()]+\s*\)", text)
    if m is None:
        return text
    return text[: m.end()] + f" (:requirements {req})" + text[m.end():]


def _parse(parser, path: Path, kind: str):
    # PDDL is case-insensitive but the parser's keywords are not (IPC files write `:INIT`, `AND`):
    # parse the lower-cased text. Line and column numbers are unchanged by lower-casing.
    text = _fill_optional_action_fields(_blank_comments(path.read_text().lower()))
    # `(:requirements)` with nothing in it (IPC 2002 depot, ...) is legal PDDL the parser refuses.
    text = re.sub(r"\(\s*:requirements\s*\)", "(:requirements :strips)", text)
    text = _sections_in_grammar_order(text)
    # `?x - object` (what unified-planning's PDDL writer emits for untyped problems) is legal PDDL,
    # but `pddl` 0.5.1 rejects the root type on any term. `- object` means "no type constraint", so
    # blank it out (same length: columns stay); in `(:types a - object)` it is redundant too.
    text = re.sub(r"(?<=[\s)])-\s*object(?![\w-])", lambda m: " " * len(m.group()), text)
    _check_requirements_text(text, str(path))
    declared: list[str] = []
    while True:
        try:
            return parser()(text), text, tuple(declared)
        except (PDDLMissingRequirementError, PDDLError) as e:
            # A supported requirement that is used but not declared (common in IPC files): declare it
            # and parse again; the caller reports it as a note. Anything else falls through below.
            req = _undeclared_supported_requirement(e)
            if req is None or req in declared:
                error = e
                break
            declared.append(req)
            text = _declare_requirement(text, req)
        except Exception as e:  # noqa: BLE001 - classified below, with the file named
            error = e
            break
    try:
        raise error
    except lark.exceptions.UnexpectedInput as e:
        raise PlanningInputError(f"syntax error in {kind}: {_describe_syntax_error(e)}"
                                 + _construct_hint(text, e), str(path), e.line, e.column) from None
    except PDDLMissingRequirementError as e:
        req = str(e.requirement)
        keywords = {k: KEYWORD_CONSTRUCTS[k] for k in REQUIREMENT_KEYWORDS.get(req, ())}
        site = _keyword_site(text, keywords=keywords) if keywords else None
        if site is None:
            raise PlanningInputError(f"invalid {kind}: uses a construct of {req}, which is not declared "
                                     "(and jaxpne grounds STRIPS only)", str(path)) from None
        what, action, line = site
        where = f"action {action}: " if action else ("goal: " if kind == "problem" else "")
        raise PlanningInputError(f"{where}unsupported construct {what} (requires {req}; jaxpne grounds "
                                 "STRIPS only)", str(path), line) from None
    except (PDDLError, lark.exceptions.LarkError, ValueError, AssertionError) as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        names = re.findall(r"'([^']+)'", msg)
        line = _line_of(text, r"(?<![\w-])" + re.escape(names[0]) + r"(?![\w-])") if names else None
        raise PlanningInputError(f"invalid {kind}: {msg}", str(path), line) from None


def _term(t, params: dict[str, tuple[str, ...]], objects: dict[str, str], ctx) -> str:
    name = str(t.name).lower()
    if isinstance(t, Variable):
        var = "?" + name
        if var not in params:
            ctx.fail(f"variable {var} is not a parameter")
        return var
    if name not in objects:
        ctx.fail(f"undeclared object or constant {name}")
    return name


class _Context:
    """Where we are, for error messages: file, text, action, construct."""

    def __init__(self, file: str, text: str, what: str, pattern: str | None = None):
        self.file, self.text, self.what, self.pattern = file, text, what, pattern

    def fail(self, message: str, keyword: str | None = None):
        """Raise at the line of our section, or of ``(keyword`` inside it when given."""
        m = re.search(self.pattern, self.text, flags=re.IGNORECASE) if self.pattern else None
        line = None
        if m:
            start = m.start()
            if keyword:
                k = re.compile(r"\(\s*" + re.escape(keyword) + r"(?![\w-])").search(self.text, m.end())
                start = k.start() if k else start
            line = self.text.count("\n", 0, start) + 1
        raise PlanningInputError(f"{self.what}: {message}", self.file, line)


def _atom(p: Predicate, preds, params, objects, subtypes, ctx) -> Atom:
    name = str(p.name).lower()
    if name not in preds:
        ctx.fail(f"undeclared predicate {name}")
    arity = len(preds[name])
    if len(p.terms) != arity:
        ctx.fail(f"predicate {name} takes {arity} argument(s), got {len(p.terms)} in {p}")
    terms = tuple(_term(t, params, objects, ctx) for t in p.terms)
    for term, declared in zip(terms, preds[name]):
        actual = params[term] if term.startswith("?") else (objects[term],)
        allowed = set().union(*(subtypes(t) for t in declared))
        if not all(a in allowed for a in actual):
            ctx.fail(f"argument {term} of {name} has type {' or '.join(actual)}, "
                     f"but {name} expects {' or '.join(declared)}")
    return (name, *terms)


def _conjuncts(formula):
    if formula is None:
        return []
    if isinstance(formula, And):
        return [c for op in formula.operands for c in _conjuncts(op)]
    return [formula]


UNSUPPORTED_FORMULAS = (
    (Or, "or", "disjunctive precondition (or)"), (Imply, "imply", "implication (imply)"),
    (ForallCondition, "forall", "universal quantifier (forall)"),
    (ExistsCondition, "exists", "existential quantifier (exists)"),
    (OneOf, "oneof", "non-deterministic effect (oneof)"), (When, "when", "conditional effect (when)"),
    (Forall, "forall", "universally quantified effect (forall)"),
)


def _unsupported(formula, ctx, where: str):
    for cls, keyword, what in UNSUPPORTED_FORMULAS:
        if isinstance(formula, cls):
            ctx.fail(f"unsupported construct in {where}: {what}", keyword)
    ctx.fail(f"unsupported construct in {where}: {formula} ({type(formula).__name__}); "
             "only conjunctions of atoms and negated atoms are STRIPS")


def load_lifted(domain_file: str | Path, problem_file: str | Path) -> LiftedTask:
    """Parse and check a domain and problem; raise :class:`PlanningInputError` on bad input."""
    domain_path, problem_path = Path(domain_file), Path(problem_file)
    for p in (domain_path, problem_path):
        if not p.is_file():
            raise PlanningInputError("no such file", str(p))
    domain, dtext, declared = _parse(DomainParser, domain_path, "domain")
    problem, ptext, declared_p = _parse(ProblemParser, problem_path, "problem")
    dfile, pfile = str(domain_path), str(problem_path)

    if str(problem.domain_name).lower() != str(domain.name).lower():
        raise PlanningInputError(
            f"problem is for domain {problem.domain_name}, but the domain file defines {domain.name}",
            pfile, _line_of(ptext, r":domain\b"))

    types = {str(t).lower(): (str(p).lower() if p else "object") for t, p in domain.types.items()}
    types.setdefault("object", None)

    def subtypes(t):
        return subtypes_of(types, t)

    def tags(term) -> tuple[str, ...]:
        return tuple(sorted(str(t).lower() for t in term.type_tags)) or ("object",)

    preds = {str(p.name).lower(): tuple(tags(t) for t in p.terms) for p in domain.predicates}

    objects: dict[str, str] = {}
    ordered = sorted(domain.constants, key=lambda c: natural_key(str(c.name).lower()))
    ordered += sorted(problem.objects, key=lambda c: natural_key(str(c.name).lower()))
    for obj in ordered:
        name, obj_types = str(obj.name).lower(), tags(obj)
        if len(obj_types) != 1:
            raise PlanningInputError(f"object {name} has several types {obj_types}", pfile,
                                     _line_of(ptext, r"(?<![\w-])" + re.escape(name) + r"(?![\w-])"))
        for t in obj_types:
            if t not in types:
                raise PlanningInputError(f"object {name} has undeclared type {t}", pfile,
                                         _line_of(ptext, r"(?<![\w-])" + re.escape(name) + r"(?![\w-])"))
        if name in objects and objects[name] != obj_types[0]:
            raise PlanningInputError(f"object {name} declared twice with types {objects[name]} and {obj_types[0]}", pfile)
        objects[name] = obj_types[0]

    order = [m.lower() for m in re.findall(r"\(\s*:action\s+([^\s()]+)", dtext, flags=re.IGNORECASE)]
    actions = sorted(domain.actions, key=lambda a: (order.index(str(a.name).lower())
                                                   if str(a.name).lower() in order else len(order),
                                                   str(a.name).lower()))
    schemas = []
    for action in actions:
        aname = str(action.name).lower()
        ctx = _Context(dfile, dtext, f"action {aname}", r"\(\s*:action\s+" + re.escape(aname) + r"(?![\w-])")
        params = {}
        for v in action.parameters:
            var = "?" + str(v.name).lower()
            if var in params:
                ctx.fail(f"parameter {var} declared twice")
            for t in tags(v):
                if t not in types:
                    ctx.fail(f"parameter {var} has undeclared type {t}")
            params[var] = tags(v)

        def atom(p):
            return _atom(p, preds, params, objects, subtypes, ctx)

        pre_pos, pre_neg, equal, unequal = [], [], [], []
        for c in _conjuncts(action.precondition):
            if isinstance(c, Predicate):
                pre_pos.append(atom(c))
            elif isinstance(c, Not) and isinstance(c.argument, Predicate):
                pre_neg.append(atom(c.argument))
            elif isinstance(c, EqualTo):
                equal.append((_term(c.left, params, objects, ctx), _term(c.right, params, objects, ctx)))
            elif isinstance(c, Not) and isinstance(c.argument, EqualTo):
                e = c.argument
                unequal.append((_term(e.left, params, objects, ctx), _term(e.right, params, objects, ctx)))
            else:
                _unsupported(c, ctx, "precondition")
        add, delete = [], []
        for c in _conjuncts(action.effect):
            if isinstance(c, Predicate):
                add.append(atom(c))
            elif isinstance(c, Not) and isinstance(c.argument, Predicate):
                delete.append(atom(c.argument))
            else:
                _unsupported(c, ctx, "effect")
        schemas.append(Schema(aname, tuple(params.items()), tuple(pre_pos), tuple(pre_neg),
                              tuple(equal), tuple(unequal), tuple(dict.fromkeys(add)), tuple(dict.fromkeys(delete))))

    no_params: dict[str, tuple[str, ...]] = {}
    init = set()
    for fact in problem.init:
        ctx = _Context(pfile, ptext, "initial state", r":init\b")
        if not isinstance(fact, Predicate):
            ctx.fail(f"unsupported fact {fact} ({type(fact).__name__}); the initial state must be atoms")
        init.add(_atom(fact, preds, no_params, objects, subtypes, ctx))

    goal = []
    ctx = _Context(pfile, ptext, "goal", r":goal\b")
    for c in _conjuncts(problem.goal):
        if isinstance(c, Predicate):
            goal.append(_atom(c, preds, no_params, objects, subtypes, ctx))
        elif isinstance(c, Not):
            ctx.fail(f"unsupported negative goal {c}; a STRIPS goal is a conjunction of atoms")
        else:
            _unsupported(c, ctx, "goal")
    goal = list(dict.fromkeys(goal))
    if not goal:
        ctx.fail("the goal is empty; jaxpne needs at least one sub-goal atom")

    return LiftedTask(
        domain_name=str(domain.name).lower(), problem_name=str(problem.name).lower(), types=types,
        predicates=preds, objects=objects, schemas=tuple(schemas), init=frozenset(init), goal=tuple(goal),
        domain_file=dfile, problem_file=pfile,
        notes=tuple(f"{f}: uses {r} without declaring it; jaxpne accepted it as declared"
                    for f, reqs in ((dfile, declared), (pfile, declared_p)) for r in reqs))

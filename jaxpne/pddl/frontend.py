"""PDDL -> a checked, lifted task, on the maintained ``pddl`` parser library.

Step one of PDDL -> grounding -> task -> search. :mod:`jaxpne.pddl.parse` reads and parses (with the
``pddl`` 0.5.1 workarounds of :mod:`jaxpne.pddl.compat`); this module checks what the parser lets
through (undeclared predicates, wrong arity, wrong types, undeclared objects, duplicate names,
unsupported constructs) and reduces the domain to what the grounder needs: for every action schema
its typed parameters, positive / negative precondition atoms, (in)equalities, add and delete effects,
and beyond STRIPS the other conditions, conditional effects and cost (:mod:`jaxpne.pddl.lifted_formulas`),
the derived-predicate rules, the cost functions' values and the metric. What is refused (numbers
beyond action costs, time, preferences, ...): the table of :mod:`jaxpne.pddl.constructs`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from pddl.logic.base import And, Not
from pddl.logic.predicates import EqualTo, Predicate
from pddl.logic.terms import Variable
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from jaxpne.core.errors import PlanningInputError
from jaxpne.pddl.compat import matching_paren
from jaxpne.pddl.constructs import SUPPORTED_REQUIREMENTS
from jaxpne.pddl.lifted_formulas import (Axiom, FormulaReader, declared_functions, read_axioms, read_function_value,
                                  uses_costs)
from jaxpne.pddl.parse import Parsed, line_of, name_pattern, parse_file

__all__ = ["Schema", "Axiom", "LiftedTask", "load_lifted", "natural_key", "subtypes_of", "SUPPORTED_REQUIREMENTS"]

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
    # beyond STRIPS (empty: STRIPS): non-literal precondition conjuncts, conditional effects, cost term
    condition: tuple = ()
    cond_effects: tuple = ()
    cost: object = None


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
    # beyond STRIPS: non-atom goal conjuncts, derived-predicate rules, cost-function values, and
    # whether the metric minimizes total-cost (then the schemas' costs count; else each costs 1)
    goal_condition: tuple = ()
    axioms: tuple = ()
    functions: dict = field(default_factory=dict)
    use_costs: bool = False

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


def allowed_types(types: dict[str, str | None]):
    """``declared -> set of types accepted`` (every declared type and those below it), computed once
    per distinct ``declared`` tuple: the checks of a million initial facts ask the same few."""
    @lru_cache(maxsize=None)
    def allowed(declared: tuple[str, ...]) -> frozenset[str]:
        return frozenset().union(*(subtypes_of(types, t) for t in declared))
    return allowed


def _atom(p: Predicate, preds, params, objects, allowed_for, ctx) -> Atom:
    name = str(p.name).lower()
    if name not in preds:
        ctx.fail(f"undeclared predicate {name}")
    arity = len(preds[name])
    if len(p.terms) != arity:
        ctx.fail(f"predicate {name} takes {arity} argument(s), got {len(p.terms)} in {p}")
    terms = tuple(_term(t, params, objects, ctx) for t in p.terms)
    for term, declared in zip(terms, preds[name]):
        actual = params[term] if term.startswith("?") else (objects[term],)
        allowed = allowed_for(declared)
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


def _tags(term) -> tuple[str, ...]:
    return tuple(sorted(str(t).lower() for t in term.type_tags)) or ("object",)


def _check_unique_action_names(domain: Parsed) -> list[str]:
    """Action names in declaration order; two schemas with one name are refused (the parser keeps both)."""
    seen: dict[str, int] = {}
    for m in re.finditer(r"\(\s*:action\s+([^\s()]+)", domain.text):
        name, line = m.group(1), domain.line_at(m.start())
        if name in seen:
            raise PlanningInputError(f"action {name} is defined twice (first at line {seen[name]}); "
                                     "action names must be unique", domain.file, line)
        seen[name] = line
    return list(seen)


def _check_parameter_lists(domain: Parsed) -> None:
    """A parameter named twice in one ``:parameters`` list is refused at its second occurrence (the
    parser keeps one of the two, and the action's other variables then look undeclared)."""
    starts = [m for m in re.finditer(r"\(\s*:action\s+([^\s()]+)", domain.text)]
    for k, m in enumerate(starts):
        end = starts[k + 1].start() if k + 1 < len(starts) else len(domain.text)
        p = re.compile(r":parameters\s*\(").search(domain.text, m.end(), end)
        if p is None:
            continue
        seen: dict[str, int] = {}
        for v in re.finditer(r"\?[^\s()]+", domain.text[p.end():matching_paren(domain.text, p.end() - 1)]):
            at = p.end() + v.start()
            if v.group() in seen:
                raise PlanningInputError(
                    f"action {m.group(1)}: parameter {v.group()} is repeated in :parameters (first at line "
                    f"{domain.line_at(seen[v.group()])}); each parameter needs its own name", domain.file,
                    domain.line_at(at))
            seen[v.group()] = at


def _predicates(domain: Parsed) -> dict[str, tuple[tuple[str, ...], ...]]:
    """``predicate -> argument types``. A name declared twice with another signature is refused at
    its second declaration, naming both (the parser keeps both, and one of them would silently win)."""
    preds: dict[str, tuple[tuple[str, ...], ...]] = {}
    clash: set[str] = set()
    for p in domain.tree.predicates:
        name, signature = str(p.name).lower(), tuple(_tags(t) for t in p.terms)
        if name in preds and preds[name] != signature:
            clash.add(name)
        preds[name] = signature
    if clash:
        block = re.search(r"\(\s*:predicates\b", domain.text)
        begin = block.end() if block else 0
        stop = matching_paren(domain.text, block.start()) if block else len(domain.text)
        declarations = [(m.group(1), len(re.findall(r"\?[^\s()]+", m.group(2))), domain.line_at(m.start()))
                        for m in re.compile(r"\(\s*([^\s()?]+)([^()]*)\)").finditer(domain.text, begin, stop)]
        for k, (name, arity, line) in enumerate(declarations):
            first = next(((a, ln) for n, a, ln in declarations[:k] if n == name), None)
            if name in clash and first is not None:
                raise PlanningInputError(
                    f"predicate {name} is declared twice with different arguments: {first[0]} argument(s) at "
                    f"line {first[1]}, {arity} at line {line}; a predicate has one declaration", domain.file, line)
        raise PlanningInputError(f"predicate {sorted(clash)[0]} is declared twice with different arguments",
                                 domain.file, line_of(domain.text, r"\(\s*:predicates\b"))
    return preds


def _types(domain: Parsed) -> dict[str, str | None]:
    """``type -> parent``; a cycle in the hierarchy is refused at the line of its first type."""
    types = {str(t).lower(): (str(p).lower() if p else "object") for t, p in domain.tree.types.items()}
    types.setdefault("object", None)
    for start in types:
        path, t = [], start
        while t is not None and t not in path:
            path.append(t)
            t = types.get(t)
        if t is not None:
            cycle = path[path.index(t):] + [t]
            raise PlanningInputError(f"the type hierarchy has a cycle: {' - '.join(cycle)}", domain.file,
                                     line_of(domain.text, r"\(\s*:types\b"))
    return types


def _objects(domain: Parsed, problem: Parsed, types) -> dict[str, str]:
    """Domain constants then problem objects, each group in natural name order -> type."""
    objects: dict[str, str] = {}
    where: dict[str, Parsed] = {}
    groups = ((domain, domain.tree.constants, r":constants\b"), (problem, problem.tree.objects, r":objects\b"))
    for source, items, section in groups:
        start = re.search(section, source.text)
        offset = start.start() if start else 0
        for obj in sorted(items, key=lambda c: natural_key(str(c.name).lower())):
            name, obj_types = str(obj.name).lower(), _tags(obj)

            def refuse(message, source=source, name=name, offset=offset):
                # the object's line is looked up only here, for the message: one pass over the text
                raise PlanningInputError(message, source.file, line_of(source.text, name_pattern(name), offset))

            if len(obj_types) != 1:
                refuse(f"object {name} has several types {obj_types}")
            if obj_types[0] not in types:
                refuse(f"object {name} has undeclared type {obj_types[0]}")
            if name in objects and objects[name] != obj_types[0]:
                first = "a domain constant" if where[name] is domain else "an object"
                refuse(f"object {name} of type {obj_types[0]} clashes with {first} of type "
                       f"{objects[name]} of the same name")
            objects[name] = obj_types[0]
            where[name] = source
    return objects


def _schema(action, preds, objects, types, domain: Parsed, derived=frozenset()) -> Schema:
    aname = str(action.name).lower()
    ctx = _Context(domain.file, domain.text, f"action {aname}", r"\(\s*:action\s+" + re.escape(aname) + r"(?![\w-])")
    params: dict[str, tuple[str, ...]] = {}
    for v in action.parameters:
        var = "?" + str(v.name).lower()
        if var in params:
            ctx.fail(f"parameter {var} declared twice")
        for t in _tags(v):
            if t not in types:
                ctx.fail(f"parameter {var} has undeclared type {t}")
        params[var] = _tags(v)

    allowed = allowed_types(types)

    def atom(p):
        return _atom(p, preds, params, objects, allowed, ctx)

    def term(t):
        return _term(t, params, objects, ctx)

    reader = _reader(preds, objects, types, ctx)
    pre_pos, pre_neg, equal, unequal, condition = [], [], [], [], []
    for c in _conjuncts(action.precondition):
        if isinstance(c, Predicate):
            pre_pos.append(atom(c))
        elif isinstance(c, Not) and isinstance(c.argument, Predicate):
            pre_neg.append(atom(c.argument))
        elif isinstance(c, EqualTo):
            equal.append((term(c.left), term(c.right)))
        elif isinstance(c, Not) and isinstance(c.argument, EqualTo):
            unequal.append((term(c.argument.left), term(c.argument.right)))
        else:
            condition.append(reader.condition(c, params, "precondition"))
    effect = reader.effect(action.effect, params, derived=derived)
    return Schema(aname, tuple(params.items()), tuple(pre_pos), tuple(pre_neg), tuple(equal), tuple(unequal),
                  tuple(dict.fromkeys(effect["add"])), tuple(dict.fromkeys(effect["delete"])),
                  tuple(condition), tuple(effect["cond"]), effect["cost"])


def _reader(preds, objects, types, ctx) -> FormulaReader:
    allowed = allowed_types(types)
    return FormulaReader(lambda p, scope: _atom(p, preds, scope, objects, allowed, ctx),
                         lambda t, scope: _term(t, scope, objects, ctx), _tags, ctx, types)


def _axioms(domain: Parsed, preds, objects, types) -> tuple[Axiom, ...]:
    return read_axioms(getattr(domain.tree, "derived_predicates", ()) or (), preds, lambda name: _reader(
        preds, objects, types, _Context(domain.file, domain.text, f"derived predicate {name}",
                                        r"\(\s*:derived\s*\(\s*" + re.escape(name) + r"(?![\w-])")))


def _schemas(domain: Parsed, preds, objects, types, derived=frozenset()) -> tuple[Schema, ...]:
    order = _check_unique_action_names(domain)
    actions = sorted(domain.tree.actions, key=lambda a: (order.index(str(a.name).lower())
                                                         if str(a.name).lower() in order else len(order),
                                                         str(a.name).lower()))
    return tuple(_schema(a, preds, objects, types, domain, derived) for a in actions)


def _init(problem: Parsed, preds, objects, types, functions=None) -> frozenset:
    """The initial atoms; ``(= (f o ...) N)`` go into ``functions`` if given (else they are refused)."""
    ctx = _Context(problem.file, problem.text, "initial state", r":init\b")
    init, allowed = set(), allowed_types(types)
    for fact in problem.tree.init:
        if functions is not None and read_function_value(fact, lambda t: _term(t, {}, objects, ctx), ctx, functions):
            continue
        if not isinstance(fact, Predicate):
            ctx.fail(f"unsupported fact {fact} ({type(fact).__name__}); the initial state must be atoms")
        init.add(_atom(fact, preds, {}, objects, allowed, ctx))
    return frozenset(init)


def _goal(problem: Parsed, preds, objects, types) -> tuple[tuple, tuple]:
    """``(atoms, condition)``: the goal's atoms and its other conjuncts (lifted formulas)."""
    ctx = _Context(problem.file, problem.text, "goal", r":goal\b")
    goal, condition = [], []
    for f in (_reader(preds, objects, types, ctx).condition(c, {}, "goal") for c in _conjuncts(problem.tree.goal)):
        goal.append(f[1]) if f[0] == "atom" else condition.append(f)
    if not goal and not condition:
        ctx.fail("the goal is empty; jaxpne needs at least one sub-goal atom")
    return tuple(dict.fromkeys(goal)), tuple(dict.fromkeys(condition))


def load_lifted(domain_file: str | Path, problem_file: str | Path, progress=None) -> LiftedTask:
    """Parse and check a domain and problem; raise :class:`PlanningInputError` on bad input.

    Either file may be ``-`` (standard input), not both. ``progress(message)``, if given, is called
    as each phase starts (the CLI repeats the last one on stderr while a phase passes 2 s).
    """
    if str(domain_file) == "-" and str(problem_file) == "-":
        raise PlanningInputError("'-' (standard input) can stand for one of DOMAIN and PROBLEM, not both")
    progress = progress or (lambda message: None)
    progress(f"reading and parsing the domain {domain_file}")
    domain = parse_file(DomainParser, domain_file, "domain")
    progress(f"reading and parsing the problem {problem_file}")
    problem = parse_file(ProblemParser, problem_file, "problem")
    progress(f"checking the problem {problem_file} ({len(problem.text):,} characters)")
    if str(problem.tree.domain_name).lower() != str(domain.tree.name).lower():
        raise PlanningInputError(
            f"problem is for domain {problem.tree.domain_name}, but the domain file defines {domain.tree.name}",
            problem.file, line_of(problem.text, r":domain\b"))
    types = _types(domain)
    preds = _predicates(domain)
    _check_parameter_lists(domain)
    objects = _objects(domain, problem, types)
    axioms, functions = _axioms(domain, preds, objects, types), {} if declared_functions(domain.tree) else None
    goal, goal_condition = _goal(problem, preds, objects, types)
    return LiftedTask(
        domain_name=str(domain.tree.name).lower(), problem_name=str(problem.tree.name).lower(), types=types,
        predicates=preds, objects=objects,
        schemas=_schemas(domain, preds, objects, types, frozenset(a.head[0] for a in axioms)),
        init=_init(problem, preds, objects, types, functions), goal=goal, goal_condition=goal_condition,
        axioms=axioms, functions=functions or {},
        use_costs=uses_costs(problem.tree, _Context(problem.file, problem.text, "metric", r":metric\b")),
        domain_file=domain.file, problem_file=problem.file,
        notes=tuple(f"{p.file}: uses {r} without declaring it; jaxpne accepted it as declared"
                    for p in (domain, problem) for r in p.declared_for_user))

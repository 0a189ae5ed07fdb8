"""PDDL -> a checked, lifted STRIPS task, on the maintained ``pddl`` parser library.

Step one of PDDL -> grounding -> task -> search. :mod:`jaxpne.pddl_parse` reads and parses (with the
``pddl`` 0.5.1 workarounds of :mod:`jaxpne.pddl_compat`); this module checks what the parser lets
through (undeclared predicates, wrong arity, wrong types, undeclared objects, duplicate names,
unsupported constructs) and reduces the domain to what the grounder needs: for every action schema
its typed parameters, positive / negative precondition atoms, (in)equalities, add and delete effects.

Supported: ``:strips``, ``:typing`` (type hierarchies, ``either``), ``:negative-preconditions``,
domain constants, ``:equality`` as ``(= ?x ?y)`` / ``(not (= ?x ?y))`` in preconditions.
Refused with an error naming the file, the line, the action and the construct: everything in the
table of :mod:`jaxpne.pddl_constructs` (conditional effects, quantifiers, disjunctions, numeric
fluents and costs, durative actions, derived predicates, ...) and negative or non-atomic goals.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from pddl.logic.base import And, Not
from pddl.logic.functions import EqualTo as FunctionEqualTo
from pddl.logic.functions import NumericFunction, NumericValue
from pddl.logic.predicates import EqualTo, Predicate
from pddl.logic.terms import Variable
from pddl.parser.domain import DomainParser
from pddl.parser.problem import ProblemParser

from jaxpne.errors import PlanningInputError
from jaxpne.pddl_constructs import SUPPORTED_REQUIREMENTS
from jaxpne.pddl_formulas import FormulaReader, declared_functions, uses_costs
from jaxpne.pddl_parse import Parsed, line_of, name_pattern, parse_file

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
    # beyond STRIPS (empty for a STRIPS schema): the precondition's conjuncts that are not literals
    # (lifted formulas of jaxpne.pddl_formulas), the conditional effects and the cost term
    # (None: no cost given, a number, or (function, term, ...)).
    condition: tuple = ()
    cond_effects: tuple = ()
    cost: object = None


@dataclass(frozen=True)
class Axiom:
    """One derived-predicate rule: ``head`` (an atom over ``params``) holds when ``body`` does."""

    head: Atom
    params: tuple[tuple[str, tuple[str, ...]], ...]
    body: tuple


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
    # beyond STRIPS (empty for a STRIPS task): the goal's conjuncts that are not atoms, the
    # derived-predicate rules, the static function values of the initial state, and whether the
    # metric minimizes total-cost (then the schemas' costs count; else every action costs 1)
    goal_condition: tuple = ()
    axioms: tuple = ()
    functions: dict = field(default_factory=dict)
    use_costs: bool = False

    @property
    def derived_predicates(self) -> frozenset[str]:
        return frozenset(a.head[0] for a in self.axioms)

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


def _tags(term) -> tuple[str, ...]:
    return tuple(sorted(str(t).lower() for t in term.type_tags)) or ("object",)


def _check_unique_action_names(domain: Parsed) -> list[str]:
    """Action names in declaration order; two schemas with one name are refused (the parser keeps both)."""
    seen: dict[str, int] = {}
    for m in re.finditer(r"\(\s*:action\s+([^\s()]+)", domain.text):
        name, line = m.group(1), domain.text.count("\n", 0, m.start()) + 1
        if name in seen:
            raise PlanningInputError(f"action {name} is defined twice (first at line {seen[name]}); "
                                     "action names must be unique", domain.file, line)
        seen[name] = line
    return list(seen)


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
            line = line_of(source.text, name_pattern(name), offset)
            if len(obj_types) != 1:
                raise PlanningInputError(f"object {name} has several types {obj_types}", source.file, line)
            if obj_types[0] not in types:
                raise PlanningInputError(f"object {name} has undeclared type {obj_types[0]}", source.file, line)
            if name in objects and objects[name] != obj_types[0]:
                first = "a domain constant" if where[name] is domain else "an object"
                raise PlanningInputError(f"object {name} of type {obj_types[0]} clashes with {first} of type "
                                         f"{objects[name]} of the same name", source.file, line)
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

    def subtypes(t):
        return subtypes_of(types, t)

    def atom(p):
        return _atom(p, preds, params, objects, subtypes, ctx)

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
    effect = reader.effect(action.effect, params)
    for a in effect["add"] + effect["delete"] + [a for e in effect["cond"] for a in e.add + e.delete]:
        if a[0] in derived:
            ctx.fail(f"an effect on the derived predicate {a[0]}; derived predicates are only derived")
    return Schema(aname, tuple(params.items()), tuple(pre_pos), tuple(pre_neg), tuple(equal), tuple(unequal),
                  tuple(dict.fromkeys(effect["add"])), tuple(dict.fromkeys(effect["delete"])),
                  tuple(condition), tuple(effect["cond"]), effect["cost"])


def _reader(preds, objects, types, ctx) -> FormulaReader:
    def atom(p, scope):
        return _atom(p, preds, scope, objects, lambda t: subtypes_of(types, t), ctx)

    def term(t, scope):
        return _term(t, scope, objects, ctx)

    return FormulaReader(atom, term, _tags, ctx, types)


def _axioms(domain: Parsed, preds, objects, types) -> tuple[Axiom, ...]:
    """The ``(:derived ...)`` rules, in a deterministic order (the library keeps a set)."""
    out = []
    for d in sorted(getattr(domain.tree, "derived_predicates", ()) or (), key=lambda d: str(d)):
        name = str(d.predicate.name).lower()
        ctx = _Context(domain.file, domain.text, f"derived predicate {name}",
                       r"\(\s*:derived\s*\(\s*" + re.escape(name) + r"(?![\w-])")
        if name not in preds:
            ctx.fail(f"undeclared predicate {name}")
        declared = preds[name]
        if len(d.predicate.terms) != len(declared):
            ctx.fail(f"predicate {name} takes {len(declared)} argument(s), got {len(d.predicate.terms)}")
        params: dict[str, tuple[str, ...]] = {}
        for t, decl in zip(d.predicate.terms, declared):
            if not isinstance(t, Variable):
                ctx.fail(f"the head of a derived predicate takes variables, got {t}")
            var = "?" + str(t.name).lower()
            if var in params:
                ctx.fail(f"variable {var} repeated in the head")
            params[var] = decl
        head = (name, *params)
        body = _reader(preds, objects, types, ctx).condition(d.condition, params, "derived predicate")
        out.append(Axiom(head, tuple(params.items()), body))
    return tuple(out)


def _schemas(domain: Parsed, preds, objects, types, derived=frozenset()) -> tuple[Schema, ...]:
    order = _check_unique_action_names(domain)
    actions = sorted(domain.tree.actions, key=lambda a: (order.index(str(a.name).lower())
                                                         if str(a.name).lower() in order else len(order),
                                                         str(a.name).lower()))
    return tuple(_schema(a, preds, objects, types, domain, derived) for a in actions)


def _init(problem: Parsed, preds, objects, types, functions=None) -> frozenset:
    """The initial atoms; ``(= (f o ...) N)`` facts go into ``functions`` (``(f, o, ...) -> N``) when
    given (the domain declares functions), else they are refused."""
    ctx = _Context(problem.file, problem.text, "initial state", r":init\b")
    init = set()
    for fact in problem.tree.init:
        if functions is not None and isinstance(fact, FunctionEqualTo):
            f, value = fact.operands
            if not isinstance(f, NumericFunction) or not isinstance(value, NumericValue):
                ctx.fail(f"unsupported fact {fact}; a function value is (= (f o ...) N)")
            key = (str(f.name).lower(), *(_term(t, {}, objects, ctx) for t in f.terms))
            functions[key] = float(value.value)
            continue
        if not isinstance(fact, Predicate):
            ctx.fail(f"unsupported fact {fact} ({type(fact).__name__}); the initial state must be atoms")
        init.add(_atom(fact, preds, {}, objects, lambda t: subtypes_of(types, t), ctx))
    return frozenset(init)


def _goal(problem: Parsed, preds, objects, types) -> tuple[tuple, tuple]:
    """``(atoms, condition)``: the goal's atoms and its other conjuncts (lifted formulas)."""
    ctx = _Context(problem.file, problem.text, "goal", r":goal\b")
    reader = _reader(preds, objects, types, ctx)
    goal, condition = [], []
    for c in _conjuncts(problem.tree.goal):
        if isinstance(c, Predicate):
            goal.append(_atom(c, preds, {}, objects, lambda t: subtypes_of(types, t), ctx))
        else:
            condition.append(reader.condition(c, {}, "goal"))
    if not goal and not condition:
        ctx.fail("the goal is empty; jaxpne needs at least one sub-goal atom")
    return tuple(dict.fromkeys(goal)), tuple(dict.fromkeys(condition))


def load_lifted(domain_file: str | Path, problem_file: str | Path) -> LiftedTask:
    """Parse and check a domain and problem; raise :class:`PlanningInputError` on bad input.

    Either file may be ``-`` (standard input), not both.
    """
    if str(domain_file) == "-" and str(problem_file) == "-":
        raise PlanningInputError("'-' (standard input) can stand for one of DOMAIN and PROBLEM, not both")
    domain = parse_file(DomainParser, domain_file, "domain")
    problem = parse_file(ProblemParser, problem_file, "problem")
    if str(problem.tree.domain_name).lower() != str(domain.tree.name).lower():
        raise PlanningInputError(
            f"problem is for domain {problem.tree.domain_name}, but the domain file defines {domain.tree.name}",
            problem.file, line_of(problem.text, r":domain\b"))
    types = _types(domain)
    preds = {str(p.name).lower(): tuple(_tags(t) for t in p.terms) for p in domain.tree.predicates}
    objects = _objects(domain, problem, types)
    axioms = _axioms(domain, preds, objects, types)
    functions = {} if declared_functions(domain.tree) is not None else None
    goal, goal_condition = _goal(problem, preds, objects, types)
    return LiftedTask(
        domain_name=str(domain.tree.name).lower(), problem_name=str(problem.tree.name).lower(), types=types,
        predicates=preds, objects=objects,
        schemas=_schemas(domain, preds, objects, types, frozenset(a.head[0] for a in axioms)),
        init=_init(problem, preds, objects, types, functions), goal=goal,
        goal_condition=goal_condition, axioms=axioms, functions=functions or {}, use_costs=uses_costs(problem.tree, _Context(problem.file, problem.text, "metric", r":metric\b")),
        domain_file=domain.file, problem_file=problem.file,
        notes=tuple(f"{p.file}: uses {r} without declaring it; jaxpne accepted it as declared"
                    for p in (domain, problem) for r in p.declared_for_user))

"""Lifted ADL formulas and effects as plain tuples, converted from the ``pddl`` library's classes.

The front end (:mod:`jaxpne.pddl.frontend`) keeps the STRIPS part of a schema as atom lists and hands
every other condition here; the grounder (:mod:`jaxpne.pddl.ground_formulas`) instantiates them. A
formula is one of::

    ("atom", (pred, term, ...))   ("eq", term, term)   ("not", f)
    ("and", (f, ...))   ("or", (f, ...))   ("forall", params, f)   ("exists", params, f)

with ``params = (("?v", (type, ...)), ...)``. ``imply`` becomes ``or`` of the negated premise, as in
every normal form of PDDL (Fast Downward's translator reads it so too).
"""

from __future__ import annotations

from dataclasses import dataclass

from pddl.logic.base import And, ExistsCondition, ForallCondition, Imply, Not, Or
from pddl.logic.effects import Forall, When
from pddl.logic.functions import EqualTo as FunctionEqualTo
from pddl.logic.functions import Increase, NumericFunction, NumericValue
from pddl.logic.predicates import EqualTo, Predicate
from pddl.logic.terms import Variable

from jaxpne.pddl.constructs import NUMERIC_BEYOND_COSTS, formula_construct

TRUE = ("and", ())


@dataclass(frozen=True)
class CondEffect:
    """One conditional effect of a schema: for every binding of ``params`` (beyond the schema's
    own), when ``condition`` holds in the state before the action, ``add`` and ``delete`` apply."""

    params: tuple[tuple[str, tuple[str, ...]], ...]
    condition: tuple
    add: tuple
    delete: tuple


@dataclass(frozen=True)
class Axiom:
    """One derived-predicate rule: ``head`` (an atom over ``params``) holds when ``body`` does."""

    head: tuple
    params: tuple[tuple[str, tuple[str, ...]], ...]
    body: tuple


def read_axioms(derived, preds, reader_for) -> tuple[Axiom, ...]:
    """The ``(:derived ...)`` rules (``pddl`` ``DerivedPredicate`` objects) in a deterministic order
    (the library keeps a set); ``reader_for(name)``: the :class:`FormulaReader` of the rule's body."""
    out = []
    for d in sorted(derived, key=str):
        name = str(d.predicate.name).lower()
        reader = reader_for(name)
        if name not in preds:
            reader.ctx.fail(f"undeclared predicate {name}")
        declared = preds[name]
        if len(d.predicate.terms) != len(declared):
            reader.ctx.fail(f"predicate {name} takes {len(declared)} argument(s), got {len(d.predicate.terms)}")
        params: dict[str, tuple[str, ...]] = {}
        for t, decl in zip(d.predicate.terms, declared):
            var = "?" + str(t.name).lower()
            if not isinstance(t, Variable) or var in params:
                reader.ctx.fail(f"the head of a derived predicate takes distinct variables, got {t}")
            params[var] = decl
        body = reader.condition(d.condition, params, "derived predicate")
        out.append(Axiom((name, *params), tuple(params.items()), body))
    return tuple(out)


def variables_of(params, tags) -> tuple[tuple[str, tuple[str, ...]], ...]:
    """``((?v, types), ...)`` of a quantifier's variables, in name order (the library keeps a set)."""
    return tuple(sorted(("?" + str(v.name).lower(), tags(v)) for v in params))


class FormulaReader:
    """Converts one schema's (or goal's, or axiom's) formulas; ``atom(p, scope)`` / ``term(t, scope)``
    check and convert a predicate / a term against the variables in scope; ``ctx.fail`` reports."""

    def __init__(self, atom, term, tags, ctx, types):
        self.atom, self.term, self.tags, self.ctx, self.types = atom, term, tags, ctx, types

    def _scoped(self, params, scope):
        inner = dict(scope)
        for var, types in params:
            for t in types:
                if t not in self.types:
                    self.ctx.fail(f"quantified variable {var} has undeclared type {t}")
            inner[var] = types
        return inner

    def condition(self, f, scope, where: str) -> tuple:
        if f is None:
            return TRUE
        if isinstance(f, Predicate):
            return ("atom", self.atom(f, scope))
        if isinstance(f, EqualTo):
            return ("eq", self.term(f.left, scope), self.term(f.right, scope))
        if isinstance(f, Not):
            return ("not", self.condition(f.argument, scope, where))
        if isinstance(f, And):
            return ("and", tuple(self.condition(op, scope, where) for op in f.operands))
        if isinstance(f, Or):
            return ("or", tuple(self.condition(op, scope, where) for op in f.operands))
        if isinstance(f, Imply):
            *premises, conclusion = f.operands
            return ("or", tuple(("not", self.condition(p, scope, where)) for p in premises)
                    + (self.condition(conclusion, scope, where),))
        if isinstance(f, (ForallCondition, ExistsCondition)):
            params = variables_of(f.variables, self.tags)
            kind = "forall" if isinstance(f, ForallCondition) else "exists"
            return (kind, params, self.condition(f.condition, self._scoped(params, scope), where))
        entry = formula_construct(f)
        if entry is not None:
            self.ctx.fail(f"unsupported construct in {where}: {entry.what}", entry.keyword)
        self.ctx.fail(f"unsupported construct in {where}: {f} ({type(f).__name__})")

    def effect(self, f, scope, params=(), condition=TRUE, out=None, derived=frozenset()):
        """Flatten an effect into ``{add, delete, cond, cost}``: the unconditional literals, the
        conditional ones (``forall`` / ``when``, nested ones conjoined) and the cost term (``None``,
        a number, or ``(function, term, ...)``). An effect on a ``derived`` predicate is refused."""
        out = out if out is not None else {"add": [], "delete": [], "cond": [], "cost": None, "derived": derived}
        conditional = bool(params) or condition != TRUE
        if f is None:
            return out
        if isinstance(f, And):
            for op in f.operands:
                self.effect(op, scope, params, condition, out)
        elif isinstance(f, Forall):
            more = variables_of(f.variables, self.tags)
            self.effect(f.effect, self._scoped(more, scope), params + more, condition, out)
        elif isinstance(f, When):
            cond = self.condition(f.condition, scope, "effect condition")
            joined = cond if condition == TRUE else ("and", (condition, cond))
            self.effect(f.effect, scope, params, joined, out)
        elif isinstance(f, (Predicate, Not)):
            negative = isinstance(f, Not)
            inner = f.argument if negative else f
            if not isinstance(inner, Predicate):
                self.ctx.fail(f"unsupported construct in effect: {f}; an effect literal is an atom or its negation")
            a = self.atom(inner, scope)
            if a[0] in out["derived"]:
                self.ctx.fail(f"an effect on the derived predicate {a[0]}; derived predicates are only derived")
            if conditional:
                out["cond"].append(CondEffect(params, condition, () if negative else (a,), (a,) if negative else ()))
            else:
                out["delete" if negative else "add"].append(a)
        elif isinstance(f, Increase):
            if conditional:
                self.ctx.fail("a cost inside a conditional effect: jaxpne reads action costs as "
                              "(increase (total-cost) ...) in the action's plain effect", "increase")
            out["cost"] = self.cost(f, scope)
        else:
            entry = formula_construct(f)
            what = entry.what if entry is not None else f"{f} ({type(f).__name__})"
            self.ctx.fail(f"unsupported construct in effect: {what}", entry.keyword if entry else None)
        return out

    def cost(self, f: Increase, scope):
        target, amount = f.operands
        if not (isinstance(target, NumericFunction) and str(target.name).lower() == "total-cost"
                and not target.terms):
            self.ctx.fail(f"unsupported numeric effect {f}: {NUMERIC_BEYOND_COSTS}", "increase")
        if isinstance(amount, NumericValue):
            value = float(amount.value)
            if not value >= 0 or value == float("inf"):
                self.ctx.fail(f"action cost {amount} must be a finite number >= 0", "increase")
            return value
        if isinstance(amount, NumericFunction):
            return (str(amount.name).lower(), *(self.term(t, scope) for t in amount.terms))
        self.ctx.fail(f"unsupported action cost {amount}: {NUMERIC_BEYOND_COSTS}", "increase")


def read_function_value(fact, term, ctx, functions: dict) -> bool:
    """Whether ``fact`` of the initial state is ``(= (f o ...) N)``; then ``functions[(f, o, ...)] = N``
    (``term`` converts an object)."""
    if not isinstance(fact, FunctionEqualTo):
        return False
    f, value = fact.operands
    if not isinstance(f, NumericFunction) or not isinstance(value, NumericValue):
        ctx.fail(f"unsupported fact {fact}; a function value is (= (f o ...) N)")
    functions[(str(f.name).lower(), *(term(t) for t in f.terms))] = float(value.value)
    return True


def declared_functions(domain_tree) -> set[str] | None:
    """Declared function names (``None`` without a ``:functions`` block); each is ``total-cost`` or a
    static cost table, which the effects' costs check where they read one."""
    declared = getattr(domain_tree, "functions", None)
    if not declared:
        return None
    return {str(f.name).lower() for f in declared}


def uses_costs(problem_tree, ctx) -> bool:
    """Whether the metric is ``(minimize (total-cost))`` (another metric is refused through ``ctx``)."""
    metric = getattr(problem_tree, "metric", None)
    if metric is None:
        return False
    expr = metric.expression
    if (metric.optimization != "minimize" or not isinstance(expr, NumericFunction)
            or str(expr.name).lower() != "total-cost"):
        ctx.fail(f"unsupported metric {metric}; jaxpne minimizes (total-cost) only")
    return True

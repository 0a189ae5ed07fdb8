"""Grounding: a checked lifted task -> the bit-array :class:`~jaxpne.core.task.Task`.

Step two of PDDL -> grounding -> task -> search:

1. Predicates that no action changes are *static*: their atoms are decided once from the initial
   state and compiled away (they never enter the state bits).
2. Relaxed reachability (delete effects and negative preconditions ignored) gives the atoms that can
   ever become true; only actions whose positive preconditions are all relaxed-reachable are kept.
   This keeps IPC problems small (e.g. logistics grounds only trucks that drive inside their city).
3. A negative precondition on an atom that can never be true is dropped (it always holds); one on a
   static atom is decided at grounding time.

Order is deterministic: atoms sorted by predicate then object order, ground actions by schema
declaration order then the objects bound to its parameters (object order = natural sort of names).
"""

from __future__ import annotations

from itertools import product
from math import prod
from operator import itemgetter
from pathlib import Path


from jaxpne.core import bits
from jaxpne.pddl import grounding_adl as adl
from jaxpne.core.errors import UnsolvableError
from jaxpne.core.limits import DEFAULT_MAX_GROUND_ACTIONS, GroundActionBudget, ground_action_bound
from jaxpne.pddl.frontend import LiftedTask, Schema, load_lifted, natural_key
from jaxpne.core.task import Task


def load_task(domain_file: str | Path, problem_file: str | Path) -> Task:
    """Parse, check and ground a PDDL domain and problem into a :class:`Task`."""
    return ground(load_lifted(domain_file, problem_file))


def atom_name(atom: tuple) -> str:
    return "(" + " ".join(atom) + ")"


def _is_variable(term: str) -> bool:
    return term.startswith("?")


def atom_template(atom: tuple, index: dict[str, int]):
    """A schema atom as a function of a binding's value tuple (``index``: parameter -> position in
    it): ``template(values)`` is the ground atom. A plain closure, specialised to the common
    all-variable arities: it runs once per atom of every ground action."""
    predicate = atom[0]
    terms = tuple((index[t], None) if _is_variable(t) else (None, t) for t in atom[1:])
    if any(i is None for i, _ in terms):
        return lambda values: (predicate, *(values[i] if i is not None else c for i, c in terms))
    positions = [i for i, _ in terms]
    if not positions:
        return lambda values: (predicate,)
    if len(positions) == 1:
        i = positions[0]
        return lambda values: (predicate, values[i])
    if len(positions) == 2:
        i, j = positions
        return lambda values: (predicate, values[i], values[j])
    get = itemgetter(*positions)
    return lambda values: (predicate, *get(values))


class _JoinStep:
    """One precondition matched in a join: the fact set it reads, the positions whose values are
    known when it is reached (constants and variables bound by earlier steps), the variables it binds
    (position, variable; first occurrence) and the positions that repeat a variable it binds."""

    __slots__ = ("predicate", "source", "positions", "known", "binds", "repeats", "checks")

    def __init__(self, atom: tuple, source: int, bound: set[int], index: dict[str, int], checks: list):
        self.predicate, self.source = atom[0], source
        self.positions, self.known, self.binds, self.repeats = [], [], [], []
        first: dict[int, int] = {}
        for j, term in enumerate(atom[1:]):
            if not _is_variable(term):
                self.positions.append(j)
                self.known.append((None, term))
            elif index[term] in bound:
                self.positions.append(j)
                self.known.append((index[term], None))
            elif index[term] in first:
                self.repeats.append((j, first[index[term]]))
            else:
                first[index[term]] = j
                self.binds.append((j, index[term]))
        self.positions = tuple(self.positions)
        self.checks = checks  # (in)equalities whose last variable this step binds


class _SchemaBinder:
    """Enumerates parameter bindings of one schema whose positive preconditions hold in a fact set.

    A binding is the tuple of the parameters' objects (in ``params`` order). The join order of each
    call pattern (which precondition reads which fact set) is planned once: most-bound precondition
    first (fewest candidate facts, earliest failure), each (in)equality checked at the step that
    binds its last variable, the parameters no precondition binds enumerated over their domains.
    """

    def __init__(self, schema: Schema, lifted: LiftedTask):
        self.schema = schema
        self.params = [v for v, _ in schema.params]
        self.index = {v: i for i, v in enumerate(self.params)}
        self.domain = [lifted.objects_of(types) for _, types in schema.params]
        self.domain_sets = [set(objs) for objs in self.domain]
        self.constraints = [(self._term(a), self._term(b), want)
                            for pairs, want in ((schema.equal, True), (schema.unequal, False)) for a, b in pairs]
        self._plans: dict[tuple[int, ...], tuple] = {}

    def _term(self, term: str):
        """``(parameter index, None)`` for a variable, ``(None, object)`` for a constant."""
        return (self.index[term], None) if _is_variable(term) else (None, term)

    def template(self, atom: tuple):
        """:func:`atom_template` of one of this schema's atoms."""
        return atom_template(atom, self.index)

    def _plan(self, sources: tuple[int, ...]):
        """The join of the preconditions read from ``sources`` (one fact-set number per precondition):
        ``(constant checks, steps, free parameters, checks left for the free parameters)``."""
        plan = self._plans.get(sources)
        if plan is not None:
            return plan
        pre = list(zip(self.schema.pre_pos, sources))
        bound: set[int] = set()
        pending = list(self.constraints)

        def ready(c):
            return all(i is None or i in bound for i in (c[0][0], c[1][0]))

        constant = [c for c in pending if ready(c)]
        pending = [c for c in pending if not ready(c)]
        steps = []
        while pre:
            # most-bound first; ties to the earliest precondition
            best = max(range(len(pre)), key=lambda k: sum(
                1 for t in pre[k][0][1:] if not _is_variable(t) or self.index[t] in bound))
            atom, source = pre.pop(best)
            before = set(bound)
            bound |= {self.index[t] for t in atom[1:] if _is_variable(t)}
            checks = [c for c in pending if ready(c)]
            pending = [c for c in pending if not ready(c)]
            steps.append(_JoinStep(atom, source, before, self.index, checks))
        free = [i for i in range(len(self.params)) if i not in bound]
        plan = (constant, steps, free, pending)
        self._plans[sources] = plan
        return plan

    @staticmethod
    def _holds(checks, values) -> bool:
        for (i, a), (j, b), want in checks:
            if ((values[i] if i is not None else a) == (values[j] if j is not None else b)) != want:
                return False
        return True

    def count(self, facts, new=None, old=None) -> int:
        """How many bindings :meth:`bindings` would yield, without building them: a free parameter
        block (no (in)equality on it) counts as the product of its domains, unenumerated."""
        return sum(self.bindings(facts, new, old, count_only=True))

    def bindings(self, facts: "_Facts", new: "_Facts | None" = None, old: "_Facts | None" = None, count_only: bool = False):
        """Yield every type-correct binding (tuple of objects) satisfying ``pre_pos`` in ``facts``.

        With ``new`` (the facts first reached in the last round) and ``old`` (those reached before
        it, ``facts`` = both): only the bindings that use a new fact (semi-naive evaluation). The
        first new one is precondition ``i``: the ones before it take old facts, the ones after it any.
        So each binding is found in exactly one round of the fixpoint, never again in a later one.
        ``count_only``: yield the number of bindings of each block instead of the bindings.
        """
        pre = self.schema.pre_pos
        if new is None:
            yield from self._join(self._plan((0,) * len(pre)), (facts,), count_only)
            return
        for i in range(len(pre)):
            if pre[i][0] in new:
                sources = (2,) * i + (1,) + (0,) * (len(pre) - i - 1)
                yield from self._join(self._plan(sources), (facts, new, old), count_only)

    def _join(self, plan, fact_sets, count_only: bool):
        constant, steps, free, left = plan
        values: list = [None] * len(self.params)
        if not self._holds(constant, values):
            return
        domain, domain_sets = self.domain, self.domain_sets

        def extend(k):
            if k == len(steps):
                if count_only and not left:
                    yield prod(len(domain[i]) for i in free)
                    return
                if not free:
                    if self._holds(left, values):
                        yield 1 if count_only else tuple(values)
                    return
                for combo in product(*(domain[i] for i in free)):
                    for i, v in zip(free, combo):
                        values[i] = v
                    if self._holds(left, values):
                        yield 1 if count_only else tuple(values)
                return
            step = steps[k]
            key = tuple(values[i] if i is not None else c for i, c in step.known)
            for args in fact_sets[step.source].matching(step.predicate, step.positions, key):
                ok = True
                for j, i in step.binds:
                    value = args[j]
                    if value not in domain_sets[i]:
                        ok = False
                        break
                    values[i] = value
                if ok:
                    for j, first in step.repeats:
                        if args[j] != args[first]:
                            ok = False
                            break
                if ok and self._holds(step.checks, values):
                    yield from extend(k + 1)

        yield from extend(0)


class _Facts:
    """Ground facts by predicate, with hash lookups by the values at some argument positions.

    A precondition whose arguments are partly bound (by constants or by earlier matches) looks up
    only the facts that agree there, as a hash join does, instead of scanning every fact of its
    predicate: that scan made grounding quadratic in the facts (logistics98 prob10: 12 s of 16 s in
    the join). Each (predicate, positions) table is built on first use, once per fact set.
    """

    def __init__(self, facts):
        # In no particular order: the order bindings are found in reaches no output (atoms and actions
        # are sorted by object rank below), and sorting here by natural name keys was a third of grounding.
        self.by_predicate: dict[str, list[tuple]] = {}
        for f in facts:
            self.by_predicate.setdefault(f[0], []).append(f[1:])
        self._tables: dict[tuple, dict[tuple, list[tuple]]] = {}

    def __contains__(self, predicate: str) -> bool:
        return predicate in self.by_predicate

    def matching(self, predicate: str, positions: tuple[int, ...], values: tuple[str, ...]) -> list[tuple]:
        """The argument tuples of ``predicate``'s facts with ``values`` at ``positions``."""
        if not positions:
            return self.by_predicate.get(predicate, ())
        table = self._tables.get((predicate, positions))
        if table is None:
            table = {}
            for args in self.by_predicate.get(predicate, ()):
                if len(args) > positions[-1]:
                    table.setdefault(tuple(args[i] for i in positions), []).append(args)
            self._tables[(predicate, positions)] = table
        return table.get(values, ())


def ground(lifted: LiftedTask, progress=None, max_ground_actions: int | None = DEFAULT_MAX_GROUND_ACTIONS) -> Task:
    """Ground ``lifted`` to reachable actions; see the module docstring for the rules.

    ``progress(message)``, if given, is called after every round of the reachability fixpoint and
    every schema of the final pass (the CLI prints it for long groundings). More than
    ``max_ground_actions`` bindings found by the fixpoint (``None``: no limit) refuse the task with
    :class:`~jaxpne.core.errors.PlanningInputError` before they are stored (:class:`GroundActionBudget`).
    """
    fluent_preds = {a[0] for s in lifted.schemas for a in s.add + s.delete}
    fluent_preds |= adl.fluent_predicates(lifted)
    static_true = {f for f in lifted.init if f[0] not in fluent_preds}
    binders = [_SchemaBinder(s, lifted) for s in lifted.schemas]
    # conditional effects and derived predicates reach atoms too (their bindings make no actions)
    reach_only = [_SchemaBinder(s, lifted) for s in adl.reachability_schemas(lifted)]
    # The lifted bound is cheap and usually far above the real count. Only where it exceeds the
    # limit does each round count its bindings (without building them) before it builds them.
    bound = sum(ground_action_bound(lifted).values())
    budget = (GroundActionBudget(lifted, max_ground_actions, bound)
              if max_ground_actions is not None and bound > max_ground_actions else None)

    # Relaxed reachability to a fixpoint, semi-naive: each round enumerates only the bindings that
    # use an atom first reached in the round before, so every binding is enumerated once in all.
    # Together the rounds' bindings are every binding over the final atom set, which is exactly
    # what the action pass below needs.
    reachable = set(lifted.init)
    add_templates = [[binder.template(a) for a in binder.schema.add] for binder in binders + reach_only]
    facts, new_facts, old_facts = _Facts(reachable), None, None
    found_bindings = [[] for _ in binders]
    while True:
        new = set()
        if progress is not None:
            progress(f"relaxed reachability: {len(reachable):,} atoms reachable, "
                     f"{sum(map(len, found_bindings)):,} ground actions so far")
        if budget is not None:
            for binder in binders:
                budget.take(binder.schema.name, binder.count(facts, new_facts, old_facts))
        for binder, found, adds in zip(binders + reach_only, found_bindings + [[] for _ in reach_only],
                                       add_templates):
            for values in binder.bindings(facts, new_facts, old_facts):
                found.append(values)  # a tuple: a third of a dict's memory
                for template in adds:
                    g = template(values)
                    if g not in reachable:
                        new.add(g)
        if not new:
            break
        reachable |= new
        old_facts, new_facts, facts = facts, _Facts(new), _Facts(reachable)

    fluent_atoms = {a for a in reachable if a[0] in fluent_preds}
    if adl.is_adl(lifted):
        return adl.ground_adl(lifted, binders, found_bindings, fluent_preds, static_true, reachable, progress)
    unreachable_goals = [g for g in lifted.goal if g not in reachable]
    if unreachable_goals:
        raise UnsolvableError(
            f"{lifted.problem_file}: goal atom(s) {', '.join(atom_name(g) for g in unreachable_goals)} "
            "can never become true (not even when delete effects are ignored): the task has no plan")

    object_rank = {o: i for i, o in enumerate(lifted.objects)}
    pred_rank = {p: i for i, p in enumerate(sorted(lifted.predicates, key=natural_key))}
    atoms = sorted(fluent_atoms | set(lifted.goal), key=lambda a: (pred_rank[a[0]], *map(object_rank.__getitem__, a[1:])))
    atom_index = {a: i for i, a in enumerate(atoms)}
    words = bits.num_words(len(atoms))

    names, schemas, args, rows = [], [], [], []
    for binder, bindings in zip(binders, found_bindings):
        schema = binder.schema
        # static positive preconditions hold (they bound the binding from init)
        pos_fluent = [binder.template(a) for a in schema.pre_pos if a[0] in fluent_preds]
        neg_static = [binder.template(a) for a in schema.pre_neg if a[0] not in fluent_preds]
        neg = [binder.template(a) for a in schema.pre_neg]
        adds = [binder.template(a) for a in schema.add]
        deletes = [binder.template(a) for a in schema.delete]
        found = []
        for values in bindings:
            if any(t(values) in static_true for t in neg_static):
                continue  # a static atom the action requires false is true
            found.append(values)
            rows.append((
                [atom_index[a] for a in (t(values) for t in pos_fluent) if a in atom_index],
                [atom_index[a] for a in (t(values) for t in neg) if a in atom_index],
                [atom_index[t(values)] for t in adds],
                [atom_index[a] for a in (t(values) for t in deletes) if a in atom_index],
            ))
        order = sorted(range(len(found)), key=lambda i: tuple(map(object_rank.__getitem__, found[i])))
        base = len(rows) - len(found)
        rows[base:] = [rows[base + i] for i in order]
        for i in order:
            names.append(atom_name((schema.name, *found[i])))
            schemas.append(schema.name)
            args.append(found[i])
        if progress is not None:
            progress(f"schema {schema.name}: {len(found):,} ground actions ({len(rows):,} so far)")

    if progress is not None:
        progress(f"packing the ground task: {len(atoms):,} atoms, {len(rows):,} ground actions")

    def matrix(k):  # index sets; the Task packs them into uint32[A, W] only when a search needs that
        return bits.RowSets.from_lists([r[k] for r in rows], words)

    return Task(
        name=lifted.problem_name,
        atoms=tuple(atom_name(a) for a in atoms),
        action_names=tuple(names),
        action_schemas=tuple(schemas),
        action_args=tuple(args),
        pre_pos=matrix(0), pre_neg=matrix(1), add=matrix(2), delete=matrix(3),
        init=bits.RowSets.from_lists([[atom_index[a] for a in lifted.init if a in atom_index]], words).dense()[0],
        goal=bits.RowSets.from_lists([[atom_index[a] for a in lifted.goal]], words).dense()[0],
        domain_file=lifted.domain_file,
        problem_file=lifted.problem_file,
        notes=lifted.notes,
    )

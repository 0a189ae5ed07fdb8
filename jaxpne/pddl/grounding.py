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


def _substitute(atom: tuple, binding: dict[str, str]) -> tuple:
    return (atom[0], *(binding.get(t, t) for t in atom[1:]))


class _SchemaBinder:
    """Enumerates parameter bindings of one schema whose positive preconditions hold in a fact set."""

    def __init__(self, schema: Schema, lifted: LiftedTask):
        self.schema = schema
        self.params = [v for v, _ in schema.params]
        self.domain = {v: lifted.objects_of(types) for v, types in schema.params}
        self.domain_sets = {v: set(objs) for v, objs in self.domain.items()}
        self.paired = {t for pairs in (schema.equal, schema.unequal) for pair in pairs for t in pair}

    def _consistent(self, binding: dict[str, str]) -> bool:
        for pairs, want in ((self.schema.equal, True), (self.schema.unequal, False)):
            for a, b in pairs:
                x, y = binding.get(a, a), binding.get(b, b)
                if x.startswith("?") or y.startswith("?"):
                    continue  # not bound yet
                if (x == y) != want:
                    return False
        return True

    def count(self, facts, new=None, old=None) -> int:
        """How many bindings :meth:`bindings` would yield, without building them: a free parameter
        block (no (in)equality on it) counts as the product of its domains, unenumerated."""
        return sum(self.bindings(facts, new, old, count_only=True))

    def bindings(self, facts: "_Facts", new: "_Facts | None" = None, old: "_Facts | None" = None, count_only: bool = False):
        """Yield every type-correct binding (dict var -> object) satisfying ``pre_pos`` in ``facts``.

        With ``new`` (the facts first reached in the last round) and ``old`` (those reached before
        it, ``facts`` = both): only the bindings that use a new fact (semi-naive evaluation). The
        first new one is precondition ``i``: the ones before it take old facts, the ones after it any.
        So each binding is found in exactly one round of the fixpoint, never again in a later one.
        """
        pre = list(self.schema.pre_pos)
        if new is None:
            yield from self._extend({}, [(a, facts) for a in pre], count_only)
            return
        for i in range(len(pre)):
            if pre[i][0] in new:
                yield from self._extend({}, [(a, old) for a in pre[:i]] + [(pre[i], new)]
                                        + [(a, facts) for a in pre[i + 1:]], count_only)

    def _extend(self, binding, remaining, count_only=False):
        """``remaining``: ``(atom, _Facts)`` pairs still to match under ``binding``.
        ``count_only``: yield the number of bindings of each block instead of the bindings."""
        if not remaining:
            free = [v for v in self.params if v not in binding]
            if count_only and not (self.paired & set(free)):
                yield prod(len(self.domain[v]) for v in free) if self._consistent(binding) else 0
                return
            for combo in product(*(self.domain[v] for v in free)):
                full = dict(binding, **dict(zip(free, combo)))
                if self._consistent(full):
                    yield 1 if count_only else full
            return
        # Most-bound atom first: fewest candidate facts, earliest failure.
        best = max(range(len(remaining)),
                   key=lambda i: sum(1 for t in remaining[i][0][1:] if not t.startswith("?") or t in binding))
        (atom, facts), rest = remaining[best], remaining[:best] + remaining[best + 1:]
        positions, values = [], []
        for j, term in enumerate(atom[1:]):
            if not term.startswith("?"):
                positions.append(j)
                values.append(term)
            elif term in binding:
                positions.append(j)
                values.append(binding[term])
        for args in facts.matching(atom[0], tuple(positions), tuple(values)):
            new = dict(binding)
            ok = True
            for term, value in zip(atom[1:], args):
                if term.startswith("?"):
                    bound = new.get(term)
                    if bound is None:
                        if value not in self.domain_sets[term]:
                            ok = False
                            break
                        new[term] = value
                    elif bound != value:
                        ok = False
                        break
            if ok and self._consistent(new):
                yield from self._extend(new, rest, count_only)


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
        for binder, found in zip(binders + reach_only, found_bindings + [[] for _ in reach_only]):
            for b in binder.bindings(facts, new_facts, old_facts):
                found.append(tuple(b[v] for v in binder.params))  # a tuple: a third of a dict's memory
                for atom in binder.schema.add:
                    g = _substitute(atom, b)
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
        pos_fluent = [a for a in schema.pre_pos if a[0] in fluent_preds]  # static ones hold: bound from init
        found = []
        for values in bindings:
            b = dict(zip(binder.params, values))
            pre_neg = [_substitute(a, b) for a in schema.pre_neg]
            if any(a in static_true for a in pre_neg if a[0] not in fluent_preds):
                continue  # a static atom the action requires false is true
            found.append(tuple(b[v] for v in binder.params))
            pos = [_substitute(a, b) for a in pos_fluent]
            deleted = [_substitute(a, b) for a in schema.delete]
            rows.append((
                [atom_index[a] for a in pos if a in atom_index],
                [atom_index[a] for a in pre_neg if a in atom_index],
                [atom_index[_substitute(a, b)] for a in schema.add],
                [atom_index[a] for a in deleted if a in atom_index],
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

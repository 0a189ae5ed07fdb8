"""Grounding beyond STRIPS: ADL conditions, conditional effects, derived predicates, action costs.

:func:`jaxpne.pddl.grounding.ground` runs relaxed reachability for every task (with the conditional
effects and derived-predicate rules of :func:`reachability_schemas` as extra rules that only reach
atoms) and hands a task that uses any of these constructs here. A STRIPS task never comes here, so
its ground task stays what it was.

Per reachable binding of a schema: the precondition's non-literal conjuncts are instantiated and
simplified (:class:`jaxpne.pddl.ground_formulas.Instantiator`) and compiled into literals over basic and
derived atoms (:class:`jaxpne.pddl.ground_formulas.ConditionCompiler`); a precondition that simplifies to
false drops the binding. Each conditional effect is grounded for every binding of its own variables;
one whose condition simplifies to true joins the action's plain effects, one whose condition is
false is dropped. Goals: negative literals and disjunctions become derived atoms, so the goal stays a
set of atoms (the sub-goals). Derived predicates: one rule per disjunct of each reachable head's
ground body. Layers: :func:`jaxpne.pddl.ground_formulas.axiom_layers`.
"""

from __future__ import annotations


import numpy as np

from jaxpne.core import bits
from jaxpne.core.errors import PlanningInputError, UnsolvableError
from jaxpne.pddl.ground_formulas import FALSE, ConditionCompiler, Instantiator, aux_atom_name, axiom_layers, top_atoms
from jaxpne.pddl.frontend import LiftedTask, Schema, natural_key
from jaxpne.core.task import Task


def is_adl(lifted: LiftedTask) -> bool:
    """Whether ``lifted`` uses anything beyond STRIPS (then :func:`ground_adl` grounds it)."""
    return bool(lifted.axioms or lifted.goal_condition or lifted.use_costs
                or any(s.condition or s.cond_effects for s in lifted.schemas))


def derived_predicates(lifted: LiftedTask) -> frozenset[str]:
    return frozenset(a.head[0] for a in lifted.axioms)


def fluent_predicates(lifted: LiftedTask) -> set[str]:
    """Predicates changed by conditional effects, and the derived ones (never static)."""
    out = set(derived_predicates(lifted))
    for s in lifted.schemas:
        for e in s.cond_effects:
            out.update(a[0] for a in e.add + e.delete)
    return out


def reachability_schemas(lifted: LiftedTask) -> list[Schema]:
    """Pseudo-schemas whose bindings reach the atoms of conditional effects and derived predicates
    (their preconditions: the positive atoms of the top-level conjunction, negation ignored)."""
    out = []
    for s in lifted.schemas:
        for k, e in enumerate(s.cond_effects):
            if not e.add:
                continue
            atoms, eqs = top_atoms(e.condition)
            out.append(Schema(f"{s.name}@effect{k}", s.params + e.params, s.pre_pos + tuple(atoms), (),
                              s.equal + tuple(eqs), s.unequal, e.add, ()))
    for k, ax in enumerate(lifted.axioms):
        atoms, eqs = top_atoms(ax.body)
        out.append(Schema(f"{ax.head[0]}@axiom{k}", ax.params, tuple(atoms), (), tuple(eqs), (), (ax.head,), ()))
    return out


def _name(atom: tuple) -> str:
    return aux_atom_name(atom) if atom[0].startswith("@") else "(" + " ".join(atom) + ")"


def _subst(atom: tuple, binding: dict) -> tuple:
    return (atom[0], *(binding.get(t, t) for t in atom[1:]))


def _cost(schema: Schema, binding: dict, lifted: LiftedTask) -> float:
    if schema.cost is None:
        return 0.0  # under a total-cost metric an action without (increase ...) costs nothing
    if isinstance(schema.cost, float):
        return schema.cost
    key = _subst(schema.cost, binding)
    if key not in lifted.functions:
        raise PlanningInputError(f"action {schema.name}: the cost ({' '.join(key)}) has no value in the "
                                 "initial state", lifted.problem_file)
    value = lifted.functions[key]
    if not value >= 0 or value == float("inf"):
        raise PlanningInputError(f"the cost ({' '.join(key)}) = {value} must be a finite number >= 0",
                                 lifted.problem_file)
    return value


def _static_checks(effect, static_preds) -> list[list[tuple]]:
    """Per parameter of a quantified conditional effect, the static atoms of its condition's top-level
    conjunction that become fully bound with that parameter (the last of the effect's own variables
    they name): the atoms :func:`_effect_combos` checks as it binds the parameters in order."""
    names = [v for v, _ in effect.params]
    checks: list[list[tuple]] = [[] for _ in names]
    atoms, _ = top_atoms(effect.condition)
    for atom in atoms:
        if atom[0] in static_preds:
            own = [names.index(t) for t in atom[1:] if t in names]
            if own:  # an atom of the action's parameters only is decided once per action, by the grounding
                checks[max(own)].append(atom)
    return checks


def _effect_combos(domains, names, checks, binding: dict, index: "_StaticIndex"):
    """The objects for a conditional effect's parameters, in ``product(*domains)`` order, without the
    combinations a static atom of the condition's top-level conjunction rules out (such a condition
    grounds to FALSE, so the effect would be dropped anyway; settlers: the level relations leave 11 of
    121 pairs, and grounding took 30 s for 425 actions). A backtracking join: each static atom is
    checked as soon as its last variable is bound, by a lookup of the objects it allows there."""
    if not names:
        yield ()
        return
    bound = dict(binding)
    combo = [None] * len(names)

    def extend(i):
        allowed = [index.allowed(atom, names[i], bound) for atom in checks[i]]
        for obj in domains[i]:
            if all(obj in a for a in allowed):
                bound[names[i]] = obj
                combo[i] = obj
                if i + 1 == len(names):
                    yield tuple(combo)
                else:
                    yield from extend(i + 1)
        bound.pop(names[i], None)

    yield from extend(0)


class _StaticIndex:
    """The objects a static atom allows for one variable, given the values of its other arguments:
    ``(pred, positions of the variable, the other positions)`` -> other values -> allowed objects,
    each index built from the initial state once, when first asked."""

    def __init__(self, init):
        self._by_pred: dict = {}
        for atom in init:
            self._by_pred.setdefault(atom[0], []).append(atom)
        self._indexes: dict = {}

    def allowed(self, atom: tuple, var: str, binding: dict) -> set:
        args = atom[1:]
        mine = tuple(k for k, t in enumerate(args) if t == var)
        others = tuple(k for k, t in enumerate(args) if t != var)
        key = (atom[0], mine, others)
        index = self._indexes.get(key)
        if index is None:
            index = {}
            for fact in self._by_pred.get(atom[0], ()):
                value = fact[1 + mine[0]]
                if all(fact[1 + k] == value for k in mine):
                    index.setdefault(tuple(fact[1 + k] for k in others), set()).add(value)
            self._indexes[key] = index
        return index.get(tuple(binding.get(args[k], args[k]) for k in others), set())


def ground_adl(lifted: LiftedTask, binders, found_bindings, fluent_preds, static_true, reachable,
               progress=None) -> Task:
    static_preds = set(lifted.predicates) - fluent_preds
    inst = Instantiator(lifted.objects_of, static_preds, lifted.init, reachable)
    comp = ConditionCompiler()

    unreachable = [g for g in lifted.goal if g not in reachable and g[0] not in static_preds]
    goal_f = inst.ground_all(tuple(("atom", g) for g in lifted.goal) + lifted.goal_condition, {})
    if unreachable or goal_f is FALSE:
        what = (f"goal atom(s) {', '.join(_name(g) for g in unreachable)} can never become true"
                if unreachable else "the goal can never hold")
        raise UnsolvableError(f"{lifted.problem_file}: {what} (not even when delete effects are ignored): "
                              "the task has no plan")
    goal_pos, goal_neg = comp.literals(goal_f)
    goal_atoms = goal_pos + [comp.negation_atom(a) for a in goal_neg]

    actions = []  # (schema, args, pos, neg, add, delete, effects, cost)
    object_rank = {o: i for i, o in enumerate(lifted.objects)}
    static_index = _StaticIndex(a for a in lifted.init if a[0] in static_preds)
    effect_checks = {binder.schema.name: [_static_checks(e, static_preds) for e in binder.schema.cond_effects]
                     for binder in binders}
    for binder, bindings in zip(binders, found_bindings):
        schema = binder.schema
        pos_fluent = [binder.template(a) for a in schema.pre_pos if a[0] in fluent_preds]
        neg_static = [binder.template(a) for a in schema.pre_neg if a[0] not in fluent_preds]
        neg_fluent = [binder.template(a) for a in schema.pre_neg if a[0] in fluent_preds]
        adds, deletes = [binder.template(a) for a in schema.add], [binder.template(a) for a in schema.delete]
        # the binding as a dict only where a formula, an effect or a cost term reads it
        by_name = bool(schema.condition or schema.cond_effects or (lifted.use_costs and schema.cost is not None
                                                                   and not isinstance(schema.cost, float)))
        found = []
        # in object order: auxiliary atoms are numbered as they are first met, so this fixes their order
        for values in sorted(bindings, key=lambda v: [object_rank[o] for o in v]):
            if any(t(values) in static_true for t in neg_static):
                continue
            b = dict(zip(binder.params, values)) if by_name else None
            pos = [t(values) for t in pos_fluent]
            neg = [a for a in (t(values) for t in neg_fluent) if a in reachable]
            if schema.condition:
                f = inst.ground_all(schema.condition, b)
                if f is FALSE:
                    continue
                p, n = comp.literals(f)
                pos, neg = pos + p, neg + n
            add = [t(values) for t in adds]
            delete = [t(values) for t in deletes]
            effects = []
            for e, checks in zip(schema.cond_effects, effect_checks[schema.name]):
                names = [v for v, _ in e.params]
                for combo in _effect_combos([lifted.objects_of(types) for _, types in e.params], names, checks,
                                            b, static_index):
                    bb = {**b, **dict(zip(names, combo))}
                    c = inst.ground(e.condition, bb)
                    if c is FALSE:
                        continue
                    e_add = [_subst(a, bb) for a in e.add]
                    e_del = [_subst(a, bb) for a in e.delete]
                    if c is True:
                        add += e_add
                        delete += e_del
                    else:
                        p, n = comp.literals(c)
                        effects.append((p, n, e_add, e_del))
            cost = _cost(schema, b, lifted) if lifted.use_costs else 1.0
            found.append((values, pos, neg, add, delete, effects, cost))
        actions += [(schema.name, *r) for r in found]
        if progress is not None:
            progress(f"schema {schema.name}: {len(found):,} ground actions ({len(actions):,} so far)")

    for ax in lifted.axioms:
        names = [v for v, _ in ax.params]
        for atom in sorted((a for a in reachable if a[0] == ax.head[0]), key=lambda a: [natural_key(x) for x in a]):
            comp.add_rule(atom, inst.ground(ax.body, dict(zip(names, atom[1:]))))

    derived = {h for h, _, _ in comp.rules} | {a for a in reachable if a[0] in derived_predicates(lifted)}
    actions, rules, reached = _prune(lifted, actions, comp.rules, goal_atoms, derived, fluent_preds)
    never = [g for g in goal_atoms if g not in reached]
    if never:
        raise UnsolvableError(f"{lifted.problem_file}: goal atom(s) {', '.join(_name(g) for g in never)} can "
                              "never become true (not even when delete effects are ignored): the task has no plan")
    return _task(lifted, actions, goal_atoms, rules, fluent_preds, reachable)


def _prune(lifted, actions, rules, goal_atoms, derived, fluent_preds):
    """Drop what the ground task can never use, as Fast Downward's translator does after grounding:

    - relaxed reachability over the ground actions, conditional effects and rules (negative
      conditions ignored): an action, effect or rule with an unreachable positive condition never
      fires; a negative condition on an unreachable atom always holds and is dropped;
    - relevance: only rules whose head some condition or the goal reads (or the body of another
      relevant rule) are kept.
    """
    effects = [(i, k, e) for i, act in enumerate(actions) for k, e in enumerate(act[6])]
    reached = {a for a in lifted.init if a[0] in fluent_preds and a not in derived}
    # counter-based fixpoint: each item fires once all its positive atoms are reached
    entries = ([(act[2], act[4], ("action", i)) for i, act in enumerate(actions)]
               + [(actions[i][2] + e[0], e[2], ("effect", i, k)) for i, k, e in effects]
               + [(pos, [h], ("rule", r)) for r, (h, pos, _) in enumerate(rules)])
    waiting: dict = {}
    missing = []
    queue = list(reached)
    fired = set()
    for j, (pos, adds, _) in enumerate(entries):
        need = {a for a in pos if a not in reached}
        missing.append(len(need))
        for a in need:
            waiting.setdefault(a, []).append(j)
    ready = [j for j, m in enumerate(missing) if m == 0]
    while ready or queue:
        while ready:
            j = ready.pop()
            fired.add(j)
            for a in entries[j][1]:
                if a not in reached:
                    reached.add(a)
                    queue.append(a)
        if queue:
            a = queue.pop()
            for j in waiting.pop(a, ()):
                missing[j] -= 1
                if missing[j] == 0:
                    ready.append(j)
    alive = {entries[j][2] for j in fired}

    def live_neg(neg):
        return [a for a in neg if a in reached or a[0] not in fluent_preds and a not in derived]

    kept_rules = [(h, pos, live_neg(neg)) for r, (h, pos, neg) in enumerate(rules) if ("rule", r) in alive]
    kept_actions = []
    for i, act in enumerate(actions):
        if ("action", i) not in alive:
            continue
        effs = [(p, live_neg(n), a, d) for k, (p, n, a, d) in enumerate(act[6]) if ("effect", i, k) in alive]
        kept_actions.append((*act[:3], live_neg(act[3]), act[4], act[5], effs, act[7]))
    # relevance, backwards from every condition and the goal
    relevant = {a for a in goal_atoms if a in derived}
    for act in kept_actions:
        relevant.update(a for a in act[2] + act[3] if a in derived)
        for p, n, _, _ in act[6]:
            relevant.update(a for a in p + n if a in derived)
    by_head: dict = {}
    for rule in kept_rules:
        by_head.setdefault(rule[0], []).append(rule)
    stack = list(relevant)
    while stack:
        for _, pos, neg in by_head.get(stack.pop(), ()):
            for a in pos + neg:
                if a in derived and a not in relevant:
                    relevant.add(a)
                    stack.append(a)
    return kept_actions, [r for r in kept_rules if r[0] in relevant], reached


def _task(lifted, actions, goal_atoms, rules, fluent_preds, reachable) -> Task:
    object_rank = {o: i for i, o in enumerate(lifted.objects)}
    pred_rank = {p: i for i, p in enumerate(sorted(lifted.predicates, key=natural_key))}
    basic = {a for a in reachable if a[0] in fluent_preds} | {g for g in goal_atoms if not g[0].startswith("@")}
    # derived atoms that no kept rule derives are always false: conditions on them were dropped
    # above (positive: the item is gone; negative: always true) except where read by nothing
    basic -= {a for a in basic if a[0] in derived_predicates(lifted)} - {r[0] for r in rules}
    atoms = sorted(basic, key=lambda a: (pred_rank[a[0]], [object_rank[o] for o in a[1:]]))
    atoms += list(dict.fromkeys(r[0] for r in rules if r[0][0].startswith("@")))
    index = {a: i for i, a in enumerate(atoms)}
    words = bits.num_words(len(atoms))

    def rows(lists):
        return bits.pack_rows([[index[a] for a in lst if a in index] for lst in lists], words)

    derived_atoms = {a for a in atoms if a[0] in derived_predicates(lifted) or a[0].startswith("@")}
    try:
        layer = axiom_layers(rules, derived_atoms)
    except ValueError as e:
        raise PlanningInputError(f"the derived predicates are not stratified: {_name(e.args[0])} depends on "
                                 "its own negation", lifted.domain_file) from None
    rules = sorted(rules, key=lambda r: layer[r[0]])  # stable: creation order within a layer
    effects = [(i, *e) for i, act in enumerate(actions) for e in act[6]]
    costs = np.array([act[7] for act in actions], dtype=np.float64)
    task = Task(
        name=lifted.problem_name,
        atoms=tuple(_name(a) for a in atoms),
        action_names=tuple("(" + " ".join((act[0], *act[1])) + ")" for act in actions),
        action_schemas=tuple(act[0] for act in actions),
        action_args=tuple(act[1] for act in actions),
        pre_pos=rows([act[2] for act in actions]), pre_neg=rows([act[3] for act in actions]),
        add=rows([act[4] for act in actions]), delete=rows([act[5] for act in actions]),
        init=bits.pack([index[a] for a in lifted.init if a in index], words),
        goal=bits.pack([index[a] for a in goal_atoms], words),
        domain_file=lifted.domain_file, problem_file=lifted.problem_file, notes=lifted.notes,
        cond_action=np.array([e[0] for e in effects], dtype=np.int32),
        cond_pos=rows([e[1] for e in effects]), cond_neg=rows([e[2] for e in effects]),
        cond_add=rows([e[3] for e in effects]), cond_del=rows([e[4] for e in effects]),
        axiom_head=np.array([index[r[0]] for r in rules], dtype=np.int32),
        axiom_pos=rows([r[1] for r in rules]), axiom_neg=rows([r[2] for r in rules]),
        axiom_layer=np.array([layer[r[0]] for r in rules], dtype=np.int32),
        derived=bits.pack([index[a] for a in derived_atoms], words),
        action_costs=costs if lifted.use_costs else None,
    )
    if task.has_axioms:  # the initial state holds its derived atoms
        object.__setattr__(task, "init", task.derive(task.init))
    return task

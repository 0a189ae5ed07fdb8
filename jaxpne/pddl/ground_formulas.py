"""Ground ADL conditions: instantiate, simplify, and compile into literals over derived atoms.

A lifted formula of :mod:`jaxpne.pddl.lifted_formulas` under a binding becomes a ground formula in negation
normal form, with quantifiers expanded over the typed objects, equalities and static atoms decided,
and atoms that relaxed reachability never reaches taken as false (``TRUE`` / ``FALSE`` fold away). A
ground formula is ``True``, ``False``, ``("lit", atom, positive)``, ``("and", parts)`` or
``("or", parts)``.

:class:`ConditionCompiler` turns one into a conjunction of literals, as Fast Downward's translator
does for conditions it cannot split: every disjunction becomes an auxiliary derived atom with one
rule per disjunct (its body compiled the same way), shared by every condition that holds the same
disjunction. Preconditions, effect conditions, goals and derived-predicate bodies all go through
it, so the ground task has one action per binding (no copies) and a condition is always a
conjunction of literals over basic and derived atoms.
"""

from __future__ import annotations

from itertools import product

TRUE, FALSE = True, False


def top_atoms(f) -> tuple[list, list]:
    """``(atoms, equalities)`` every model of lifted ``f`` must satisfy: the positive atoms and the
    ``(= a b)`` of its top-level conjunction (used to enumerate bindings in relaxed reachability)."""
    if f[0] == "atom":
        return [f[1]], []
    if f[0] == "eq":
        return [], [(f[1], f[2])]
    if f[0] == "and":
        atoms, eqs = [], []
        for g in f[1]:
            a, e = top_atoms(g)
            atoms += a
            eqs += e
        return atoms, eqs
    return [], []


def _junction(kind: str, parts, absorbing, neutral):
    """``("and" | "or", parts)`` simplified: ``absorbing`` (FALSE for and, TRUE for or) decides it,
    ``neutral`` parts drop out, nested junctions of the same kind are flattened, repeats removed."""
    out = []
    for p in parts:
        if p is absorbing:
            return absorbing
        if p is neutral:
            continue
        out.extend(p[1] if p[0] == kind else (p,))
    out = list(dict.fromkeys(out))
    return neutral if not out else out[0] if len(out) == 1 else (kind, tuple(out))


def _and(parts):
    return _junction("and", parts, FALSE, TRUE)


def _or(parts):
    return _junction("or", parts, TRUE, FALSE)


class Instantiator:
    """Grounds lifted formulas of one task.

    ``objects_of(types)``: the objects of a quantifier's types; ``static``: predicates no action
    changes (decided by ``init``); ``reachable``: every atom that can ever be true (others are false).
    """

    def __init__(self, objects_of, static_preds, init, reachable):
        self.objects_of, self.static, self.init, self.reachable = objects_of, static_preds, init, reachable
        self._domains: dict = {}

    def _domain(self, types):
        if types not in self._domains:
            self._domains[types] = self.objects_of(types)
        return self._domains[types]

    def ground(self, f, binding: dict, positive: bool = True):
        """The ground NNF of lifted ``f`` under ``binding`` (negated when not ``positive``)."""
        kind = f[0]
        if kind == "atom":
            atom = (f[1][0], *(binding.get(t, t) for t in f[1][1:]))
            if atom[0] in self.static:
                return (atom in self.init) == positive
            if atom not in self.reachable:
                return not positive
            return ("lit", atom, positive)
        if kind == "eq":
            return (binding.get(f[1], f[1]) == binding.get(f[2], f[2])) == positive
        if kind == "not":
            return self.ground(f[1], binding, not positive)
        if kind in ("and", "or"):
            parts = (self.ground(g, binding, positive) for g in f[1])
            return _and(parts) if (kind == "and") == positive else _or(parts)
        if kind in ("forall", "exists"):
            names = [v for v, _ in f[1]]
            parts = (self.ground(f[2], {**binding, **dict(zip(names, combo))}, positive)
                     for combo in product(*(self._domain(types) for _, types in f[1])))
            return _and(parts) if (kind == "forall") == positive else _or(parts)
        raise ValueError(f"not a formula: {f!r}")

    def ground_all(self, formulas, binding: dict):
        """The conjunction of ``formulas`` under ``binding``."""
        return _and(self.ground(f, binding) for f in formulas)


class ConditionCompiler:
    """Compiles ground formulas into literal conjunctions over basic and derived atoms.

    ``rules``: ``(head, pos, neg)`` triples of the auxiliary atoms (and of the derived predicates
    handed to :meth:`add_rule`); ``aux``: auxiliary atom -> its name.
    """

    def __init__(self):
        self.rules: list[tuple] = []
        self.aux: dict[tuple, tuple] = {}  # ground disjunction -> its atom ("@or", k)
        self.negation_atoms: dict[tuple, tuple] = {}  # atom -> the derived atom of its negation

    def literals(self, f) -> tuple[list, list]:
        """``(pos, neg)`` atoms whose conjunction is equivalent to ground ``f`` (``f`` not FALSE)."""
        pos, neg = [], []
        self._collect(f, pos, neg)
        return list(dict.fromkeys(pos)), list(dict.fromkeys(neg))

    def _collect(self, f, pos, neg):
        if f is TRUE:
            return
        if f[0] == "lit":
            (pos if f[2] else neg).append(f[1])
        elif f[0] == "and":
            for g in f[1]:
                self._collect(g, pos, neg)
        else:  # or
            pos.append(self.disjunction_atom(f))

    def disjunction_atom(self, f) -> tuple:
        atom = self.aux.get(f)
        if atom is None:
            atom = ("@or", str(len(self.aux) + 1))
            self.aux[f] = atom
            for part in f[1]:
                self.add_rule(atom, part)
        return atom

    def negation_atom(self, atom) -> tuple:
        """A derived atom true exactly when ``atom`` is false (a negative goal literal becomes one:
        the goal stays a set of atoms, each a sub-goal)."""
        got = self.negation_atoms.get(atom)
        if got is None:
            got = ("@not", *atom)
            self.negation_atoms[atom] = got
            self.rules.append((got, [], [atom]))
        return got

    def add_rule(self, head, body) -> None:
        """``head`` holds when ground ``body`` does (a top-level disjunction: one rule per disjunct)."""
        if body is FALSE:
            return
        for part in (body[1] if body is not TRUE and body[0] == "or" else (body,)):
            pos, neg = self.literals(part)
            self.rules.append((head, pos, neg))


def aux_atom_name(atom: tuple) -> str:
    """How an auxiliary atom is named in the task: ``(or@3)``, ``(not (at p1 l2))``."""
    if atom[0] == "@or":
        return f"(or@{atom[1]})"
    return "(not (" + " ".join(atom[1:]) + "))"


def axiom_layers(rules, derived: set) -> dict:
    """The stratum of every derived atom: a rule's head sits at least as high as its positive derived
    body atoms and above its negative ones. Raises ``ValueError`` with an atom of a negative cycle
    (not stratifiable)."""
    layer = {a: 0 for a in derived}
    limit = len(derived) + 1
    changed = True
    while changed:
        changed = False
        for head, pos, neg in rules:
            want = max([layer[p] for p in pos if p in layer] + [layer[n] + 1 for n in neg if n in layer] + [0])
            if want > layer[head]:
                if want > limit:
                    raise ValueError(head)
                layer[head] = want
                changed = True
    return layer

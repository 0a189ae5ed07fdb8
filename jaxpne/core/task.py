"""The ground STRIPS task as fixed-shape bit arrays: what every search engine consumes.

Shapes: ``A`` ground actions, ``W = ceil(num_atoms / 32)`` words (see :mod:`jaxpne.core.bits`).

Semantics: action ``a`` is applicable in state ``s`` iff ``pre_pos[a] ⊆ s`` and ``pre_neg[a] ∩ s = ∅``;
its successor is ``(s & ~delete[a]) | add[a]`` (delete first, then add, as in STRIPS).
Action order is the grounder's (deterministic) emission order; searches create children in it.

Beyond STRIPS (all arrays zero-size for a STRIPS task, which then behaves exactly as above):

- conditional effects ``e``: of action ``cond_action[e]``, they fire when ``cond_pos[e] ⊆ s`` and
  ``cond_neg[e] ∩ s = ∅`` in the state *before* the action; the successor is
  ``(s & ~(delete[a] | fired deletes)) | add[a] | fired adds``.
- axioms (derived atoms, the bits of ``derived``): after every step (and in the initial state) the
  derived bits are cleared and the rules ``r`` (head bit ``axiom_head[r]``, body ``axiom_pos[r]`` /
  ``axiom_neg[r]``) fire to a fixpoint, one layer ``axiom_layer[r]`` after the other (stratified:
  a negative body atom is derived in a lower layer, so it is final when read).
- action costs ``action_costs[a]`` (``None``: every action costs 1).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from jaxpne.core import bits


@dataclass(frozen=True, eq=False)
class Task:
    """A ground STRIPS task.

    Attributes:
      name: problem name.
      atoms: ``[num_atoms]`` atom names, e.g. ``"(on be1 t1-s1)"``; index = bit position.
      action_names: ``[A]`` ground action names in IPC plan syntax, e.g. ``"(pick-top r1 be1 t1-s1)"``.
      action_schemas: ``[A]`` the action schema (PDDL action name) of each ground action.
      action_args: ``[A]`` the objects bound to the schema's parameters, in parameter order.
      pre_pos, pre_neg, add, delete: ``uint32[A, W]``. They may be given as :class:`~jaxpne.core.bits.RowSets`
        (what grounding does): the packed matrix is then built on first use, so a task that is only
        counted, checked or explored from its initial state (``jaxpne ground``) never holds
        ``A x W`` words; :meth:`row_sets` reads either form.
      init, goal: ``uint32[W]``.
      domain_file, problem_file: where the task came from (``None`` for tasks built in code).
      notes: what the front end accepted leniently, e.g. a used but undeclared ``:typing``.
    """

    name: str
    atoms: tuple[str, ...]
    action_names: tuple[str, ...]
    action_schemas: tuple[str, ...]
    action_args: tuple[tuple[str, ...], ...]
    pre_pos: np.ndarray
    pre_neg: np.ndarray
    add: np.ndarray
    delete: np.ndarray
    init: np.ndarray
    goal: np.ndarray
    domain_file: str | None = None
    problem_file: str | None = None
    notes: tuple[str, ...] = ()  # what the front end accepted leniently (printed by the CLI)
    # beyond STRIPS (see the module docstring); None = none (zero-size arrays are filled in)
    cond_action: np.ndarray | None = None  # int32[E]
    cond_pos: np.ndarray | None = None  # uint32[E, W]
    cond_neg: np.ndarray | None = None
    cond_add: np.ndarray | None = None
    cond_del: np.ndarray | None = None
    axiom_head: np.ndarray | None = None  # int32[R]: atom index
    axiom_pos: np.ndarray | None = None  # uint32[R, W]
    axiom_neg: np.ndarray | None = None
    axiom_layer: np.ndarray | None = None  # int32[R], non-decreasing
    derived: np.ndarray | None = None  # uint32[W]: the derived atoms
    action_costs: np.ndarray | None = None  # float64[A]; None: unit costs
    _index: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        a, w = len(self.action_names), bits.num_words(len(self.atoms))
        # a fresh index of our own: dataclasses.replace hands over the original's, which must not change
        object.__setattr__(self, "_index", {"rows": {}})
        for name in MATRICES:
            arr = self.__dict__[name]
            if isinstance(arr, bits.RowSets):
                if arr.num_rows != a or arr.words != w:
                    raise ValueError(f"Task.{name}: expected {a} rows over {w} words, got {arr.num_rows} over {arr.words}")
                self._index["rows"][name] = arr
                object.__delattr__(self, name)  # packed on first use, by __getattr__
                continue
            if arr.shape != (a, w) or arr.dtype != np.uint32:
                raise ValueError(f"Task.{name}: expected uint32[{a}, {w}], got {arr.dtype}{list(arr.shape)}")
        for name in ("init", "goal"):
            arr = getattr(self, name)
            if arr.shape != (w,) or arr.dtype != np.uint32:
                raise ValueError(f"Task.{name}: expected uint32[{w}], got {arr.dtype}{list(arr.shape)}")
        if not (len(self.action_schemas) == len(self.action_args) == a):
            raise ValueError("Task: action_names, action_schemas and action_args differ in length")
        self._fill_extensions(a, w)
        self._index["action"] = {n: i for i, n in enumerate(self.action_names)}
        self._index["atom"] = {n: i for i, n in enumerate(self.atoms)}
        self._index["negative_preconditions"] = (bool(len(self._index["rows"]["pre_neg"].indices))
                                                 if "pre_neg" in self._index["rows"] else bool(self.pre_neg.any()))

    def __getattr__(self, name):
        # only reached for a matrix given as RowSets and not packed yet
        rows = self.__dict__.get("_index", {}).get("rows", {})
        if name not in rows:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        dense = rows[name].dense()
        object.__setattr__(self, name, dense)
        return dense

    def is_packed(self, name: str) -> bool:
        """Whether matrix ``name`` is held as ``uint32[A, W]`` now (else it is packed on first use)."""
        return name in self.__dict__

    def row_sets(self, name: str) -> bits.RowSets:
        """Matrix ``name`` (``pre_pos``, ``pre_neg``, ``add``, ``delete``) as sets of atom indices."""
        rows = self._index["rows"]
        if name not in rows:
            rows[name] = bits.RowSets.from_dense(getattr(self, name))
        return rows[name]

    def _fill_extensions(self, a: int, w: int) -> None:
        """Zero-size arrays for the absent extensions; shapes of the present ones checked."""
        empty = {"cond_action": np.zeros(0, np.int32), "axiom_head": np.zeros(0, np.int32),
                 "axiom_layer": np.zeros(0, np.int32), "derived": np.zeros(w, np.uint32)}
        for name in ("cond_pos", "cond_neg", "cond_add", "cond_del", "axiom_pos", "axiom_neg"):
            empty[name] = np.zeros((0, w), np.uint32)
        for name, value in empty.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)
        e, r = len(self.cond_action), len(self.axiom_head)
        for name, rows in (("cond_pos", e), ("cond_neg", e), ("cond_add", e), ("cond_del", e),
                           ("axiom_pos", r), ("axiom_neg", r)):
            arr = getattr(self, name)
            if arr.shape != (rows, w) or arr.dtype != np.uint32:
                raise ValueError(f"Task.{name}: expected uint32[{rows}, {w}], got {arr.dtype}{list(arr.shape)}")
        if len(self.axiom_layer) != r or self.derived.shape != (w,):
            raise ValueError("Task: axiom_layer / derived do not fit the axioms")
        if self.action_costs is not None and self.action_costs.shape != (a,):
            raise ValueError(f"Task.action_costs: expected [{a}], got {list(self.action_costs.shape)}")
        self._index["layers"] = [np.flatnonzero(self.axiom_layer == k) for k in np.unique(self.axiom_layer)]
        if e:  # the conditional effects grouped by action: action a's rows are order[starts[a]:starts[a + 1]]
            order = np.argsort(self.cond_action, kind="stable")
            self._index["effects_by_action"] = (order, np.searchsorted(self.cond_action[order], np.arange(a + 1)))
        if r:
            heads = np.zeros((r, w), np.uint32)
            heads[np.arange(r), self.axiom_head // bits.WORD_BITS] = (
                np.uint32(1) << (self.axiom_head % bits.WORD_BITS).astype(np.uint32))
            self._index["head_masks"] = heads

    # --- beyond STRIPS -----------------------------------------------------------------------------
    @property
    def has_conditional_effects(self) -> bool:
        return len(self.cond_action) > 0

    @property
    def has_axioms(self) -> bool:
        return len(self.axiom_head) > 0

    @property
    def is_strips(self) -> bool:
        """No conditional effects and no axioms: the successor is the STRIPS one."""
        return not (self.has_conditional_effects or self.has_axioms)

    @property
    def has_costs(self) -> bool:
        return self.action_costs is not None

    @property
    def costs(self) -> np.ndarray:
        """``float64[A]``: each action's cost (1 without action costs)."""
        return self.action_costs if self.action_costs is not None else np.ones(self.num_actions)

    def plan_cost(self, plan) -> float:
        """The sum of the plan's action costs (its length without action costs)."""
        return float(self.costs[np.asarray(plan, dtype=np.int64)].sum()) if len(plan) else 0.0

    # --- sizes -----------------------------------------------------------------------------------
    @property
    def num_atoms(self) -> int:
        return len(self.atoms)

    @property
    def num_actions(self) -> int:
        return len(self.action_names)

    @property
    def num_words(self) -> int:
        return self.init.shape[0]

    @property
    def goal_atoms(self) -> list[int]:
        """Indices of the goal atoms: the sub-goals, ``N = len(goal_atoms)``."""
        return bits.unpack(self.goal)

    @property
    def num_subgoals(self) -> int:
        return len(self.goal_atoms)

    @property
    def schema_names(self) -> tuple[str, ...]:
        """Distinct schema names, in order of first appearance among the ground actions."""
        return tuple(dict.fromkeys(self.action_schemas))

    @property
    def schema_ids(self) -> np.ndarray:
        """``int32[A]``: index into :attr:`schema_names` of each action's schema."""
        ids = {s: i for i, s in enumerate(self.schema_names)}
        return np.array([ids[s] for s in self.action_schemas], dtype=np.int32)

    # --- lookup ----------------------------------------------------------------------------------
    def action_index(self, name: str) -> int:
        """Index of a ground action given as ``"(schema arg ...)"`` (case-insensitive, spaces free)."""
        key = canonical_action_name(name)
        try:
            return self._index["action"][key]
        except KeyError:
            raise KeyError(f"no ground action {key} in task {self.name}") from None

    def atom_index(self, name: str) -> int:
        return self._index["atom"][name]

    def state_atoms(self, state: np.ndarray) -> list[str]:
        return [self.atoms[i] for i in bits.unpack(state)]

    # --- semantics (the plain NumPy reference of what the JAX kernels do) ------------------------
    def applicable_mask(self, state: np.ndarray) -> np.ndarray:
        """``bool[A]``: which actions are applicable in ``state`` (``uint32[W]``)."""
        # On the index sets (O(preconditions) per state), packed or not: the packed A x W test reads
        # every word of every row (0.7 ms against 0.25 ms per state on grid prob03, A = 7 255, W = 21;
        # the reference's find_actions was 30 % of its search time there).
        flags = np.unpackbits(np.asarray(state, dtype=np.uint32).view(np.uint8), bitorder="little").astype(bool)
        applicable = np.ones(self.num_actions, dtype=bool)
        for name, holds in (("pre_pos", True), ("pre_neg", False)):
            rows = self.row_sets(name)
            if len(rows.indices):
                applicable[rows.row_ids()[flags[rows.indices] != holds]] = False
        return applicable

    def successor(self, state: np.ndarray, action: int) -> np.ndarray:
        if not self.is_strips:
            return self.successors(state, np.array([action]))[0]
        if not self.is_packed("add"):
            return ((state & ~bits.pack(self.row_sets("delete").row(action).tolist(), self.num_words))
                    | bits.pack(self.row_sets("add").row(action).tolist(), self.num_words))
        return (state & ~self.delete[action]) | self.add[action]

    def successors(self, state: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``uint32[k, W]``: the successors of ``state`` under each of ``actions`` (``int[k]``)."""
        actions = np.asarray(actions, dtype=np.int64)
        delete, add = self.delete[actions], self.add[actions]  # copies (fancy indexing): written below
        if self.has_conditional_effects:
            # only these actions' effects are tested, and only the fired ones OR-ed into their rows: the
            # test over all E effects and the dense [k, E, W] selection cost 9 ms and 61 M words per
            # expansion on settlers p01 (E = 30 613, about 70 per action)
            mine = self.effects_of(actions)
            fired = mine[self.fired_effects(state, mine)]
            rows, which = np.nonzero(self.cond_action[fired][None, :] == actions[:, None])  # [k, fired]
            np.bitwise_or.at(delete, rows, self.cond_del[fired[which]])
            np.bitwise_or.at(add, rows, self.cond_add[fired[which]])
        children = (state[None, :] & ~delete) | add
        return self.derive(children) if self.has_axioms else children

    def fired_effects(self, state: np.ndarray, effects: np.ndarray | None = None) -> np.ndarray:
        """``bool[E]`` (or ``bool[m]`` for the effect rows ``effects``): the conditional effects whose
        condition holds in ``state``."""
        pos, neg = (self.cond_pos, self.cond_neg) if effects is None else (self.cond_pos[effects], self.cond_neg[effects])
        return bits.contains(state[None, :], pos) & bits.disjoint(state[None, :], neg)

    def effects_of(self, actions: np.ndarray) -> np.ndarray:
        """``int64[m]``: the rows of the conditional effects of ``actions`` (each listed action once)."""
        if not self.has_conditional_effects:
            return np.zeros(0, np.int64)
        order, starts = self._index["effects_by_action"]
        spans = [order[starts[a]:starts[a + 1]] for a in np.unique(actions)]
        return np.concatenate(spans) if spans else np.zeros(0, np.int64)

    def derive(self, states: np.ndarray) -> np.ndarray:
        """``states`` (``uint32[..., W]``) with their derived atoms recomputed: layer by layer, the
        rules of the layer fire until nothing changes."""
        states = np.asarray(states, dtype=np.uint32) & ~self.derived
        flat = states.reshape(-1, states.shape[-1])
        heads = self._index.get("head_masks")
        for rules in self._index["layers"]:
            pos, neg, head = self.axiom_pos[rules], self.axiom_neg[rules], heads[rules]
            while True:
                fire = (bits.contains(flat[:, None, :], pos[None]) & bits.disjoint(flat[:, None, :], neg[None]))
                new = flat | np.bitwise_or.reduce(np.where(fire[:, :, None], head[None], 0), axis=1)
                if np.array_equal(new, flat):
                    break
                flat = new
        return flat.reshape(states.shape)

    def is_goal(self, state: np.ndarray) -> bool:
        return bool(bits.contains(state, self.goal))

    def relaxed_reachable(self, keep: np.ndarray | None = None) -> np.ndarray:
        """``uint32[W]``: atoms reachable when delete effects and negative preconditions are ignored,
        using only the actions flagged in ``keep`` (``bool[A]``, default all). A goal atom outside it
        proves the task (so restricted) unsolvable."""
        pre = self.pre_pos if keep is None else self.pre_pos[keep]
        add = self.add if keep is None else self.add[keep]
        reached = self.init.copy()
        kept = np.ones(self.num_actions, bool) if keep is None else np.asarray(keep, bool)
        while True:
            fired = bits.contains(reached[None, :], pre)
            new = reached | np.bitwise_or.reduce(add[fired], axis=0) if fired.any() else reached
            new = self._relaxed_extensions(new, np.flatnonzero(kept)[fired] if keep is not None else fired)
            if np.array_equal(new, reached):
                return reached
            reached = new

    def _relaxed_extensions(self, reached: np.ndarray, fired) -> np.ndarray:
        """``reached`` with what conditional effects of the ``fired`` actions and axioms add when
        negative conditions are ignored (the relaxation of :meth:`relaxed_reachable`)."""
        if self.has_conditional_effects:
            on = np.zeros(self.num_actions, bool)
            on[fired] = True
            fires = on[self.cond_action] & bits.contains(reached[None, :], self.cond_pos)
            if fires.any():
                reached = reached | np.bitwise_or.reduce(self.cond_add[fires], axis=0)
        if self.has_axioms:
            fires = bits.contains(reached[None, :], self.axiom_pos)
            if fires.any():
                reached = reached | np.bitwise_or.reduce(self._index["head_masks"][fires], axis=0)
        return reached


MATRICES = ("pre_pos", "pre_neg", "add", "delete")


def cost_value(cost: float) -> int | float:
    """A plan cost as it is written: an int when it is one (IPC costs are integers)."""
    return int(cost) if float(cost).is_integer() else float(cost)


def canonical_action_name(name: str) -> str:
    """``"( Pick-Top r1  be1 )"`` -> ``"(pick-top r1 be1)"``."""
    inner = name.strip()
    if inner.startswith("(") and inner.endswith(")"):
        inner = inner[1:-1]
    return "(" + " ".join(inner.lower().split()) + ")"


def task_from_sets(
    atoms: Sequence[str],
    actions: Sequence[tuple[str, Sequence[str], Sequence[str], Sequence[str]]]
    | Sequence[tuple[str, Sequence[str], Sequence[str], Sequence[str], Sequence[str]]],
    init: Sequence[str],
    goal: Sequence[str],
    name: str = "task",
) -> Task:
    """Build a task from atom-name sets, for tests and hand-made examples.

    ``actions`` holds ``(name, pre, add, delete)`` or ``(name, pre, add, delete, pre_neg)`` tuples; a
    name ``"(move a b)"`` gives schema ``move`` and args ``("a", "b")``.
    """
    index = {a: i for i, a in enumerate(atoms)}
    w = bits.num_words(len(atoms))

    def pack(names):
        return bits.pack([index[n] for n in names], w)

    rows = {k: [] for k in ("pre_pos", "pre_neg", "add", "delete")}
    names, schemas, args = [], [], []
    for spec in actions:
        act, pre, add, delete = spec[:4]
        neg = spec[4] if len(spec) > 4 else ()
        canon = canonical_action_name(act)
        parts = canon[1:-1].split()
        names.append(canon)
        schemas.append(parts[0])
        args.append(tuple(parts[1:]))
        for key, value in (("pre_pos", pre), ("pre_neg", neg), ("add", add), ("delete", delete)):
            rows[key].append(pack(value))
    arrays = {k: np.array(v, dtype=np.uint32).reshape(len(actions), w) for k, v in rows.items()}
    return Task(
        name=name,
        atoms=tuple(atoms),
        action_names=tuple(names),
        action_schemas=tuple(schemas),
        action_args=tuple(args),
        init=pack(init),
        goal=pack(goal),
        **arrays,
    )

"""PDDL beyond STRIPS: quantifiers, disjunction, conditional effects, derived predicates, negative
goals and action costs, grounded, replayed and searched by both engines.

The lamps task below is small enough to ground by hand; every count and state in these tests is
worked out from its text in the comments, not read from the grounder.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from jaxpne.core import bits
from jaxpne.pddl.grounding import load_task
from jaxpne.core.plans import format_ipc
from jaxpne.search import SearchConfig
from jaxpne.core.task import Task
from jaxpne.core.validate import validate_plan
from helpers import assert_same_search

LAMPS_DOMAIN = """(define (domain lamps)
  (:requirements :adl :derived-predicates :action-costs)
  (:types room lamp)
  (:predicates (in ?l - lamp ?r - room) (on ?l - lamp) (at ?r - room) (adj ?a ?b - room)
               (lit ?r - room) (broken ?l - lamp) (visited ?r - room))
  (:functions (total-cost) (dist ?a ?b - room))
  (:derived (lit ?r - room) (exists (?l - lamp) (and (in ?l ?r) (on ?l))))
  (:action switch-all
    :parameters (?r - room)
    :precondition (and (at ?r) (not (lit ?r)))
    :effect (and (forall (?l - lamp) (when (and (in ?l ?r) (not (broken ?l))) (on ?l)))
                 (increase (total-cost) 2)))
  (:action smash
    :parameters (?l - lamp)
    :precondition (on ?l)
    :effect (and (broken ?l) (not (on ?l))))
  (:action go
    :parameters (?a ?b - room)
    :precondition (and (at ?a) (or (adj ?a ?b) (adj ?b ?a)) (imply (not (lit ?a)) (visited ?a)))
    :effect (and (not (at ?a)) (at ?b) (visited ?b) (increase (total-cost) (dist ?a ?b)))))
"""

LAMPS_PROBLEM = """(define (problem lamps-1) (:domain lamps)
  (:objects r1 r2 r3 - room l1 l2 l3 l4 - lamp)
  (:init (at r1) (visited r1) (adj r1 r2) (adj r2 r3)
         (in l1 r1) (in l2 r2) (in l3 r2) (in l4 r3)
         (= (dist r1 r2) 5) (= (dist r2 r1) 5) (= (dist r2 r3) 7) (= (dist r3 r2) 7) (= (total-cost) 0))
  (:goal (and (lit r2) (not (at r1)) (not (lit r3))
              (forall (?l - lamp) (imply (broken ?l) (not (on ?l))))))
  (:metric minimize (total-cost)))
"""


@pytest.fixture
def lamps(tmp_path) -> Task:
    (tmp_path / "d.pddl").write_text(LAMPS_DOMAIN)
    (tmp_path / "p.pddl").write_text(LAMPS_PROBLEM)
    return load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")


def state_of(task: Task, atoms) -> np.ndarray:
    return task.derive(bits.pack([task.atom_index(a) for a in atoms], task.num_words))


def test_lamps_grounds_as_counted_by_hand(lamps):
    t = lamps
    # go: (or (adj a b) (adj b a)) is static: r1-r2 and r2-r3 both ways; switch-all: one per room;
    # smash: one per lamp (each can be on)
    assert sorted(t.action_names) == sorted(["(go r1 r2)", "(go r2 r1)", "(go r2 r3)", "(go r3 r2)",
                                             "(switch-all r1)", "(switch-all r2)", "(switch-all r3)",
                                             "(smash l1)", "(smash l2)", "(smash l3)", "(smash l4)"])
    # conditional effects: (in ?l ?r) is static, (broken ?l) is not: l1 in r1, l2 and l3 in r2, l4 in r3
    effects = sorted((t.action_names[a], *t.state_atoms(t.cond_add[e]), *t.state_atoms(t.cond_neg[e]))
                     for e, a in enumerate(t.cond_action))
    assert effects == [("(switch-all r1)", "(on l1)", "(broken l1)"), ("(switch-all r2)", "(on l2)", "(broken l2)"),
                       ("(switch-all r2)", "(on l3)", "(broken l3)"), ("(switch-all r3)", "(on l4)", "(broken l4)")]
    # costs: switch-all 2, go (dist a b), smash nothing under the total-cost metric
    costs = dict(zip(t.action_names, t.costs))
    assert costs["(switch-all r2)"] == 2 and costs["(go r1 r2)"] == 5 and costs["(go r3 r2)"] == 7
    assert costs["(smash l1)"] == 0
    # rules: lit (one per lamp of the room: 4), the imply of go per source room (lit a | visited a:
    # 2 rules x 3 rooms), the goal's (not (at r1)) and (not (lit r3)) (1 each), and its forall
    # (not broken | not on, 2 rules x 4 lamps): 4 + 6 + 2 + 8
    assert len(t.axiom_head) == 20
    # sub-goals: (lit r2), the two negations and the four implications
    assert t.num_subgoals == 7
    assert "(not (at r1))" in [t.atoms[i] for i in t.goal_atoms]
    # (not (lit r3)) reads a derived atom negatively: a layer above lit's
    lit_r3 = t.atom_index("(lit r3)")
    not_lit = t.atom_index("(not (lit r3))")
    layer = dict(zip(t.axiom_head.tolist(), t.axiom_layer.tolist()))
    assert layer[not_lit] == layer[lit_r3] + 1


def test_lamps_semantics(lamps):
    t = lamps
    s0 = t.init
    # derived in the initial state: no lamp is on, so nothing is lit; (not (lit r3)) holds
    assert "(lit r1)" not in t.state_atoms(s0) and "(not (lit r3))" in t.state_atoms(s0)
    go12, sw2, sw1 = t.action_index("(go r1 r2)"), t.action_index("(switch-all r2)"), t.action_index("(switch-all r1)")
    assert t.applicable_mask(s0)[go12] and t.applicable_mask(s0)[sw1] and not t.applicable_mask(s0)[sw2]
    s1 = t.successor(s0, go12)
    s2 = t.successor(s1, sw2)
    on = [a for a in t.state_atoms(s2) if a.startswith("(on ")]
    assert on == ["(on l2)", "(on l3)"]  # both lamps of r2, neither broken
    assert "(lit r2)" in t.state_atoms(s2) and not t.applicable_mask(s2)[sw2]  # lit now: not again
    assert t.is_goal(s2)
    # a broken lamp is not switched on: the effect's condition is read in the state before
    broken = state_of(t, ["(at r2)", "(visited r1)", "(visited r2)", "(broken l3)"])
    after = t.successor(broken, sw2)
    assert [a for a in t.state_atoms(after) if a.startswith("(on ")] == ["(on l2)"]
    # go from a dark, unvisited room is refused by the imply; from a lit one it is allowed
    dark = state_of(t, ["(at r2)"])
    assert not t.applicable_mask(dark)[t.action_index("(go r2 r3)")]
    assert t.applicable_mask(state_of(t, ["(at r2)", "(on l2)"]))[t.action_index("(go r2 r3)")]


def test_lamps_plan_validation_and_cost(lamps):
    t = lamps
    plan = [t.action_index("(go r1 r2)"), t.action_index("(switch-all r2)")]
    check = validate_plan(t, plan)
    assert check.ok and check.cost == 7 and "cost 7" in check.message
    assert format_ipc(t, plan).splitlines()[-1] == "; cost = 7 (general cost)"
    # smashing l2 after switching leaves the goal's (not (on l2)) | (not (broken l2)) true (it is off)
    # but lit r2 still holds through l3; smashing both darkens r2: the goal fails on (lit r2)
    smash = [t.action_index("(smash l2)"), t.action_index("(smash l3)")]
    assert validate_plan(t, plan + smash[:1]).ok
    bad = validate_plan(t, plan + smash)
    assert not bad.ok and bad.unmet == ("(lit r2)",)
    # a plan that ends back in r1 fails on the negative goal
    back = validate_plan(t, plan + [t.action_index("(go r2 r1)")])
    assert not back.ok and "(not (at r1))" in back.unmet


@pytest.mark.parametrize("config", [SearchConfig(beta=5, max_nodes=400), SearchConfig(beta=0, max_nodes=300),
                                    pytest.param(SearchConfig.robust(max_nodes=400), marks=pytest.mark.slow)],
                         ids=["pne", "uct", "robust"])
def test_lamps_engines_agree(lamps, config):
    result = assert_same_search(lamps, config)
    assert result.solved and validate_plan(lamps, list(result.plan)).ok


def random_adl_task(seed: int, num_basic: int = 14, num_derived: int = 6, num_actions: int = 16,
                    num_effects: int = 14, num_rules: int = 12) -> Task:
    """A random task with conditional effects and two layers of axioms (layer 1 reads layer 0's atoms
    negatively), for engine agreement; goals mix basic and derived atoms."""
    rng = np.random.default_rng(seed)
    n = num_basic + num_derived
    w = bits.num_words(n)
    basic, derived = np.arange(num_basic), np.arange(num_basic, n)
    low, high = derived[: num_derived // 2], derived[num_derived // 2:]

    def mask(atoms):
        return bits.pack(sorted(set(int(a) for a in atoms)), w)

    def pick(pool, lo, hi):
        return rng.choice(pool, size=int(rng.integers(lo, hi + 1)), replace=False)

    pre_pos = [mask(pick(np.arange(n), 0, 2)) for _ in range(num_actions)]
    pre_neg = [mask(pick(derived, 0, 1)) for _ in range(num_actions)]
    add = [mask(pick(basic, 0, 2)) for _ in range(num_actions)]
    delete = [mask(pick(basic, 0, 2)) for _ in range(num_actions)]
    # at most 4 effects per action: every seed packs to the same shapes (one compilation for all)
    cond_action = np.sort(rng.permutation(np.repeat(np.arange(num_actions), 4))[:num_effects]).astype(np.int32)
    cond = [(mask(pick(basic, 0, 2)), mask(pick(basic, 0, 1)), mask(pick(basic, 1, 2)), mask(pick(basic, 0, 1)))
            for _ in range(num_effects)]
    rules = []
    for r in range(num_rules):
        top = r >= num_rules // 2
        head = int(rng.choice(high if top else low))
        pos = pick(np.concatenate([basic, low]) if top else basic, 1, 2)
        neg = pick(low if top else basic, 0, 1)
        rules.append((head, mask(pos), mask(neg), 1 if top else 0))
    rules.sort(key=lambda r: r[3])
    init = mask(pick(basic, 2, 4))
    goal = mask(list(pick(basic, 1, 2)) + list(pick(derived, 1, 1)))
    stack = lambda rows: np.array(rows, dtype=np.uint32).reshape(len(rows), w)  # noqa: E731
    task = Task(name=f"adl-{seed}", atoms=tuple(f"(p{i})" for i in range(n)),
                action_names=tuple(f"(act{a})" for a in range(num_actions)),
                action_schemas=tuple("act" for _ in range(num_actions)), action_args=tuple(() for _ in range(num_actions)),
                pre_pos=stack(pre_pos), pre_neg=stack(pre_neg), add=stack(add), delete=stack(delete),
                init=init, goal=goal, cond_action=cond_action,
                cond_pos=stack([c[0] for c in cond]), cond_neg=stack([c[1] for c in cond]),
                cond_add=stack([c[2] for c in cond]), cond_del=stack([c[3] for c in cond]),
                axiom_head=np.array([r[0] for r in rules], np.int32), axiom_pos=stack([r[1] for r in rules]),
                axiom_neg=stack([r[2] for r in rules]), axiom_layer=np.array([r[3] for r in rules], np.int32),
                derived=mask(derived))
    object.__setattr__(task, "init", task.derive(task.init))
    return task


COUNTER_DOMAIN = """(define (domain counter)
  (:requirements :adl)
  (:types level)
  (:constants l1 - level)
  (:predicates (cnt ?l - level) (next ?a ?b - level) (same ?a ?b - level) (mark ?l - level))
  (:action inc
    :parameters ()
    :precondition (and)
    :effect (and (forall (?a ?b - level) (when (and (cnt ?a) (next ?a ?b)) (and (cnt ?b) (not (cnt ?a)))))
                 (forall (?a - level) (when (and (same ?a ?a) (cnt ?a)) (mark ?a)))
                 (forall (?b - level) (when (and (next l1 ?b) (cnt ?b)) (mark ?b))))))
"""

COUNTER_PROBLEM = """(define (problem counter-1) (:domain counter)
  (:objects l0 l2 l3 - level)
  (:init (cnt l0) (next l0 l1) (next l1 l2) (next l2 l3) (same l0 l0) (same l1 l2))
  (:goal (cnt l3)))
"""


def test_quantified_effects_keep_only_what_static_atoms_allow(tmp_path):
    """A quantified conditional effect is grounded for the objects its condition's static atoms allow
    (two variables, a repeated one, a constant), in the order of the objects, the rest as counted here."""
    (tmp_path / "d.pddl").write_text(COUNTER_DOMAIN)
    (tmp_path / "p.pddl").write_text(COUNTER_PROBLEM)
    t = load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    effects = [(t.state_atoms(t.cond_pos[e]), t.state_atoms(t.cond_add[e]), t.state_atoms(t.cond_del[e]))
               for e in range(len(t.cond_action))]
    # (next ?a ?b): the pairs l0-l1, l1-l2, l2-l3, in the order of the objects (the constant l1, then
    # l0 l2 l3), each effect's adds before its deletes; (same ?a ?a): l0 only ((same l1 l2) names two
    # objects); (next l1 ?b): l2 only
    assert effects == [
        (["(cnt l1)"], ["(cnt l2)"], []), (["(cnt l0)"], ["(cnt l1)"], []), (["(cnt l2)"], ["(cnt l3)"], []),
        (["(cnt l1)"], [], ["(cnt l1)"]), (["(cnt l0)"], [], ["(cnt l0)"]), (["(cnt l2)"], [], ["(cnt l2)"]),
        (["(cnt l0)"], ["(mark l0)"], []),
        (["(cnt l2)"], ["(mark l2)"], []),
    ]


def test_random_adl_task_semantics_by_hand():
    # one conditional effect, one two-layer axiom chain, checked bit by bit
    t = random_adl_task(0)
    for s in range(5):
        state = t.init
        for a in np.random.default_rng(s).integers(0, t.num_actions, size=6):
            nxt = t.successor(state, int(a))
            fired = t.fired_effects(state) & (t.cond_action == a)
            adds = t.add[a] | np.bitwise_or.reduce(t.cond_add[fired], axis=0) if fired.any() else t.add[a]
            dels = t.delete[a] | np.bitwise_or.reduce(t.cond_del[fired], axis=0) if fired.any() else t.delete[a]
            basic_part = ((state & ~dels) | adds) & ~t.derived
            assert np.array_equal(nxt & ~t.derived, basic_part)
            # every derived atom is true iff one of its rules fires on the final state, read by layer
            for head in set(t.axiom_head.tolist()):
                rules = np.flatnonzero(t.axiom_head == head)
                holds = any(bits.contains(nxt, t.axiom_pos[r]) and bits.disjoint(nxt, t.axiom_neg[r]) for r in rules)
                assert holds == (head in bits.unpack(nxt)), (s, head)
            state = nxt


def test_successors_of_many_actions_at_once_as_each_by_definition(lamps):
    """``Task.successors`` of a list of actions (repeats included) row by row as the definition gives
    each: the action's adds and deletes and those of its effects whose condition holds before it."""
    for t in (lamps, random_adl_task(0), random_adl_task(1)):
        rng = np.random.default_rng(0)
        state = t.init
        for _ in range(6):
            actions = np.concatenate([np.arange(t.num_actions), rng.integers(0, t.num_actions, size=3)])
            got = t.successors(state, actions)
            for row, a in zip(got, actions):
                fired = [e for e in range(len(t.cond_action)) if t.cond_action[e] == a
                         and bits.contains(state, t.cond_pos[e]) and bits.disjoint(state, t.cond_neg[e])]
                adds, dels = t.add[a].copy(), t.delete[a].copy()
                for e in fired:
                    adds |= t.cond_add[e]
                    dels |= t.cond_del[e]
                assert np.array_equal(row, t.derive(((state & ~dels) | adds)[None])[0])
            state = got[rng.integers(0, t.num_actions)]


@pytest.mark.parametrize("seed", [0] + [pytest.param(s, marks=pytest.mark.slow) for s in range(1, 8)])
@pytest.mark.parametrize("config", [SearchConfig(beta=3, max_nodes=300), SearchConfig.robust(max_nodes=300)],
                         ids=["pne", "robust"])
def test_random_adl_engines_agree(seed, config):
    assert_same_search(random_adl_task(seed), config)


def test_plan_json_reports_cost(tmp_path, capsys):
    from jaxpne.cli import main

    (tmp_path / "d.pddl").write_text(LAMPS_DOMAIN)
    (tmp_path / "p.pddl").write_text(LAMPS_PROBLEM)
    out = tmp_path / "plan.txt"
    code = main(["plan", str(tmp_path / "d.pddl"), str(tmp_path / "p.pddl"), "--mode", "robust", "--json",
                 "--plan-out", str(out)])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    task = load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    plan = [task.action_index(n) for n in data["plan"]]
    assert data["cost"] == task.plan_cost(plan) and validate_plan(task, plan).ok
    assert out.read_text().splitlines()[-1] == f"; cost = {data['cost']} (general cost)"

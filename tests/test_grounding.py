"""Grounding: every generated, IPC (-m ipc) and bearing task grounds; the ground actions match pyperplan's."""

import numpy as np
import pytest

from conftest import IPC_BENCHMARKS, IPC_COUNT, ipc_params, ipc_problems
from jaxpne.core import bits
from jaxpne.problems.bearing import bearing_task
from jaxpne.pddl.grounding import load_task
from jaxpne.core.task import task_from_sets

IPC_PROBLEMS = ipc_problems()

# (generator, seed, sizes): every domain at a few sizes, small enough for pyperplan's grounder
GENERATED = [
    ("blocksworld", 0, {"blocks": 4}), ("blocksworld", 1, {"blocks": 7}),
    ("gripper", 0, {}), ("gripper", 1, {"balls": 6, "rooms": 3}),
    ("logistics", 0, {}), ("logistics", 2, {"cities": 3, "locations": 3, "packages": 4, "airplanes": 2}),
    ("miconic", 0, {}), ("miconic", 1, {"floors": 8, "passengers": 5}),
    ("visitall", 0, {}), ("visitall", 3, {"width": 5, "height": 4}),
]
GENERATED_IDS = [f"{n}-s{seed}-" + "-".join(f"{k}{v}" for k, v in sizes.items()) for n, seed, sizes in GENERATED]


def check_grounded_arrays(task):
    assert task.num_actions > 0 and task.num_subgoals > 0
    assert task.pre_pos.shape == (task.num_actions, bits.num_words(task.num_atoms))
    assert len(set(task.action_names)) == task.num_actions
    # unused high bits stay zero
    spare = task.num_words * 32 - task.num_atoms
    if spare:
        high = np.uint32(((1 << spare) - 1) << (32 - spare))
        for arr in (task.pre_pos, task.pre_neg, task.add, task.delete):
            assert not (arr[:, -1] & high).any()


@pytest.mark.parametrize("name,seed,sizes", GENERATED, ids=GENERATED_IDS)
def test_generated_task_grounds_consistently(generated, name, seed, sizes):
    check_grounded_arrays(load_task(*generated(name, seed, **sizes)))


@pytest.mark.ipc
def test_ipc_benchmarks_present(ipc_dir):
    assert len(IPC_PROBLEMS) == IPC_COUNT, f"expected {IPC_COUNT} problems under {IPC_BENCHMARKS}"


@pytest.mark.ipc
@pytest.mark.parametrize("domain,problem", ipc_params(IPC_PROBLEMS))
def test_ipc_benchmark_grounds_consistently(ipc_dir, domain, problem):
    check_grounded_arrays(load_task(domain, problem))


def _pyperplan_ops(domain, problem):
    from pyperplan import grounding
    from pyperplan.pddl.parser import Parser

    parser = Parser(str(domain), str(problem))
    dom = parser.parse_domain()
    prob = parser.parse_problem(dom)
    task = grounding.ground(prob, remove_statics_from_initial_state=True, remove_irrelevant_operators=False)
    return {op.name.lower(): op for op in task.operators}, {f.lower() for f in task.facts}


# pyperplan grounds every type-correct action whose static preconditions hold; jaxpne additionally
# drops actions that are not relaxed-reachable. So: ours ⊆ theirs, every op they have and we lack has a
# precondition we proved unreachable, and shared ops have the same preconditions and effects.
IPC_CROSS_CHECK = [p for p in IPC_PROBLEMS if p[0].parent.name in {"gripper", "logistics00", "satellite", "miconic",
                                                                   "visitall", "blocks"}
                   and not p[1].name.startswith(("s30", "s20", "p12", "problem11", "probLOGISTICS-15"))]


@pytest.mark.parametrize("name,seed,sizes", GENERATED, ids=GENERATED_IDS)
def test_generated_ground_actions_match_pyperplan(generated, name, seed, sizes):
    check_against_pyperplan(*generated(name, seed, **sizes))


@pytest.mark.ipc
@pytest.mark.parametrize("domain,problem", ipc_params(IPC_CROSS_CHECK))
def test_ipc_ground_actions_match_pyperplan(ipc_dir, domain, problem):
    check_against_pyperplan(domain, problem)


def check_against_pyperplan(domain, problem):
    task = load_task(domain, problem)
    theirs, their_facts = _pyperplan_ops(domain, problem)
    ours = set(task.action_names)
    assert ours <= set(theirs), sorted(ours - set(theirs))[:5]
    reachable_state_atoms = set(task.atoms)
    for name in set(theirs) - ours:
        pre = {p.lower() for p in theirs[name].preconditions}
        assert not pre <= reachable_state_atoms, f"{name} is relaxed-reachable but missing"
    for a, name in enumerate(task.action_names):
        op = theirs[name]
        pre = set(task.state_atoms(task.pre_pos[a]))
        add = set(task.state_atoms(task.add[a]))
        delete = set(task.state_atoms(task.delete[a]))
        assert pre == {p.lower() for p in op.preconditions}, name
        # Compare the effect on states where the action applies: (s - del) | add, so an added
        # precondition changes nothing and a deleted-and-added atom stays (pyperplan drops both).
        their_add, their_del = {x.lower() for x in op.add_effects}, {x.lower() for x in op.del_effects}
        assert add - pre == their_add - pre, name
        assert delete - add == their_del - their_add, name


@pytest.mark.ipc
def test_ipc_blocks_counts_by_hand(ipc_dir):
    # 4 blocks: on 16 + ontable 4 + clear 4 + holding 4 + handempty 1 = 29 atoms;
    # pick-up 4 + put-down 4 + stack 16 + unstack 16 = 40 (stack x x is reachable in the relaxation)
    # (the generated domains' counts: tests/test_generators.py)
    task = load_task(ipc_dir / "blocks/domain.pddl", ipc_dir / "blocks/probBLOCKS-4-0.pddl")
    assert (task.num_atoms, task.num_actions) == (29, 40)


@pytest.mark.parametrize("b", range(1, 10))
def test_bearing_task_grounds(b):
    task = bearing_task(b)
    assert task.num_subgoals == 6 * b
    assert len(task.schema_names) == 17
    assert not task.is_goal(task.init)


def test_grounding_is_deterministic(generated):
    d, p = generated("logistics", 2, cities=3, locations=3, packages=4, airplanes=2)
    t1, t2 = load_task(d, p), load_task(d, p)
    assert t1.action_names == t2.action_names and t1.atoms == t2.atoms
    for f in ("pre_pos", "pre_neg", "add", "delete", "init", "goal"):
        assert np.array_equal(getattr(t1, f), getattr(t2, f))


def test_negative_preconditions_and_equality(tmp_path):
    from pathlib import Path

    data = Path(__file__).parent / "data"
    task = load_task(data / "mini-domain.pddl", data / "mini-problem.pddl")
    # stack ?x ?x is excluded by (not (= ?x ?y)): 3 * 2 stacks
    assert sum(s == "stack" for s in task.action_schemas) == 6
    paint_a = task.action_index("(paint a)")
    assert task.state_atoms(task.pre_neg[paint_a]) == ["(painted a)"]
    assert task.applicable_mask(task.init)[paint_a]
    after = task.successor(task.init, paint_a)
    assert not task.applicable_mask(after)[paint_a]


def test_root_type_object_is_no_constraint(tmp_path):
    # `?x - object` is legal PDDL (unified-planning writes it for untyped problems); pddl 0.5.1
    # refuses the root type on a term, so the front end reads it as untyped. my-object stays a name.
    typed = """(define (domain d) (:requirements :strips :typing)
      (:predicates (at ?x - object) (my-object ?x - object))
      (:action go :parameters (?x - object ?y - object) :precondition (and (at ?x) (my-object ?y))
        :effect (and (not (at ?x)) (at ?y))))"""
    problem = """(define (problem p) (:domain d) (:objects a b - object)
      (:init (at a) (my-object b)) (:goal (and (at b))))"""
    (tmp_path / "d.pddl").write_text(typed)
    (tmp_path / "p.pddl").write_text(problem)
    task = load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    # my-object is static (compiled away): only ?y = b remains; ?x ranges over a and b
    assert set(task.action_names) == {"(go a b)", "(go b b)"} and task.num_subgoals == 1


def test_task_from_sets_semantics():
    task = task_from_sets(["p", "q", "r"], [("(a)", ["p"], ["q"], ["p"]), ("(b)", ["q"], ["r"], [], ["p"])],
                          init=["p"], goal=["r"])
    s = task.init
    assert task.applicable_mask(s).tolist() == [True, False]
    s = task.successor(s, 0)
    assert task.state_atoms(s) == ["q"] and task.applicable_mask(s).tolist() == [False, True]
    assert task.is_goal(task.successor(s, 1))


def test_inspection_table_readings():
    from jaxpne.problems.bearing import domain_text

    # declared once, needed by both place-hi, deleted by both place-hi, added by both pick-hi
    assert "hi-clear" not in domain_text() and domain_text(hi_capacity_one=True).count("(hi-clear)") == 7
    unlimited, one = bearing_task(2), bearing_task(2, hi_capacity_one=True)
    assert one.num_atoms == unlimited.num_atoms + 1 and one.num_actions == unlimited.num_actions
    # With capacity one, a second bearing cannot be placed for inspection while the first lies there.
    place = one.action_index("(place-hi-side r2 be2)")
    assert "(hi-clear)" in one.state_atoms(one.pre_pos[place])
    assert "(hi-clear)" not in unlimited.atoms


def test_pack_rows_matches_pack_row_by_row():
    rng = np.random.default_rng(3)
    for num_atoms in (1, 31, 32, 33, 200):
        words = bits.num_words(num_atoms)
        rows = [list(rng.integers(0, num_atoms, size=rng.integers(0, 6))) for _ in range(40)]
        rows.append([num_atoms - 1, num_atoms - 1])  # a repeated index sets its bit once
        rows.append([])
        expected = np.stack([bits.pack(r, words) for r in rows])
        assert np.array_equal(bits.pack_rows(rows, words), expected)
    assert bits.pack_rows([], 3).shape == (0, 3)


def test_row_sets_pack_as_pack_rows_and_back():
    rng = np.random.default_rng(4)
    for num_atoms in (1, 31, 32, 33, 200):
        words = bits.num_words(num_atoms)
        rows = [list(rng.integers(0, num_atoms, size=rng.integers(0, 6))) for _ in range(40)]
        rows += [[num_atoms - 1, num_atoms - 1], []]
        packed = bits.pack_rows(rows, words)
        sets = bits.RowSets.from_lists(rows, words)
        assert np.array_equal(sets.dense(), packed)
        assert np.array_equal(bits.RowSets.from_dense(packed).dense(), packed)
        assert [sorted(set(sets.row(r).tolist())) for r in range(len(rows))] == [sorted(set(r)) for r in rows]
    assert bits.RowSets.from_lists([], 3).dense().shape == (0, 3)
    with pytest.raises(ValueError):
        bits.RowSets(np.array([0, 1]), np.array([32]), 1)  # atom 32 is past one word


def _packed_copy(task):
    from dataclasses import replace

    return replace(task, **{f: getattr(task, f).copy() for f in ("pre_pos", "pre_neg", "add", "delete")})


def test_ground_task_packs_its_matrices_on_first_use_only(generated):
    from jaxpne.core.stats import task_summary

    task = load_task(*generated("logistics", 2, cities=3, locations=3, packages=4, airplanes=2))
    assert not any(task.is_packed(f) for f in ("pre_pos", "pre_neg", "add", "delete"))
    summary = task_summary(task, 300)  # what `jaxpne ground` prints: applicability and successors on index sets
    assert not any(task.is_packed(f) for f in ("pre_pos", "pre_neg", "add", "delete"))
    dense = _packed_copy(task)  # packs them (replace reads every field) into a task that tests on words
    assert dense.is_packed("pre_pos") and task.is_packed("pre_pos")
    assert task_summary(dense, 300) == summary
    fresh = load_task(*generated("logistics", 2, cities=3, locations=3, packages=4, airplanes=2))
    rng = np.random.default_rng(0)
    for _ in range(50):  # random states: the index-set test and successors agree with the words'
        state = rng.integers(0, 2**32, size=task.num_words, dtype=np.uint64).astype(np.uint32)
        spare = task.num_words * 32 - task.num_atoms
        state[-1] &= np.uint32((1 << (32 - spare)) - 1)  # unused high bits stay zero
        assert np.array_equal(fresh.applicable_mask(state), dense.applicable_mask(state))
        a = int(rng.integers(task.num_actions))
        assert np.array_equal(fresh.successor(state, a), dense.successor(state, a))
    assert not fresh.is_packed("pre_pos")


def _largest_branching_exploring_all(task, max_states):
    """The exploration as it was, keeping every successor of every explored state."""
    from collections import deque

    seen, queue, largest, explored = {task.init.tobytes()}, deque([task.init]), 0, 0
    while queue and explored < max_states:
        state = queue.popleft()
        explored += 1
        applicable = np.flatnonzero(task.applicable_mask(state))
        largest = max(largest, len(applicable))
        for a in applicable:
            nxt = task.successor(state, a)
            if nxt.tobytes() not in seen:
                seen.add(nxt.tobytes())
                queue.append(nxt)
    return largest, explored


@pytest.mark.parametrize("max_states", [0, 1, 7, 60, 400])
def test_largest_branching_keeps_only_the_states_it_explores(generated, max_states):
    from jaxpne.core.stats import largest_branching

    for name, sizes in (("gripper", {"balls": 6, "rooms": 3}), ("visitall", {"width": 5, "height": 4})):
        task = load_task(*generated(name, 1, **sizes))
        assert largest_branching(task, max_states) == _largest_branching_exploring_all(task, max_states)


def _write_pddl(tmp_path, domain, problem):
    d, p = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    d.write_text(domain)
    p.write_text(problem)
    return d, p


def test_ground_action_limit_counts_what_reachability_grounds(tmp_path):
    from hostile_cases import EXPLODING_DOMAIN, EXPLODING_PROBLEM, LOOSE_DOMAIN, LOOSE_PROBLEM
    from jaxpne.core.errors import PlanningInputError
    from jaxpne.pddl.grounding import ground
    from jaxpne.core.limits import ground_action_bound
    from jaxpne.pddl.frontend import load_lifted

    loose = load_lifted(*_write_pddl(tmp_path, LOOSE_DOMAIN, LOOSE_PROBLEM))
    assert sum(ground_action_bound(loose).values()) == 60 ** 4
    assert ground(loose, max_ground_actions=1).num_actions == 1  # the bound is far above the limit, the task fits
    wide = load_lifted(*_write_pddl(tmp_path, EXPLODING_DOMAIN, EXPLODING_PROBLEM))
    with pytest.raises(PlanningInputError, match=r"reaches 12,960,000 ground actions.*--max-ground-actions 2,000,000"):
        ground(wide, max_ground_actions=2_000_000)  # counted before they are built: refused at once
    # a schema whose bindings go through an inequality is counted binding by binding
    domain = EXPLODING_DOMAIN.replace(":precondition (lit ?a)", ":precondition (and (lit ?a) (not (= ?a ?b)))")
    domain = domain.replace("(:requirements :strips :typing)", "(:requirements :strips :typing :equality)")
    small = EXPLODING_PROBLEM.replace(" ".join(f"n{i}" for i in range(60)), "n0 n1 n2 n3")
    small = small.replace(" ".join(f"(lit n{i})" for i in range(60)), "(lit n0) (lit n1) (lit n2) (lit n3)")
    lifted = load_lifted(*_write_pddl(tmp_path, domain, small))
    exact = 4 * 3 * 4 * 4  # ?a lit, ?b another node, ?c and ?d any
    assert ground(lifted, max_ground_actions=exact).num_actions == exact
    with pytest.raises(PlanningInputError, match=f"reaches {exact:,} ground actions"):
        ground(lifted, max_ground_actions=exact - 1)


def test_ground_task_does_not_depend_on_the_hash_seed(generated):
    import os
    import subprocess
    import sys
    from pathlib import Path

    d, p = generated("logistics", 2, cities=3, locations=3, packages=4, airplanes=2)
    code = ("import hashlib, sys; from jaxpne.pddl.grounding import load_task; t = load_task(sys.argv[1], sys.argv[2]); "
            "h = hashlib.sha256(repr((t.atoms, t.action_names, t.action_args)).encode()); "
            "[h.update(getattr(t, f).tobytes()) for f in ('pre_pos', 'pre_neg', 'add', 'delete', 'init', 'goal')]; "
            "print(h.hexdigest())")
    root = str(Path(__file__).resolve().parent.parent)
    digests = {subprocess.run([sys.executable, "-c", code, str(d), str(p)], capture_output=True, text=True, check=True,
                              env=dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=root)).stdout
               for seed in ("1", "2", "3")}
    assert len(digests) == 1, digests


def test_join_with_constants_and_repeated_variables(tmp_path):
    """The hash join on bound argument positions: a precondition with a constant, one with a repeated
    variable and a chain of shared variables ground exactly the bindings a brute-force enumeration of
    every parameter tuple finds (the expected set is written out by brute force over the facts here,
    not by the grounder)."""
    import itertools

    objs = ["a", "b", "c", "d"]
    edges = {("a", "b"), ("b", "c"), ("c", "c"), ("d", "a"), ("b", "b")}
    marked = {"b", "c"}
    (tmp_path / "d.pddl").write_text("""(define (domain j) (:requirements :strips :typing)
  (:types node) (:constants c - node)
  (:predicates (e ?x ?y - node) (m ?x - node) (loop ?x - node) (done ?x ?y ?z - node))
  (:action walk :parameters (?x ?y ?z - node)
    :precondition (and (e ?x ?y) (e ?y ?z) (m ?y) (e ?z c))
    :effect (done ?x ?y ?z))
  (:action self :parameters (?x - node)
    :precondition (e ?x ?x) :effect (loop ?x)))""")
    init = " ".join(f"(e {u} {v})" for u, v in sorted(edges)) + " " + " ".join(f"(m {u})" for u in sorted(marked))
    (tmp_path / "p.pddl").write_text(f"""(define (problem q) (:domain j)
  (:objects a b d - node) (:init {init}) (:goal (loop c)))""")
    task = load_task(tmp_path / "d.pddl", tmp_path / "p.pddl")
    walk = {(x, y, z) for x, y, z in itertools.product(objs, repeat=3)
            if (x, y) in edges and (y, z) in edges and y in marked and (z, "c") in edges}
    self_loops = {(x,) for x in objs if (x, x) in edges}
    got = {(s, args) for s, args in zip(task.action_schemas, task.action_args)}
    assert got == {("walk", w) for w in walk} | {("self", s) for s in self_loops}
    assert walk and self_loops  # the case is not empty

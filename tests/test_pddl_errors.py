"""Bad input gets a clear error naming the file, the line or object, and the construct."""

from pathlib import Path

import pytest

from jaxpne.core.errors import PlanningInputError, UnsolvableError
from jaxpne.pddl.grounding import load_task

DATA = Path(__file__).parent / "data"
DOMAIN = (DATA / "mini-domain.pddl").read_text()
PROBLEM = (DATA / "mini-problem.pddl").read_text()


def _write(tmp_path, domain=DOMAIN, problem=PROBLEM):
    d, p = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    d.write_text(domain)
    p.write_text(problem)
    return d, p


def _sub(text, old, new):
    assert old in text, f"test fixture lacks {old!r}"
    return text.replace(old, new, 1)


# (case id, domain edit or None, problem edit or None, which file, expected words, expected line)
STRIPS_HEAD = "(:requirements :strips :typing :negative-preconditions :equality)"
CASES = [
    ("syntax-missing-paren", ("(not (handempty))))", "(not (handempty)))"), None, "domain",
     ["syntax error", "unexpected"], 11),
    ("syntax-bad-token-problem", None, ("(:objects a b c - block)", "(:objects a b c - block"), "problem",
     ["syntax error"], 4),
    ("unknown-predicate-pre", ("(and (clear ?x) (ontable ?x) (handempty))",
                               "(and (clear ?x) (on-table ?x) (handempty))"), None, "domain",
     ["action pickup", "undeclared predicate on-table"], 7),
    ("unknown-predicate-effect", (":effect (painted ?x)))", ":effect (colored ?x)))"), None, "domain",
     ["action paint", "undeclared predicate colored"], 15),
    ("wrong-arity", ("(holding ?x) (clear ?y) (not", "(holding ?x ?y) (clear ?y) (not"), None, "domain",
     ["action stack", "holding takes 1 argument", "got 2"], 11),
    ("wrong-arity-goal", None, ("(painted c)", "(painted c a)"), "problem", ["goal", "painted takes 1"], 5),
    ("undeclared-param-type", (":parameters (?x - block)\n    :precondition (and (clear ?x) (not",
                               ":parameters (?x - brick)\n    :precondition (and (clear ?x) (not"), None,
     "domain", ["brick"], None),
    ("undeclared-predicate-type", ("(painted ?x - block))", "(painted ?x - colour))"), None, "domain",
     ["colour"], 6),
    ("undeclared-object-init", None, ("(clear c) (handempty)", "(clear d) (handempty)"), "problem",
     ["initial state", "undeclared object", "d"], 4),
    ("undeclared-object-goal", None, ("(painted c)", "(painted z)"), "problem",
     ["goal", "undeclared object", "z"], 5),
    ("object-wrong-type", None, ("(ontable c)", "(ontable floor)"), "problem",
     ["argument floor of ontable has type table", "expects block"], 4),
    ("undeclared-object-type", None, ("(:objects a b c - block)", "(:objects a b - block c - brick)"),
     "problem", ["brick"], None),
    ("variable-not-parameter", (":effect (painted ?x)))", ":effect (painted ?y)))"), None, "domain",
     ["action paint", "variable ?y is not a parameter"], 15),
    ("requirement-fluents", (STRIPS_HEAD, "(:requirements :strips :typing :fluents)"), None, "domain",
     ["unsupported requirement :fluents", "numeric"], 2),
    ("requirement-durative", (STRIPS_HEAD, "(:requirements :strips :durative-actions)"), None, "domain",
     ["unsupported requirement :durative-actions", "temporal"], 2),
    ("negated-effect-compound", (":effect (painted ?x)))", ":effect (not (and (painted ?x)))))"), None, "domain",
     ["syntax error"], 18),
    ("empty-goal", None, ("(:goal (and (on a b) (painted c))))", "(:goal (and)))"), "problem",
     ["goal is empty"], 5),
    ("domain-mismatch", None, ("(:domain mini)", "(:domain maxi)"), "problem",
     ["problem is for domain maxi", "defines mini"], 2),
    # the parser keeps one of two equal parameter names; the other variables then looked undeclared
    ("repeated-parameter", ("    :parameters (?x - block ?y - block)\n",
                            "    :parameters (?x - block\n                 ?x - block)\n"), None, "domain",
     ["action stack", "parameter ?x is repeated in :parameters", "first at line 12"], 13),
    # the parser keeps both declarations, one of them silently won and an action took the blame
    ("predicate-declared-twice", ("(holding ?x - block) (handempty)",
                                  "(holding ?x - block) (handempty)\n               (clear ?x ?y - block)"),
     None, "domain", ["predicate clear is declared twice", "1 argument(s) at line 5", "2 at line 7"], 7),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_reported_with_location(tmp_path, case):
    _, dom_edit, prob_edit, which, words, line = case
    domain = _sub(DOMAIN, *dom_edit) if dom_edit else DOMAIN
    problem = _sub(PROBLEM, *prob_edit) if prob_edit else PROBLEM
    d, p = _write(tmp_path, domain, problem)
    with pytest.raises(PlanningInputError) as info:
        load_task(d, p)
    err = info.value
    message = str(err)
    assert err.file == str(d if which == "domain" else p), message
    for w in words:
        assert w in message, f"{w!r} not in {message!r}"
    if line is not None:
        assert err.line == line, message


def test_the_unedited_fixture_loads():
    # control for the table above: without its edit each case's files load, so every error reported
    # there comes from the edit (each edit's old text is checked to be present by _sub)
    task = load_task(DATA / "mini-domain.pddl", DATA / "mini-problem.pddl")
    assert task.num_actions > 0 and not task.is_goal(task.init) and not task.notes


def test_missing_file_is_named(tmp_path):
    with pytest.raises(PlanningInputError, match="no such file"):
        load_task(tmp_path / "nope.pddl", DATA / "mini-problem.pddl")


def test_unreachable_goal_is_unsolvable(tmp_path):
    # nothing adds (ontable ?x) once picked... but the goal asks for holding two blocks at once is
    # still relaxed-reachable; ask for an atom no action can add instead.
    d, p = _write(tmp_path, problem=_sub(PROBLEM, "(painted c)", "(ontable c) (on c c)"))
    with pytest.raises(UnsolvableError, match=r"\(on c c\)"):
        load_task(d, p)


def test_goal_already_true_grounds_with_goal_satisfied(tmp_path):
    d, p = _write(tmp_path, problem=_sub(PROBLEM, "(and (on a b) (painted c))", "(and (clear a) (handempty))"))
    task = load_task(d, p)
    assert task.is_goal(task.init) and task.num_subgoals == 2


def test_uppercase_keywords_and_names_are_accepted(tmp_path):
    d, p = _write(tmp_path, problem=PROBLEM.upper())
    task = load_task(d, p)
    assert "(on a b)" in task.atoms


def test_used_but_undeclared_supported_requirements_are_accepted_with_a_note(tmp_path):
    # IPC files often use :typing or :equality without declaring them; those are supported, so jaxpne
    # accepts them and says so (the line numbers of later errors stay right: same line).
    d, p = _write(tmp_path, domain=_sub(DOMAIN, STRIPS_HEAD, "(:requirements :strips)"))
    task = load_task(d, p)
    assert sum(s == "stack" for s in task.action_schemas) == 6  # (not (= ?x ?y)) still applied
    assert any(":typing" in n for n in task.notes) and any(":equality" in n for n in task.notes)
    d, p = _write(tmp_path, domain=_sub(_sub(DOMAIN, STRIPS_HEAD, "(:requirements :strips)"),
                                        "(painted ?x)))", "(painted ?z)))"))
    with pytest.raises(PlanningInputError) as info:
        load_task(d, p)
    assert info.value.line == 15  # the line of (:action paint, as without the inserted requirement


def test_optional_action_fields_and_comments(tmp_path):
    # :precondition and :effect are optional in PDDL (the pddl library crashes without them), and a
    # comment mentioning a construct is no construct.
    domain = """(define (domain opt) ; (when ...) in a comment is fine
  (:requirements :strips)
  (:predicates (lit) (seen))
  (:action light :parameters () :effect (lit))     ; no precondition
  (:action look :parameters () :precondition (lit)) ; no effect
  (:action note :parameters () :precondition (lit) :effect (seen)))
"""
    problem = "(define (problem opt1) (:domain opt) (:init) (:goal (and (lit) (seen))))\n"
    d, p = _write(tmp_path, domain, problem)
    task = load_task(d, p)
    assert task.action_names == ("(light)", "(look)", "(note)")
    assert task.state_atoms(task.pre_pos[0]) == [] and task.state_atoms(task.add[1]) == []


def test_ipc_quirks_empty_requirements_and_late_types(tmp_path):
    # `(:requirements)` (IPC 2002 depot) and :types after :predicates (IPC rovers) are legal PDDL
    # that the parser refuses as they stand; an atom deleted and added by one action stays true.
    domain = """(define (domain quirks) (:requirements)
  (:predicates (at ?x - rover ?w - place)
               (free ?x - rover))
  (:types rover place)
  (:action go :parameters (?x - rover ?a - place ?b - place)
    :precondition (and (at ?x ?a) (free ?x))
    :effect (and (not (at ?x ?a)) (at ?x ?b) (not (free ?x)) (free ?x))))
"""
    problem = "(define (problem q1) (:domain quirks) (:objects r - rover a b - place) (:init (at r a) (free r)) (:goal (at r b)))\n"
    d, p = _write(tmp_path, domain, problem)
    task = load_task(d, p)
    go = task.action_index("(go r a b)")
    assert "(free r)" in task.state_atoms(task.successor(task.init, go))
    bad = domain.replace("(at ?x ?b) (not", "(at ?x ?b ?x) (not")
    d, p = _write(tmp_path, bad, problem)
    with pytest.raises(PlanningInputError) as info:
        load_task(d, p)
    assert info.value.line == 5 and "at takes 2 argument" in str(info.value)  # lines unchanged by the move


COSTS_DOMAIN = _sub(_sub(_sub(DOMAIN, STRIPS_HEAD, STRIPS_HEAD[:-1] + " :action-costs)"),
                         "(painted ?x - block))", "(painted ?x - block)) (:functions (total-cost) (fuel))"),
                    ":effect (painted ?x)))", ":effect (and (painted ?x) (increase (total-cost) 1))))")


@pytest.mark.parametrize("edit, words, line", [
    # beyond action costs, numbers stay refused (docs/errors.md); ADL constructs are accepted (test_adl.py)
    (("(increase (total-cost) 1)", "(increase (fuel) 1)"), ["action paint", "numeric fluents beyond action costs"], 18),
    (("(increase (total-cost) 1)", "(decrease (total-cost) 1)"), ["action paint", "decrease"], None),
    (("(and (painted ?x) (increase (total-cost) 1))", "(when (ontable ?x) (and (painted ?x) (increase (total-cost) 1)))"),
     ["action paint", "cost inside a conditional effect"], 18),
    (("(and (clear ?x) (not (painted ?x)))", "(and (clear ?x) (< (fuel) 3))"), ["action paint", "unsupported construct"],
     None),
])
def test_numbers_beyond_action_costs_are_refused(tmp_path, edit, words, line):
    d, p = _write(tmp_path, _sub(COSTS_DOMAIN, *edit), PROBLEM)
    with pytest.raises(PlanningInputError) as info:
        load_task(d, p)
    for w in words:
        assert w in str(info.value), str(info.value)
    assert info.value.file == str(d)
    if line is not None:
        assert info.value.line == line, str(info.value)


def test_a_metric_other_than_total_cost_is_refused(tmp_path):
    problem = _sub(PROBLEM, "(painted c))))", "(painted c))) (:metric maximize (total-cost)))")
    d, p = _write(tmp_path, COSTS_DOMAIN, problem)
    with pytest.raises(PlanningInputError, match="minimizes \\(total-cost\\) only") as info:
        load_task(d, p)
    assert info.value.file == str(p) and info.value.line == 5


def test_total_cost_without_the_action_costs_requirement_is_read_with_a_note(tmp_path, capsys):
    # IPC 2011 floortile declares (:functions (total-cost)) and increases it, but not :action-costs;
    # Fast Downward reads the costs whatever is declared: so does jaxpne, and says so (CLI note).
    from jaxpne.cli import main

    domain = _sub(_sub(DOMAIN, "(painted ?x - block))", "(painted ?x - block)) (:functions (total-cost))"),
                  ":effect (painted ?x)))", ":effect (and (painted ?x) (increase (total-cost) 5))))")
    problem = _sub(PROBLEM, "(painted c))))", "(painted c))) (:metric minimize (total-cost)))")
    d, p = _write(tmp_path, domain, problem)
    task = load_task(d, p)
    assert task.notes == (f"{d}: uses :action-costs without declaring it; jaxpne accepted it as declared",)
    assert task.action_costs[task.action_index("(paint c)")] == 5
    assert task.action_costs[task.action_index("(pickup a)")] == 0  # no (increase ...): costs nothing
    assert main(["ground", str(d), str(p), "--no-cache"]) == 0
    assert "jaxpne: note: " + task.notes[0] in capsys.readouterr().err
    d, p = _write(tmp_path, domain, PROBLEM)  # without the metric each action costs 1, as declared
    assert not load_task(d, p).has_costs
    bad = _sub(domain, "(increase (total-cost) 5)", "(increase (total-cost) 5) (ontable ?x ?x)")
    d, p = _write(tmp_path, bad, problem)
    with pytest.raises(PlanningInputError) as info:
        load_task(d, p)
    assert info.value.line == 15  # the line of (:action paint: the declared requirement moves no line


STORAGE_LIKE = """(define (domain store) (:requirements :typing)
(:types hoist surface place area - object
        depot - place
        storearea transitarea - area
        area crate - surface)
(:predicates (in ?x - (either storearea crate) ?p - place) (at ?h - hoist ?p - place) (on ?c - crate ?s - surface))
(:action put :parameters (?h - hoist ?c - crate ?s - surface ?p - place)
  :precondition (and (at ?h ?p) (in ?c ?p))
  :effect (on ?c ?s)))
"""


def test_a_type_declared_twice_reads_as_its_lowest_parent(tmp_path):
    # IPC 2006 storage declares area under object, then under surface; Fast Downward gives it both
    # parents, that is area - surface - object. Predicates may take (either ...) arguments.
    from jaxpne.pddl.frontend import load_lifted

    problem = """(define (problem s1) (:domain store)
  (:objects h - hoist s1 s2 - storearea t - transitarea c - crate d - depot)
  (:init (at h d) (in s1 d) (in c d))
  (:goal (on c s1)))
"""
    d, p = _write(tmp_path, STORAGE_LIKE, problem)
    lifted = load_lifted(d, p)
    assert lifted.types["area"] == "surface" and lifted.types["storearea"] == "area"
    assert lifted.predicates["in"][0] == ("crate", "storearea")
    assert lifted.objects_of(("surface",)) == ["c", "s1", "s2", "t"]  # a storearea is a surface
    task = load_task(d, p)
    # ?s - surface takes the crate and every area (storearea, transitarea)
    assert set(task.action_names) == {f"(put h c {s} d)" for s in ("c", "s1", "s2", "t")}
    # a later error keeps its line (7): the repeated name was blanked, not moved
    d, p = _write(tmp_path, _sub(STORAGE_LIKE, ":parameters (?h - hoist", ":parameters (?h - hoister"), problem)
    with pytest.raises(PlanningInputError) as info:
        load_task(d, p)
    assert "hoister" in str(info.value) and info.value.line == 7
    # two parents neither of which is below the other: still refused (one parent per type)
    d, p = _write(tmp_path, _sub(STORAGE_LIKE, "depot - place", "depot - place area - place"), problem)
    with pytest.raises(PlanningInputError, match="area"):
        load_task(d, p)


def test_object_declared_in_types_is_the_root_type(tmp_path):
    # IPC 2011 tidybot writes (:types robot cart object ...): declaring the root type is redundant,
    # and ?o - object takes every object (Fast Downward's reading), also before another typed group.
    domain = """(define (domain tidy) (:requirements :typing)
  (:types robot object cell)
  (:predicates (at ?o - object ?c - cell) (done ?o - object))
  (:action finish :parameters (?o - object ?c - cell ?r - robot)
    :precondition (at ?o ?c)
    :effect (done ?o)))
"""
    problem = """(define (problem t1) (:domain tidy)
  (:objects r - robot o1 - object k1 k2 - cell)
  (:init (at o1 k1) (at r k2))
  (:goal (and (done o1) (done r))))
"""
    d, p = _write(tmp_path, domain, problem)
    task = load_task(d, p)
    assert set(task.action_names) == {"(finish o1 k1 r)", "(finish r k2 r)"} and not task.notes


def test_root_type_is_blanked_only_where_no_other_type_follows_in_linear_time():
    import time

    from jaxpne.pddl.compat import root_type_as_untyped

    text = "(p ?a - object ?b - object ?c - t ?d - object) (q ?x - object ?y - (either t u)) (my-object ?z - object)"
    out = root_type_as_untyped(text)
    assert len(out) == len(text)
    assert out.split() == "(p ?a - object ?b - object ?c - t ?d ) (q ?x - object ?y - (either t u)) (my-object ?z )".split()
    # one list of 2*10^4 groups (generators write o1 - object o2 - object ...): one pass, not one per group
    long = "(:objects " + " ".join(f"o{i} - object" for i in range(20000)) + " k - t)"
    start = time.process_time()
    assert root_type_as_untyped(long) == long  # every group comes before k - t: all kept
    assert time.process_time() - start < 5

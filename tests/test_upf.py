"""jaxpne through unified-planning's own API: problems built with UP's shortcuts or read by UP's PDDL
reader, every plan checked by UP's sequential plan validator, statuses, params and refusals."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
import unified_planning as up
from unified_planning.engines import PlanGenerationResultStatus as Status
from unified_planning.environment import Environment
from unified_planning.exceptions import UPNoSuitableEngineAvailableException, UPValueError
from unified_planning.io import PDDLReader
from unified_planning.shortcuts import (And, AnytimePlanner, BoolType, Equals, Fluent, InstantaneousAction,
                                        IntType, Not, Object, OneshotPlanner, PlanValidator, Problem,
                                        UserType, get_environment)

import jaxpne.apps.upf  # noqa: F401 - registers the engine
from jaxpne.apps.upf import JaxpneEngine, register

DATA = Path(__file__).parent / "data"
get_environment().credits_stream = None  # UP prints each engine's credits on creation


def validate(problem, plan):
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(problem, plan)
    assert result.status == up.engines.ValidationResultStatus.VALID, str(result)


def corridor_problem(rooms=4):
    """A robot in a line of rooms must visit the last one and have painted the first one; built with
    UP's shortcuts, with typing, a negative precondition and an equality."""
    room = UserType("Room")
    at = Fluent("at", BoolType(), r=room)
    adjacent = Fluent("adjacent", BoolType(), a=room, b=room)
    painted = Fluent("painted", BoolType(), r=room)
    move = InstantaneousAction("move", a=room, b=room)
    a, b = move.parameters
    move.add_precondition(at(a))
    move.add_precondition(adjacent(a, b))
    move.add_precondition(Not(Equals(a, b)))
    move.add_effect(at(a), False)
    move.add_effect(at(b), True)
    paint = InstantaneousAction("paint", r=room)
    (r,) = paint.parameters
    paint.add_precondition(at(r))
    paint.add_precondition(Not(painted(r)))
    paint.add_effect(painted(r), True)
    problem = Problem("corridor")
    for f in (at, adjacent, painted):
        problem.add_fluent(f, default_initial_value=False)
    problem.add_actions([move, paint])
    objs = [Object(f"room{i}", room) for i in range(rooms)]
    problem.add_objects(objs)
    problem.set_initial_value(at(objs[0]), True)
    for x, y in zip(objs, objs[1:]):
        problem.set_initial_value(adjacent(x, y), True)
        problem.set_initial_value(adjacent(y, x), True)
    problem.add_goal(And(at(objs[-1]), painted(objs[0])))
    return problem


def test_problem_from_shortcuts_is_solved_and_validated():
    problem = corridor_problem()
    assert JaxpneEngine.supports(problem.kind)
    with OneshotPlanner(name="jaxpne", params={"engine": "reference"}) as planner:
        result = planner.solve(problem)
    assert result.status == Status.SOLVED_SATISFICING and result.engine_name == "jaxpne"
    validate(problem, result.plan)
    # the plan's actions are the problem's own objects, not copies with PDDL names
    assert all(ai.action in problem.actions for ai in result.plan.actions)
    assert result.plan.actions[0].action.name == "paint"
    assert int(result.metrics["L"]) == len(result.plan.actions) and int(result.metrics["D"]) > 1
    assert any("D=" in m.message for m in result.log_messages)


# slow step: a JAX compile of its own; the engine through UP is tested above on its default engine
@pytest.mark.slow
def test_problem_from_pddl_reader_with_jax_engine_and_shortening():
    problem = PDDLReader().parse_problem(str(DATA / "mini-domain.pddl"), str(DATA / "mini-problem.pddl"))
    assert {"NEGATIVE_CONDITIONS", "EQUALITIES"} <= set(problem.kind.features)
    with OneshotPlanner(name="jaxpne", params={"shorten": True, "seed": 3, "engine": "jax"}) as planner:
        result = planner.solve(problem)
    assert result.status == Status.SOLVED_SATISFICING and result.metrics["search_engine"] == "jax"
    validate(problem, result.plan)
    assert int(result.metrics["L"]) <= int(result.metrics["L_search"])


def test_same_seed_same_plan_and_params_reach_the_search():
    problem = corridor_problem(rooms=5)
    plans = []
    for params in ({"engine": "reference", "beta": 5}, {"engine": "reference", "beta": "5"},
                   {"engine": "reference", "beta": 2, "c": "0.5", "kappa": 2, "seed": 7}):
        with OneshotPlanner(name="jaxpne", params=params) as planner:
            result = planner.solve(problem)
        validate(problem, result.plan)
        plans.append((str(result.plan), result.metrics["D"]))
    assert plans[0] == plans[1]  # a string value is the same parameter


def test_node_limit_is_unsolvable_incompletely():
    problem = corridor_problem(rooms=6)
    with OneshotPlanner(name="jaxpne", params={"engine": "reference", "max_nodes": 3}) as planner:
        result = planner.solve(problem)
    assert result.status == Status.UNSOLVABLE_INCOMPLETELY and result.plan is None
    assert result.metrics["reason"] == "node_limit"
    assert any("node limit 3 reached" in m.message for m in result.log_messages)


def _token_problem(relaxed_reachable: bool):
    """a -> b -> c, each step consuming the previous atom. Goal {a, c} is relaxed-reachable but never
    reachable (the tree is finite: exhausted); goal {d} is not even relaxed-reachable."""
    fl = {n: Fluent(n, BoolType()) for n in "abcd"}
    problem = Problem("tokens")
    for f in fl.values():
        problem.add_fluent(f, default_initial_value=False)
    for src, dst in (("a", "b"), ("b", "c")):
        act = InstantaneousAction(f"{src}-to-{dst}")
        act.add_precondition(fl[src])
        act.add_effect(fl[src], False)
        act.add_effect(fl[dst], True)
        problem.add_action(act)
    problem.set_initial_value(fl["a"], True)
    problem.add_goal(And(fl["a"], fl["c"]) if relaxed_reachable else fl["d"])
    return problem


@pytest.mark.parametrize("relaxed", [True, False], ids=["tree-exhausted", "relaxed-unreachable"])
def test_unsolvable_proven(relaxed):
    with OneshotPlanner(name="jaxpne", params={"engine": "reference"}) as planner:
        result = planner.solve(_token_problem(relaxed))
    assert result.status == Status.UNSOLVABLE_PROVEN and result.plan is None


def test_unsupported_kind_is_refused_with_the_reason():
    problem = corridor_problem()
    battery = Fluent("battery", IntType(0, 10))
    problem.add_fluent(battery, default_initial_value=5)
    move = problem.action("move")
    move.add_decrease_effect(battery, 1)
    assert not JaxpneEngine.supports(problem.kind)
    # Chosen by name, UP warns that it cannot establish support and the engine refuses the problem.
    with OneshotPlanner(name="jaxpne") as planner:
        with pytest.warns(UserWarning, match="cannot establish whether jaxpne"):
            result = planner.solve(problem)
    assert result.status == Status.UNSUPPORTED_PROBLEM and result.plan is None
    (message,) = [m.message for m in result.log_messages]
    assert "DECREASE_EFFECTS" in message and "INT_FLUENTS" in message
    # Chosen by problem kind (in an environment where jaxpne is the only planner it may pick), UP's
    # factory offers jaxpne for a supported kind and never for this one.
    env = Environment()
    env.credits_stream = None
    register(env)
    env.factory.preference_list = ["jaxpne"]
    supported = corridor_problem()
    assert env.factory.OneshotPlanner(problem_kind=supported.kind).name == "jaxpne"
    with pytest.raises(UPNoSuitableEngineAvailableException):
        env.factory.OneshotPlanner(problem_kind=problem.kind)


def test_bad_params_are_refused():
    for params, what in (({"beta": -1}, "beta"), ({"c": float("nan")}, "c"), ({"max_nodes": "many"}, "max_nodes"),
                         ({"seed": 2**32}, "seed"), ({"engine": "gpu"}, "engine"), ({"mode": "fast"}, "mode"),
                         ({"shorten": "maybe"}, "shorten"), ({"betta": 5}, "betta")):
        with pytest.raises(UPValueError, match=what):
            OneshotPlanner(name="jaxpne", params=params)


def test_anytime_planner_yields_shorter_plans_then_a_final_result():
    from helpers import GRIPPER_2, GRIPPER_DOMAIN

    problem = PDDLReader().parse_problem_string(GRIPPER_DOMAIN, GRIPPER_2)
    # the paper's search (the default before 2026-12-18): its tree holds several ever shorter plans
    with AnytimePlanner(name="jaxpne", params={"mode": "paper", "engine": "reference", "max_nodes": 1000,
                                               "shorten": True}) as planner:
        results = list(planner.get_solutions(problem))
    # the default (dual): its pruned pass ends with the plan it finds; one or more, then the final one
    with AnytimePlanner(name="jaxpne", params={"engine": "reference", "max_nodes": 1000}) as planner:
        *dual_steps, dual_final = list(planner.get_solutions(problem))
    assert dual_steps and all(r.status == Status.INTERMEDIATE for r in dual_steps)
    assert dual_final.status == Status.SOLVED_SATISFICING
    validate(problem, dual_final.plan)
    *intermediate, final = results
    assert len(intermediate) >= 2 and all(r.status == Status.INTERMEDIATE for r in intermediate)
    lengths = [len(r.plan.actions) for r in intermediate]
    assert lengths == sorted(set(lengths), reverse=True)  # strictly shorter each time
    assert final.status == Status.SOLVED_SATISFICING and len(final.plan.actions) == lengths[-1]
    for r in results:
        validate(problem, r.plan)
    assert lengths[-1] >= 5  # the shortest plan: pick, pick, move, drop, drop


def test_timeout_is_checked_after_the_search():
    with OneshotPlanner(name="jaxpne", params={"engine": "reference"}) as planner:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = planner.solve(corridor_problem(), timeout=60)
    assert result.status == Status.SOLVED_SATISFICING
    assert any("timeout" in str(w.message) for w in caught)
    with pytest.raises(UPValueError, match="timeout"):
        OneshotPlanner(name="jaxpne").solve(corridor_problem(), timeout=float("nan"))


def test_read_pddl_works_around_repeated_predicate_parameters(tmp_path):
    from jaxpne.apps.upf.convert import read_pddl, unique_predicate_parameters

    domain = """(define (domain carry) (:requirements :strips)
      (:predicates (at ?o ?l) (in ?obj ?obj) (place ?l))  ; (in ?obj ?obj) as IPC logistics writes it
      (:action load :parameters (?p ?t ?l) :precondition (and (at ?p ?l) (at ?t ?l) (place ?l))
        :effect (and (not (at ?p ?l)) (in ?p ?t))))"""
    problem = """(define (problem c1) (:domain carry) (:objects p t x)
      (:init (at p x) (at t x) (place x)) (:goal (and (in p t))))"""
    assert "(in ?obj ?obj-2)" in unique_predicate_parameters(domain)
    with pytest.raises(SyntaxError):  # what UP's reader alone does with it
        PDDLReader().parse_problem_string(domain, problem)
    (tmp_path / "d.pddl").write_text(domain)
    (tmp_path / "p.pddl").write_text(problem)
    up_problem = read_pddl(tmp_path / "d.pddl", tmp_path / "p.pddl")
    with OneshotPlanner(name="jaxpne", params={"engine": "reference"}) as planner:
        result = planner.solve(up_problem)
    assert str(result.plan.actions[0]) == "load(p, t, x)" and len(result.plan.actions) == 1
    validate(up_problem, result.plan)


def test_up_ini_registration_as_documented(tmp_path):
    # docs/unified-planning.md: without importing jaxpne.apps.upf, an up.ini section names the engine.
    ini = tmp_path / "up.ini"
    ini.write_text("[engine jaxpne]\nmodule_name: jaxpne.apps.upf.engine\nclass_name: JaxpneEngine\n")
    env = Environment()
    env.credits_stream = None
    assert "jaxpne" not in env.factory.engines
    env.factory.configure_from_file(str(ini))
    assert env.factory.engine("jaxpne") is JaxpneEngine


SHUTTLE_DOMAIN = """(define (domain shuttle)
  (:requirements :typing :adl :action-costs)
  (:types place person)
  (:predicates (at ?p - place) (waiting ?x - person ?p - place) (aboard ?x - person)
               (dest ?x - person ?p - place) (served ?x - person) (road ?a ?b - place))
  (:functions (total-cost) (len ?a ?b - place))
  (:action drive :parameters (?a ?b - place)
    :precondition (and (at ?a) (or (road ?a ?b) (road ?b ?a)))
    :effect (and (not (at ?a)) (at ?b) (increase (total-cost) (len ?a ?b))))
  (:action stop :parameters (?p - place)
    :precondition (and (at ?p) (exists (?x - person) (or (waiting ?x ?p) (and (aboard ?x) (dest ?x ?p)))))
    :effect (and (forall (?x - person) (when (waiting ?x ?p) (and (aboard ?x) (not (waiting ?x ?p)))))
                 (forall (?x - person) (when (and (aboard ?x) (dest ?x ?p)) (and (served ?x) (not (aboard ?x)))))
                 (increase (total-cost) 1))))
"""
SHUTTLE_PROBLEM = """(define (problem shuttle-1) (:domain shuttle)
  (:objects a b c - place x y - person)
  (:init (at a) (road a b) (road b c) (waiting x a) (dest x c) (waiting y b) (dest y a)
         (= (len a b) 2) (= (len b a) 2) (= (len b c) 3) (= (len c b) 3) (= (total-cost) 0))
  (:goal (and (forall (?x - person) (served ?x)) (not (at c))))
  (:metric minimize (total-cost)))
"""


@pytest.mark.parametrize("mode", ["paper", "robust"])
def test_adl_with_action_costs_through_ups_reader_and_validator(mode):
    # quantified and disjunctive conditions, conditional effects, a negative goal and action costs,
    # read by UP's own PDDL reader: jaxpne is offered by kind, and UP's validator accepts its plan
    # with the cost jaxpne reports
    problem = PDDLReader().parse_problem_string(SHUTTLE_DOMAIN, SHUTTLE_PROBLEM)
    kind = problem.kind
    for feature in ("CONDITIONAL_EFFECTS", "EXISTENTIAL_CONDITIONS", "UNIVERSAL_CONDITIONS",
                    "DISJUNCTIVE_CONDITIONS", "ACTIONS_COST"):
        assert feature in kind.features, feature
    assert JaxpneEngine.supports(kind)
    env = Environment()
    env.credits_stream = None
    register(env)
    env.factory.preference_list = ["jaxpne"]
    assert env.factory.OneshotPlanner(problem_kind=kind).name == "jaxpne"
    with OneshotPlanner(name="jaxpne", params={"mode": mode, "engine": "reference", "max_nodes": 20000}) as planner:
        result = planner.solve(problem)
    assert result.status == Status.SOLVED_SATISFICING, [m.message for m in result.log_messages]
    with PlanValidator(name="sequential_plan_validator") as validator:
        check = validator.validate(problem, result.plan)
    assert check.status == up.engines.ValidationResultStatus.VALID, str(check)
    (cost,) = check.metric_evaluations.values()
    assert str(cost) == result.metrics["cost"]

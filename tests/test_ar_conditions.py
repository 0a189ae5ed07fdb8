"""The state-dependent collision level in the planner: the places a global action needs clear become
negative preconditions of its ground actions, on the atoms that put a bearing there (found from the
scene's action specs and the task, whatever the predicate is called), and every plan respects them."""

from dataclasses import replace

import numpy as np
import pytest

from jaxpne.problems.bearing import bearing_task, domain_text, write_bearing_task
from jaxpne.cli import build_parser
from jaxpne.pddl.grounding import load_task
from jaxpne.planning.kinematic_reduction import (bearing_atoms, bearing_reduction, conditioned_task, kinematic_verdict,
                                                 resting_places)
from jaxpne.apps.cmd.plan_cmd import search_config
from jaxpne.planning.planner import plan_task
from jaxpne.core.validate import validate_plan
from kinematics.cell.scene import load_scene


@pytest.fixture(scope="module")
def b2():
    task = bearing_task(2, hi_capacity_one=True)
    reduction, _ = bearing_reduction(task, 2, ar_level="collision")
    return task, reduction


def test_bearing_atoms_come_from_the_specs_not_the_predicate_name(tmp_path):
    # the hi1 domain with `on` renamed: the atoms that put a bearing on t2-s2 are found all the same
    domain, problem = write_bearing_task(2, tmp_path, hi_capacity_one=True)
    assert "(on ?b ?s)" in domain_text(True)
    for path in (domain, problem):
        path.write_text(path.read_text().replace("(on ", "(lies-at "))
    renamed = load_task(domain, problem)
    assert not any(a.startswith("(on ") for a in renamed.atoms)
    atoms = bearing_atoms(renamed, load_scene(), 2, ["t2-s2", "t1-s1"])
    assert [renamed.atoms[x] for x in atoms["t2-s2"]] == ["(lies-at be1 t2-s2)", "(lies-at be2 t2-s2)"]
    assert [renamed.atoms[x] for x in atoms["t1-s1"]] == ["(lies-at be1 t1-s1)", "(lies-at be2 t1-s1)"]


@pytest.mark.parametrize("hi1", [False, True])
def test_the_inspection_place_is_a_resting_place_the_conveyor_and_handover_are_not(hi1):
    # on-hi is put down and taken away at hi; placed-hi and discarded are only ever added; a grasp
    # (holding-*) names the robot: none of those says a bearing lies at a place
    task = bearing_task(2, hi_capacity_one=hi1)
    scene = load_scene()
    atoms = bearing_atoms(task, scene, 2, ["hi", "conveyor", "handover"])
    assert [task.atoms[x] for x in atoms["hi"]] == ["(on-hi be1)", "(on-hi be2)"]
    assert atoms["conveyor"] == [] and atoms["handover"] == []
    assert resting_places(task, scene, 2) == ("hi",)


def test_a_condition_on_the_inspection_place_is_a_negative_precondition_on_on_hi(b2):
    task, reduction = b2
    g = reduction.global_names.index("r2@cam2:top/side")
    clear = list(reduction.global_clear) or [()] * reduction.num_globals
    clear[g] = ("hi",)
    made_up = replace(reduction, global_clear=tuple(clear))
    conditioned = conditioned_task(task, made_up, None, 2)
    a = task.action_index("(present-top r2 be1 cam2)")
    assert conditioned.state_atoms(conditioned.pre_neg[a] & ~task.pre_neg[a]) == ["(on-hi be1)", "(on-hi be2)"]


def test_the_side_grasp_at_t2_s1_needs_no_bearing_on_t2_s2(b2):
    task, reduction = b2
    assert reduction.num_conditioned == 1
    g = reduction.global_names.index("r2@t2-s1/side")
    assert reduction.global_clear[g] == ("t2-s2",) and reduction.global_feasible[g]
    conditioned = conditioned_task(task, reduction, None, 2)
    changed = [task.action_names[a] for a in np.nonzero((conditioned.pre_neg != task.pre_neg).any(axis=1))[0]]
    assert changed == [f"({s}-side r2 {b} t2-s1)" for s in ("pick", "place") for b in ("be1", "be2")]
    a = task.action_index("(pick-side r2 be2 t2-s1)")
    assert conditioned.state_atoms(conditioned.pre_neg[a]) == ["(on be1 t2-s2)", "(on be2 t2-s2)"]
    assert not task.pre_neg.any()  # the task given is left as it was
    assert conditioned_task(task, bearing_reduction(task, 2)[0], None, 2) is task  # the grasp level: none


def test_the_plan_found_keeps_t2_s2_clear_at_the_side_grasp(b2):
    task, reduction = b2
    cli = build_parser().parse_args(["plan", "--bearings", "2", "--mode", "robust"])
    outcome = plan_task(task, search_config(cli), bearings=2, ar_level="collision")
    assert outcome.result.solved
    assert outcome.to_dict()["ar_conditions"] == {"r2@t2-s1/side": ["t2-s2"]}
    assert "conditioned=1" in outcome.figures_line()
    plan = outcome.plan
    assert validate_plan(conditioned_task(task, reduction, None, 2), plan).ok
    state, side_steps = task.init.copy(), 0
    for a in plan:
        name = task.action_names[a]
        if name.endswith(" t2-s1)") and "-side r2 " in name:
            side_steps += 1
            assert not [x for x in task.state_atoms(state) if x.startswith("(on ") and x.endswith(" t2-s2)")], name
        state = task.successor(state, a)
    assert side_steps > 0  # the plan uses the conditioned grasp (the worst-case level had none)
    reference = plan_task(task, search_config(cli), engine="reference", bearings=2, ar_level="collision")
    assert reference.plan == plan and reference.result.D == outcome.result.D  # both engines, node for node


def test_a_side_grasp_beside_a_bearing_is_named_by_the_kinematic_verdict(b2):
    task, reduction = b2
    plan = [task.action_index(n) for n in ("(pick-top r2 be2 t2-s1)", "(place-top r2 be2 t2-s2)",
                                          "(pick-top r1 be1 t1-s1)", "(handover-top-side r1 r2 be1)",
                                          "(place-side r2 be1 t2-s1)")]
    conditioned = conditioned_task(task, reduction, None, 2)
    assert validate_plan(task, plan[:4]).failed_step is None  # the first four steps apply
    verdict = kinematic_verdict(task, plan, reduction, conditioned)
    assert verdict.startswith("kinematically INFEASIBLE: step 5 (place-side r2 be1 t2-s1)") and "(on be2 t2-s2)" in verdict
    assert kinematic_verdict(task, plan[:4], reduction, conditioned).startswith("kinematically feasible")


def test_export_writes_the_conditioned_task_and_reads_back(tmp_path, capsys):
    # the peers get the task the search gets: the kept actions, the place conditions as negative preconditions
    from jaxpne.cli import main
    from jaxpne.planning.kinematic_reduction import reduced_task

    assert main(["export", "--bearings", "2", "--ar", "collision", "--out", str(tmp_path)]) == 0
    exported = load_task(tmp_path / "domain.pddl", tmp_path / "problem.pddl")
    conditioned, reduction = reduced_task(bearing_task(2, hi_capacity_one=True), 2, None, "collision")
    assert exported.num_actions == int(reduction.feasible_actions.sum())
    a = next(k for k, n in enumerate(exported.action_names) if "pick-side-r2-be2-t2-s1" in n)
    assert [x.split("-", 1)[1] for x in exported.state_atoms(exported.pre_neg[a])] == ["on-be1-t2-s2)", "on-be2-t2-s2)"]
    assert int(np.count_nonzero(exported.pre_neg.any(axis=1))) == 4
    assert main(["export", "--bearings", "2", "--out", str(tmp_path / "grasp")]) == 0  # grasp level: none
    assert not load_task(tmp_path / "grasp" / "domain.pddl", tmp_path / "grasp" / "problem.pddl").pre_neg.any()
    kept = f"{exported.num_actions} of {conditioned.num_actions} ground actions (AR level collision)"
    assert kept in capsys.readouterr().out


def test_execute_and_tree_plan_on_the_conditioned_task():
    from jaxpne.apps.cmd.stochastic_cmd import _reduction

    args = build_parser().parse_args(["execute", "--bearings", "2", "--ar", "collision"])
    task = bearing_task(2, hi_capacity_one=True)
    conditioned, reduction = _reduction(task, args)
    assert reduction.num_conditioned == 1 and conditioned.pre_neg.any() and not task.pre_neg.any()
    args = build_parser().parse_args(["tree", "--bearings", "2", "--png", "t.png"])
    assert _reduction(task, args)[0] is task  # the grasp level (default): no condition

"""The plan pipeline: AR on the bearing task, the kinematic verdict, unsolvability after AR."""

import json

import numpy as np
import pytest

from jaxpne.problems.bearing import bearing_task
from jaxpne.cli import main
from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK, UnsolvableError
from jaxpne.planning.kinematic_reduction import bearing_reduction, kinematic_verdict
from jaxpne.planning.planner import plan_task
from jaxpne.search import SearchConfig
from jaxpne.core.task import task_from_sets
from jaxpne.core.validate import validate_plan


def test_relaxed_reachability_by_hand():
    # p -> q via (a); q -> r via (b); (c) needs s, which nothing adds
    task = task_from_sets(["p", "q", "r", "s", "t"],
                          [("(a)", ["p"], ["q"], ["p"]), ("(b)", ["q"], ["r"], []), ("(c)", ["s"], ["t"], [])],
                          init=["p"], goal=["r"])
    assert task.state_atoms(task.relaxed_reachable()) == ["p", "q", "r"]
    assert task.state_atoms(task.relaxed_reachable(np.array([True, False, True]))) == ["p", "q"]


def test_bearing_plan_uses_ar_and_reports_figures():
    task = bearing_task(2)
    outcome = plan_task(task, SearchConfig(beta=5), bearings=2)
    assert outcome.result.solved and outcome.reduction is not None
    assert outcome.result.A > outcome.result.I > 0
    assert "I/A=" in outcome.figures_line() and outcome.kinematic_check is None


# The docs' 10-step plan for one bearing: r1 shows three faces at its camera cam1, hands over to r2,
# which shows the top face at its own camera cam2 (each robot reaches only its own table and camera).
PLAN_B1 = ["(pick-top r1 be1 t1-s1)", "(present-bottom-top r1 be1 cam1)", "(present-side1 r1 be1 cam1)",
           "(present-side2 r1 be1 cam1)", "(handover-top-side r1 r2 be1)", "(present-top r2 be1 cam2)",
           "(place-hi-side r2 be1)", "(pick-hi-side r2 be1)", "(handover-side-top r2 r1 be1)",
           "(discard-top r1 be1)"]


def test_plan_without_ar_gets_a_kinematic_verdict():
    # Without AR the search does not know that r2 cannot reach cam1: its (deterministic) plan shows
    # the top face with r2 at cam1 in step 6, which the verdict must name.
    task = bearing_task(1)
    outcome = plan_task(task, SearchConfig(beta=5), bearings=1, use_ar=False)
    assert outcome.result.solved and outcome.reduction is None
    assert outcome.result.plan_names[5] == "(present-top r2 be1 cam1)"
    assert outcome.kinematic_check == ("kinematically INFEASIBLE: step 6 (present-top r2 be1 cam1) needs "
                                       "unreachable global action(s) r2@cam1:top/side")
    # the validator, given the AR's feasible actions, stops at the same step
    reduction, _ = bearing_reduction(task, 1)
    check = validate_plan(task, outcome.result.plan, reduction.feasible_actions)
    assert not check.ok and check.failed_step == 6 and "kinematically infeasible" in check.message


def test_kinematic_verdict_feasible_and_infeasible_by_hand():
    task = bearing_task(1)
    reduction, _ = bearing_reduction(task, 1)
    plan = [task.action_index(n) for n in PLAN_B1]
    assert kinematic_verdict(task, plan, reduction) == "kinematically feasible: every global action of the plan passed IK"
    far = [task.action_index(n.replace("r1 be1 cam1", "r1 be1 cam2")) for n in PLAN_B1]  # r1 at r2's camera
    assert kinematic_verdict(task, far, reduction) == ("kinematically INFEASIBLE: step 2 (present-bottom-top r1 be1 "
                                                       "cam2) needs unreachable global action(s) r1@cam2:bottom/top")


def test_unsolvable_after_reduction_is_said_before_searching():
    # b = 15: bearing be15 starts on t1-s8, which no robot reaches (docs/kinematics.md)
    with pytest.raises(UnsolvableError, match=r"\(discarded be15\)"):
        plan_task(bearing_task(15), SearchConfig(beta=5), bearings=15)


def test_cli_plan_json_and_exit_codes(capsys, tmp_path):
    plan_file = tmp_path / "plan.ipc"
    assert main(["plan", "--bearings", "1", "--json", "--plan-out", str(plan_file)]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    assert out["solved"] and out["L"] == len(out["plan_names"]) == len(plan_file.read_text().splitlines()) - 1
    assert main(["plan", "--bearings", "2", "--mode", "paper", "--beta", "0", "--max-nodes", "500"]) == EXIT_NO_PLAN
    assert "node limit reached" in capsys.readouterr().out


def test_ar_applies_to_bearing_files_and_names_unknown_objects(tmp_path):
    from jaxpne.problems.bearing import write_bearing_task
    from jaxpne.core.errors import PlanningInputError
    from jaxpne.pddl.grounding import load_task

    domain, problem = write_bearing_task(2, tmp_path)
    outcome = plan_task(load_task(domain, problem), SearchConfig(beta=5))
    assert outcome.reduction is not None and outcome.result.solved and outcome.result.A > 0
    # a third robot the scene does not know: a clear error, not silently dropped actions
    problem.write_text(problem.read_text().replace("r1 r2 - robot", "r1 r2 r3 - robot")
                       .replace("(free r1)", "(free r1) (free r3) (grasps-top r3)"))
    with pytest.raises(PlanningInputError, match="r3"):
        plan_task(load_task(domain, problem), SearchConfig(beta=5))


def test_general_strips_plans_without_ar(generated):
    from jaxpne.pddl.grounding import load_task

    task = load_task(*generated("visitall", 0, width=3, height=3))
    outcome = plan_task(task, SearchConfig(beta=5, prune_repeated_states=True))
    assert outcome.reduction is None and outcome.result.solved

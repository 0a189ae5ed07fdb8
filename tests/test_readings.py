"""The further readings of the bearing task (jaxpne/problems/domains/readings.py): what each one encodes, checked
on hand-written plans, and that every planner we compare against solves small instances."""

import pytest

from jaxpne.problems.domains.readings import READINGS, reading_problem_text, write_reading
from jaxpne.core.errors import PlanningInputError
from jaxpne.pddl.grounding import load_task
from jaxpne.apps.eval.peers import lapkt_script, run_lapkt, run_pyperplan
from jaxpne.core.plans import parse_plan_text
from jaxpne.core.validate import validate_plan
from test_plans import BEARING1_PLAN

# One bearing on t1-s1: the hand-written plan of the default reading (tests/test_plans.py).
ONE_BEARING = "\n".join(BEARING1_PLAN) + "\n"


def task_of(tmp_path, reading, b):
    return load_task(*write_reading(reading, b, tmp_path / f"{reading}-{b}"))


def plan_of(task, text):
    return [task.action_index(name) for name, _ in parse_plan_text(text)]


@pytest.mark.parametrize("reading", READINGS)
@pytest.mark.parametrize("b", [1, 3])
def test_every_reading_grounds_with_six_subgoals_per_bearing(tmp_path, reading, b):
    task = task_of(tmp_path, reading, b)
    assert task.num_subgoals == 6 * b


def test_reach_reading_keeps_only_reachable_ground_actions(tmp_path):
    task = task_of(tmp_path, "reach", 1)
    assert validate_plan(task, plan_of(task, ONE_BEARING)).ok
    names = set(task.action_names)
    # r2 does not reach t1, cam1 or the conveyor; r1 not cam2 nor the inspection table.
    for absent in ("(pick-top r2 be1 t1-s1)", "(present-side1 r1 be1 cam2)", "(discard-top r2 be1)",
                   "(place-hi-top r1 be1)", "(present-bottom-top r2 be1 cam1)"):
        assert absent not in names
    assert {"(pick-top r1 be1 t1-s1)", "(present-top r2 be1 cam2)", "(discard-top r1 be1)"} <= names


def test_one_camera_reading_presents_only_with_r2(tmp_path):
    task = task_of(tmp_path, "one-camera", 2)
    presents = [n for n in task.action_names if n.startswith("(present")]
    assert presents and all(" r2 " in n and n.endswith(" cam1)") for n in presents)
    with pytest.raises(KeyError):  # the default reading's plan presents with r1: not in this task
        plan_of(task, ONE_BEARING)


def test_return_reading_needs_the_bearing_back_on_its_own_slot_before_discard(tmp_path):
    task = task_of(tmp_path, "return", 1)
    check = validate_plan(task, plan_of(task, ONE_BEARING))
    assert not check.ok and check.failed_step == 10 and "(returned be1)" in check.message
    back = ONE_BEARING.replace("(discard-top r1 be1)", "(return-top r1 be1 t1-s1)\n(pick-top r1 be1 t1-s1)\n"
                               "(discard-top r1 be1)")
    assert validate_plan(task, plan_of(task, back)).ok
    wrong_slot = back.replace("(return-top r1 be1 t1-s1)", "(return-top r1 be1 t1-s2)")
    with pytest.raises(KeyError):  # t1-s2 is not be1's home: no such ground action
        plan_of(task, wrong_slot)


def test_hi1_reading_is_the_capacity_one_variant(tmp_path):
    text = reading_problem_text("hi1", 2)
    assert "(hi-clear)" in text
    task = task_of(tmp_path, "hi1", 1)
    assert validate_plan(task, plan_of(task, ONE_BEARING)).ok


def test_unknown_reading_and_bad_count_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown bearing reading"):
        write_reading("two-cameras", 2, tmp_path)
    with pytest.raises(ValueError, match=">= 1"):
        reading_problem_text("reach", 0)


@pytest.mark.parametrize("reading", ["reach", "one-camera", "return", "hi1"])
def test_pyperplan_plans_for_two_bearings_validate(tmp_path, reading):
    domain, problem = write_reading(reading, 2, tmp_path)
    result = run_pyperplan(domain, problem, timeout_s=60)
    assert result.solved, result.note
    task = load_task(domain, problem)
    assert validate_plan(task, [task.action_index(s) for s in result.plan]).ok


@pytest.mark.skipif(lapkt_script() is None, reason="lapkt not installed (peers extra)")
@pytest.mark.parametrize("planner", ["bfws", "siw"])
def test_lapkt_plans_validate(tmp_path, planner):
    import shutil

    if shutil.which("gringo") is None:
        pytest.skip("gringo not installed (apt-get install gringo)")
    domain, problem = write_reading("one-camera", 2, tmp_path)
    result = run_lapkt(domain, problem, planner, timeout_s=60)
    assert result.solved, result.note
    task = load_task(domain, problem)
    assert validate_plan(task, [task.action_index(s) for s in result.plan]).ok


def test_lapkt_unknown_planner_is_refused():
    with pytest.raises(ValueError, match="unknown LAPKT planner"):
        run_lapkt("d.pddl", "p.pddl", "lama")


def test_grid_with_a_reading_needs_no_shared_folder(tmp_path):
    from jaxpne.apps.sweep import load_grid

    (tmp_path / "g.toml").write_text('planners = ["bfws"]\n[[problems]]\nset = "r"\nreading = "return"\n'
                                     'bearings = [1, 16]\n')
    assert len(load_grid(tmp_path / "g.toml").cells()) == 16
    (tmp_path / "bad.toml").write_text('planners = ["bfws"]\n[[problems]]\nset = "r"\nreading = "return"\n'
                                       'bearings = [1, 16]\naction_reduction = "yes"\n')
    with pytest.raises(PlanningInputError, match="action_reduction"):
        load_grid(tmp_path / "bad.toml")

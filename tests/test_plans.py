"""Plan I/O and validation: known-valid and known-invalid plans are told apart."""

import json

import pytest

from jaxpne.problems.bearing import bearing_task
from jaxpne.core.errors import PlanningInputError
from jaxpne.core.plans import format_ipc, parse_plan_text, read_plan
from jaxpne.core.validate import validate_plan
from helpers import BEARING1_PLAN

# BEARING1_PLAN (helpers): the hand-written plan for one bearing on t1-s1, validated here and broken step by step


@pytest.fixture(scope="module")
def task():
    return bearing_task(1)


def _indices(task, names):
    return [task.action_index(n) for n in names]


def test_valid_plan(task):
    result = validate_plan(task, _indices(task, BEARING1_PLAN))
    assert result.ok, result.message


def test_first_failing_step_and_precondition(task):
    plan = _indices(task, BEARING1_PLAN)
    plan[5] = task.action_index("(present-side1 r2 be1 cam2)")  # r2 holds it from the side: sides hidden
    result = validate_plan(task, plan)
    assert not result.ok and result.failed_step == 6
    assert result.unmet == ("(holding-top r2 be1)",)


def test_unmet_goal_atoms(task):
    result = validate_plan(task, _indices(task, BEARING1_PLAN[:6]))
    assert not result.ok and result.failed_step is None
    assert set(result.unmet) == {"(placed-hi be1)", "(discarded be1)"}


def test_place_for_inspection_needs_all_faces(task):
    names = BEARING1_PLAN[:5] + ["(place-hi-side r2 be1)"]  # top face not yet presented
    result = validate_plan(task, _indices(task, names))
    assert result.failed_step == 6 and result.unmet == ("(presented be1 top)",)


def test_infeasible_action_under_reduction(task):
    import numpy as np

    feasible = np.ones(task.num_actions, bool)
    feasible[task.action_index("(handover-top-side r1 r2 be1)")] = False
    result = validate_plan(task, _indices(task, BEARING1_PLAN), feasible)
    assert result.failed_step == 5 and "kinematically infeasible" in result.message


def test_ipc_roundtrip(task, tmp_path):
    plan = _indices(task, BEARING1_PLAN)
    text = format_ipc(task, plan)
    assert text.splitlines()[-1] == "; cost = 10 (unit cost)"
    path = tmp_path / "plan.ipc"
    path.write_text(text.upper())  # names are case-insensitive
    assert read_plan(task, path) == plan


def test_json_plan(task, tmp_path):
    path = tmp_path / "plan.json"
    path.write_text(json.dumps({"plan": BEARING1_PLAN, "D": 10}))
    assert read_plan(task, path) == _indices(task, BEARING1_PLAN)


def test_unknown_action_names_line(task, tmp_path):
    path = tmp_path / "plan.ipc"
    path.write_text("; a comment\n(pick-top r1 be1 t1-s1)\n(fly r1 moon)\n")
    with pytest.raises(PlanningInputError) as info:
        read_plan(task, path)
    assert info.value.line == 3 and "(fly r1 moon)" in str(info.value)


def test_malformed_plan_line(tmp_path):
    with pytest.raises(PlanningInputError, match="not a ground action"):
        parse_plan_text("pick-top r1 be1\n", "p.ipc")


def test_empty_plan_when_goal_true():
    from jaxpne.core.task import task_from_sets

    task = task_from_sets(["g"], [("(noop)", [], [], [])], init=["g"], goal=["g"])
    assert validate_plan(task, []).ok

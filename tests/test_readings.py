"""The further readings of the bearing task (jaxpne/problems/domains/readings.py): what each one encodes, checked
on hand-written plans, and that every planner we compare against solves small instances."""

import pytest

from jaxpne.problems.domains.readings import FREE_PLACEMENT, READINGS, reading_problem_text, write_reading
from jaxpne.core.errors import PlanningInputError
from jaxpne.pddl.grounding import load_task
from jaxpne.apps.eval.peers import fast_downward_script, lapkt_script, run_fast_downward, run_lapkt, run_pyperplan
from jaxpne.core.plans import parse_plan_text
from jaxpne.core.validate import validate_plan
from helpers import BEARING1_PLAN

# One bearing on t1-s1: the hand-written plan of the default reading (tests/helpers.py).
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


# One bearing in the free-placement reading, written by hand: the handover goes through the stand ho,
# r2 picks there with its side grasp (a re-grasp), and back through the stand to r1 for the conveyor.
FREE_ONE_BEARING = """(pick-top r1 be1 t1-s1)
(present-bottom-top r1 be1 cam1)
(present-side1 r1 be1 cam1)
(present-side2 r1 be1 cam1)
(place-top r1 be1 ho)
(pick-side r2 be1 ho)
(present-top r2 be1 cam2)
(place-hi-side r2 be1 hi)
(pick-top r2 be1 hi)
(place-top r2 be1 ho)
(pick-top r1 be1 ho)
(discard-top r1 be1)
"""
# The turn reading: the top face only after the bearing was turned over at the station tu.
TURN_ONE_BEARING = """(pick-top r1 be1 t1-s1)
(present-bottom-top r1 be1 cam1)
(present-side1 r1 be1 cam1)
(present-side2 r1 be1 cam1)
(place-top r1 be1 tu)
(clamp be1 tu)
(turn-over be1 tu)
(unclamp be1 tu)
(pick-top r1 be1 tu)
(present-top-top r1 be1 cam1)
(place-top r1 be1 ho)
(pick-top r2 be1 ho)
(place-hi-top r2 be1 hi)
(pick-top r2 be1 hi)
(place-top r2 be1 ho)
(pick-top r1 be1 ho)
(discard-top r1 be1)
"""


def test_free_reading_puts_any_bearing_on_any_clear_place_its_robot_reaches(tmp_path):
    task = task_of(tmp_path, "free", 3)  # be1, be3 on t1; be2 on t2; 3 spots per table
    names = set(task.action_names)
    for be in ("be1", "be2", "be3"):  # places are not bound to bearings
        assert {f"(place-top r1 {be} t1-s{k})" for k in (1, 2, 3)} | {f"(place-side r2 {be} t2-s{k})"
                                                                     for k in (1, 2, 3)} <= names
        assert f"(place-top r1 {be} ho)" in names and f"(pick-side r2 {be} ho)" in names
    # Sec. IV: each table and each camera is reached by one robot; the inspection place only by r2,
    # and it is no storage: a bearing goes there only for human inspection.
    for absent in ("(place-top r1 be1 t2-s1)", "(pick-top r2 be1 t1-s1)", "(present-side1 r1 be1 cam2)",
                   "(place-hi-top r1 be1 hi)", "(place-top r2 be1 hi)", "(discard-side r2 be1)",
                   "(handover-top-side r1 r2 be1)"):
        assert absent not in names
    one = task_of(tmp_path, "free", 1)
    assert validate_plan(one, plan_of(one, FREE_ONE_BEARING)).ok


def test_free_reading_places_hold_one_bearing_each(tmp_path):
    task = task_of(tmp_path, "free", 2)
    # be1 waits on the handover stand: r2 cannot put be2 there too.
    stand = "(pick-top r1 be1 t1-s1)\n(place-top r1 be1 ho)\n(pick-top r2 be2 t2-s1)\n(place-top r2 be2 ho)\n"
    check = validate_plan(task, plan_of(task, stand))
    assert not check.ok and check.failed_step == 4 and "(clear ho)" in check.message
    inspection = FREE_ONE_BEARING.split("(pick-top r2 be1 hi)")[0] + (
        "(pick-side r2 be2 t2-s1)\n(present-top r2 be2 cam2)\n(place-side r2 be2 t2-s2)\n"
        "(pick-top r2 be2 t2-s2)\n(present-bottom-top r2 be2 cam2)\n(present-side1 r2 be2 cam2)\n"
        "(present-side2 r2 be2 cam2)\n(place-hi-top r2 be2 hi)\n")
    # be1 still lies on the inspection place (placed-hi stays true, the place stays taken): r2 must
    # take it off before be2 can go there.
    check = validate_plan(task, plan_of(task, inspection))
    assert not check.ok and check.failed_step == 16 and "(clear hi)" in check.message


def test_turn_reading_shows_the_top_face_only_after_turning_over(tmp_path):
    task = task_of(tmp_path, "turn", 1)
    assert validate_plan(task, plan_of(task, TURN_ONE_BEARING)).ok
    # Without the station the side grasp no longer shows the top face (the camera looks from below).
    direct = FREE_ONE_BEARING.replace("(present-top r2 be1 cam2)", "(present-top-side r2 be1 cam2)")
    check = validate_plan(task, plan_of(task, direct))
    assert not check.ok and check.failed_step == 7 and "(upside-down be1)" in check.message
    clamped = TURN_ONE_BEARING.replace("(unclamp be1 tu)\n", "")
    check = validate_plan(task, plan_of(task, clamped))
    assert not check.ok and check.failed_step == 8 and "(unclamped be1)" in check.message


def _steps_to(task, state, atom):
    """Fewest actions from ``state`` to a state holding ``atom`` (breadth-first over the ground task)."""
    import numpy as np

    seen, frontier = {state.tobytes()}, [state]
    for depth in range(1, 12):
        nxt = []
        for s in frontier:
            for a in np.flatnonzero(task.applicable_mask(s)):
                t = task.successor(s, int(a))
                if t.tobytes() in seen:
                    continue
                if atom in task.state_atoms(t):
                    return depth
                seen.add(t.tobytes())
                nxt.append(t)
        frontier = nxt
    return None


def test_turn_reading_has_a_long_bridge_of_five_steps_without_a_subgoal(tmp_path):
    task = task_of(tmp_path, "turn", 1)
    state = task.init.copy()
    for a in plan_of(task, TURN_ONE_BEARING)[:4]:  # picked, bottom and both sides presented
        state = task.successor(state, a)
    # The next sub-goals: the top face (no other is reachable before it) needs 5 steps that reach no
    # sub-goal first, then the present itself.
    assert _steps_to(task, state, "(presented be1 top)") == 6
    assert _steps_to(task, state, "(placed-hi be1)") == 7  # r2 takes it off the station: top, inspection
    free = task_of(tmp_path, "free", 1)
    state = free.init.copy()
    for a in plan_of(free, FREE_ONE_BEARING)[:4]:
        state = free.successor(state, a)
    assert _steps_to(free, state, "(presented be1 top)") == 3  # stand, re-grasp by r2, present


def serial_plan(reading, b):
    """One bearing after the other, written by hand from the one-bearing plans above: a bearing of t1
    goes the way of FREE_ONE_BEARING / TURN_ONE_BEARING from its own spot; one of t2 is shown at cam2 by
    r2 (bottom and sides in a top grasp; the top after a re-grasp on its own spot in free, after
    turning over in turn), placed for inspection and handed to r1 over the stand for the conveyor."""
    from jaxpne.problems.bearing import bearing_problem

    steps = []
    for be, spot in bearing_problem(b).placement.items():
        if spot.startswith("t1-"):
            one = FREE_ONE_BEARING if reading == "free" else TURN_ONE_BEARING
            steps += one.replace("be1", be).replace("t1-s1", spot).splitlines()
            continue
        steps += [f"(pick-top r2 {be} {spot})"] + [f"({a} r2 {be} cam2)" for a in
                                                   ("present-bottom-top", "present-side1", "present-side2")]
        if reading == "free":
            steps += [f"(place-top r2 {be} {spot})", f"(pick-side r2 {be} {spot})", f"(present-top r2 {be} cam2)",
                      f"(place-hi-side r2 {be} hi)"]
        else:
            steps += [f"(place-top r2 {be} tu)", f"(clamp {be} tu)", f"(turn-over {be} tu)", f"(unclamp {be} tu)",
                      f"(pick-top r2 {be} tu)", f"(present-top-top r2 {be} cam2)", f"(place-hi-top r2 {be} hi)"]
        steps += [f"(pick-top r2 {be} hi)", f"(place-top r2 {be} ho)", f"(pick-top r1 {be} ho)", f"(discard-top r1 {be})"]
    return steps


@pytest.mark.parametrize("reading", FREE_PLACEMENT)
@pytest.mark.parametrize("b", [1, 8, 16, 32])
def test_free_placement_readings_are_solvable_at_every_size(tmp_path, reading, b):
    """A plan exists for every b the comparison runs, whatever a planner finds: the serial plan validates."""
    task = task_of(tmp_path, reading, b)
    plan = serial_plan(reading, b)
    assert validate_plan(task, [task.action_index(s) for s in plan]).ok
    # free: 12 steps a bearing; turn: 17 from t1, 15 from t2 (r2 takes it off the station itself)
    assert len(plan) == (12 * b if reading == "free" else 17 * b - 2 * (b // 2))


@pytest.mark.parametrize("reading", ["reach", "one-camera", "return", "hi1", "free", "turn"])
def test_pyperplan_plans_for_two_bearings_validate(tmp_path, reading):
    domain, problem = write_reading(reading, 2, tmp_path)
    result = run_pyperplan(domain, problem, timeout_s=60)
    assert result.solved, result.note
    task = load_task(domain, problem)
    assert validate_plan(task, [task.action_index(s) for s in result.plan]).ok


@pytest.mark.skipif(lapkt_script() is None, reason="lapkt not installed (peers extra)")
@pytest.mark.parametrize("planner,reading", [("bfws", "one-camera"), ("siw", "one-camera"), ("bfws", "free"),
                                             ("bfws", "turn")])
def test_lapkt_plans_validate(tmp_path, planner, reading):
    import shutil

    if shutil.which("gringo") is None:
        pytest.skip("gringo not installed (apt-get install gringo)")
    domain, problem = write_reading(reading, 3, tmp_path)
    result = run_lapkt(domain, problem, planner, timeout_s=60)
    assert result.solved, result.note
    task = load_task(domain, problem)
    assert validate_plan(task, [task.action_index(s) for s in result.plan]).ok


@pytest.mark.skipif(fast_downward_script() is None, reason="Fast Downward not installed (peers extra)")
@pytest.mark.parametrize("reading", FREE_PLACEMENT)
def test_fast_downward_plans_for_the_free_placement_readings_validate(tmp_path, reading):
    domain, problem = write_reading(reading, 3, tmp_path)
    result = run_fast_downward(domain, problem, timeout_s=60)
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


def test_the_bearings_command_writes_a_reading(tmp_path, capsys):
    from jaxpne.cli import main
    from jaxpne.core.errors import EXIT_BAD_INPUT, EXIT_OK

    assert main(["bearings", "4", "--reading", "turn", "--out", str(tmp_path)]) == EXIT_OK
    task = load_task(tmp_path / "bearing-turn-domain.pddl", tmp_path / "bearing-turn-b4.pddl")
    assert task.num_subgoals == 24 and "(turn-over be4 tu)" in task.action_names
    assert main(["bearings", "4", "--reading", "sideways", "--out", str(tmp_path)]) == EXIT_BAD_INPUT
    assert "--reading" in capsys.readouterr().err


def test_jaxpne_plans_the_free_reading_without_ar(tmp_path, capsys):
    """Every schema of ``free`` is one of the cell's, but the places ho and hi are not: without AR the
    plan is found, validated and said to be unchecked against IK; asking for AR is an input error."""
    import json

    from jaxpne.cli import main
    from jaxpne.core.errors import EXIT_BAD_INPUT, EXIT_OK

    domain, problem = write_reading("free", 1, tmp_path)
    plan_file = tmp_path / "plan.txt"
    assert main(["plan", str(domain), str(problem), "--no-ar", "--engine", "reference", "--json",
                 "--plan-out", str(plan_file)]) == EXIT_OK
    out = json.loads(capsys.readouterr().out)
    task = load_task(domain, problem)
    steps = [line for line in plan_file.read_text().splitlines() if line.startswith("(")]
    assert validate_plan(task, [task.action_index(s) for s in steps]).ok
    assert "not checked against IK" in out["kinematic_check"] and "'ho'" in out["kinematic_check"]
    assert main(["plan", str(domain), str(problem), "--engine", "reference"]) == EXIT_BAD_INPUT
    assert "place 'ho' is not in scene" in capsys.readouterr().err

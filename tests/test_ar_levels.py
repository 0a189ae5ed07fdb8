"""AR levels beyond the grasp IK (kinematics/motion/ar_levels.py): each level only removes global actions, and
the collision level gives a grasp blocked by a bearing on another spot of its table the spots that must
be clear (checked against the collision checker directly)."""

import numpy as np
import pytest

from kinematics.motion.ar_levels import HOME_Q, clear_spots, feasible_candidates, neighbour_bearings, refine_feasibility, spots_per_table
from kinematics.motion.collision import CollisionModel
from kinematics.cell.global_actions import global_actions
from kinematics.ik.batched_ik import solve_feasibility
from kinematics.motion.step_motion import MotionSettings, StepRequest, allowed_contacts, check_path, grasp_candidates
from kinematics.cell.scene import load_scene


@pytest.fixture(scope="module")
def cell():
    scene = load_scene()
    gas = global_actions(scene, 2)
    return scene, gas, solve_feasibility(scene, gas), CollisionModel(scene)


def test_neighbours_are_every_other_resting_place(cell):
    # every spot of both tables and the shared resting places given, never the place itself
    scene, gas, _, _ = cell
    assert spots_per_table(scene, gas) == 2
    around = neighbour_bearings(scene, "t2-s1", 3, ("hi",))
    assert sorted(around) == ["neighbour@hi", "neighbour@t1-s1", "neighbour@t1-s2", "neighbour@t1-s3",
                              "neighbour@t2-s2", "neighbour@t2-s3"]
    places = scene.places(3)
    np.testing.assert_allclose(around["neighbour@t2-s3"][:3, 3], places["t2-s3"].position, atol=1e-12)
    np.testing.assert_allclose(around["neighbour@hi"][:3, 3], places["hi"].position, atol=1e-12)
    assert "neighbour@hi" not in neighbour_bearings(scene, "hi", 3, ("hi",))
    assert len(neighbour_bearings(scene, "hi", 3, ("hi",))) == 6  # the inspection place: both tables' spots
    with pytest.raises(ValueError, match="no fixed place 'shelf'"):
        neighbour_bearings(scene, "t2-s1", 3, ("shelf",))


def test_a_bearing_on_the_inspection_place_that_blocks_an_action_becomes_its_condition(cell, monkeypatch):
    # the plumbing of a shared place: an action that only a bearing on hi blocks gets "hi clear" (the
    # shipped cell has none, so the collision answer is made up here; the real checks are below)
    import kinematics.motion.ar_levels as ar_levels

    scene, gas, table, model = cell
    target = "r2@cam2:top/side"

    def blocked_by_hi(options, resting):
        return not (options.ga.name == target and "neighbour@hi" in resting)

    monkeypatch.setattr(ar_levels.GraspOptions, "free_with", blocked_by_hi)
    refined = refine_feasibility(scene, gas, table, "collision", model=model, resting_places=("hi",))
    names = [ga.name for ga in gas]
    assert {names[i]: c for i, c in enumerate(refined.clear) if c} == {target: ("hi",)}
    assert refine_feasibility(scene, gas, table, "collision", model=model).num_conditioned == 0  # hi not given


def free_options(model, scene, ga, table, i, resting):
    """The (grasp, approach) options of global action ``i`` that the checker itself finds free with the
    bearings ``resting`` and r1 at home: the approach configuration strictly, the straight approach
    line with the grasp's contacts allowed (what a step needs before and after its effect)."""
    request = StepRequest(0, ga.name, (ga.robot,), {r: HOME_Q for r in scene.robots}, {}, support="t2")
    allowed = allowed_contacts(request, (ga.robot,), MotionSettings())
    lenient = model.checker([ga.robot], fixed_q={"r1": HOME_Q}, resting=resting, allowed=allowed)
    strict = model.checker([ga.robot], fixed_q={"r1": HOME_Q}, resting=resting)
    return [(q_grasp, q_app) for target in feasible_candidates(ga, table, i)
            for q_grasp, q_app in grasp_candidates(target, HOME_Q)
            if strict.free(q_app[None])[0] and check_path(lenient, np.stack([q_app, q_grasp]), 0.5)[0] is None]


def test_levels_only_remove_and_the_side_grasp_beside_a_neighbour_needs_it_clear(cell):
    scene, gas, table, model = cell
    levels = {level: refine_feasibility(scene, gas, table, level, model=model) for level in ("grasp", "approach", "collision")}
    alone = refine_feasibility(scene, gas, table, "collision", model=model, neighbours="none").feasible
    worst = refine_feasibility(scene, gas, table, "collision", model=model, neighbours="all").feasible
    assert np.array_equal(levels["grasp"].feasible, np.asarray(table.feasible, dtype=bool))
    assert not np.any(levels["approach"].feasible & ~levels["grasp"].feasible)
    assert not np.any(alone & ~levels["approach"].feasible) and not np.any(worst & ~alone)
    # the conditioned level keeps exactly what is free alone; what the worst case removes gets a condition
    assert np.array_equal(levels["collision"].feasible, alone)
    conditioned = [bool(c) for c in levels["collision"].clear]
    assert conditioned == list(alone & ~worst)
    names = [ga.name for ga in gas]
    i = names.index("r2@t2-s1/side")
    assert levels["collision"].clear[i] == ("t2-s2",) and levels["collision"].num_conditioned == 1
    # re-checked with the checker: free options with t2-s2 clear, and every one of them runs into the
    # bearing on t2-s2 once it is there
    free = free_options(model, scene, gas[i], table, i, {})
    assert free
    around = neighbour_bearings(scene, "t2-s1", 2)
    assert not free_options(model, scene, gas[i], table, i, around)
    allowed = allowed_contacts(StepRequest(0, "", ("r2",), {}, {}, support="t2"), ("r2",), MotionSettings())
    beside = model.checker(["r2"], fixed_q={"r1": HOME_Q}, resting=around, allowed=allowed)
    for q_grasp, q_app in free:
        hit = check_path(beside, np.stack([q_app, q_grasp]), 0.5)[0]
        assert hit is not None and "neighbour@t2-s2" in hit[2], hit


def test_the_condition_holds_with_the_other_spots_occupied(cell):
    # sound: with t2-s2 clear, a bearing on t2-s3 (b = 3) leaves the side grasp at t2-s1 possible
    scene, gas, table, model = cell
    i = [ga.name for ga in gas].index("r2@t2-s1/side")
    far = {k: v for k, v in neighbour_bearings(scene, "t2-s1", 3).items() if k == "neighbour@t2-s3"}
    assert free_options(model, scene, gas[i], table, i, far)


def test_clear_spots_blocking_first_then_nearest_until_it_holds():
    places = {f"s{k}": type("P", (), {"position": np.array([0.08 * k, 0.0, 0.0])})() for k in range(1, 6)}
    others = [f"neighbour@s{k}" for k in (2, 3, 4, 5)]
    # s3 blocks alone; s2 and s4 together block too (neither alone): the nearer one, s2, is added
    def free_with(bearings):
        present = set(bearings)
        return "neighbour@s3" not in present and not {"neighbour@s2", "neighbour@s4"} <= present
    assert clear_spots(free_with, others, places, "s1") == ["neighbour@s2", "neighbour@s3"]
    assert clear_spots(lambda present: True, others, places, "s1") == []
    assert clear_spots(lambda present: False, others, places, "s1") is None


def test_what_is_known_of_the_grasp_options_answers_as_a_full_walk(cell):
    # GraspOptions keeps what each check found (free with a set, blocked by a bearing or by the cell);
    # asked in clear_spots' order and then in others, every answer is that of a fresh walk of the
    # motion planner's options (choose_grasps) with the same bearings
    from kinematics.motion.ar_levels import GraspOptions, support_of
    from kinematics.motion.step_motion import MotionPlanningError, choose_grasps

    scene, gas, table, model = cell
    settings = MotionSettings()
    i = [ga.name for ga in gas].index("r2@t2-s1/side")
    ga, targets = gas[i], feasible_candidates(gas[i], table, i)
    around = neighbour_bearings(scene, ga.place, 3, ("hi",))
    names = list(around)
    sets = [names, [], *([n] for n in names), [n for n in names if n != "neighbour@t2-s2"],
            ["neighbour@t2-s2", "neighbour@hi"], [], names[:2]]

    def full_walk(spots):
        resting = {n: around[n] for n in spots}
        request = StepRequest(0, ga.name, (ga.robot,), {r: HOME_Q for r in scene.robots}, {ga.robot: targets},
                              resting_before=resting, resting_after=resting, support=support_of(scene, ga.place))
        try:
            choose_grasps(model, request, settings)
        except MotionPlanningError:
            return False
        return True

    options = GraspOptions(model, ga, targets, scene, settings)
    answers = [options.free_with({n: around[n] for n in spots}) for spots in sets]
    assert answers == [full_walk(spots) for spots in sets]
    assert answers[:2] == [False, True] and answers[names.index("neighbour@t2-s2") + 2] is False
    # a known answer is not checked again: the options walked and the sets kept stay as they were
    kept = [list(free) for free in options.free]
    assert options.free_with({}) and [list(free) for free in options.free] == kept

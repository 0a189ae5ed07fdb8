"""AR levels beyond the grasp IK (kinematics/ar_levels.py): each level only removes global actions, and
the collision level checks a grasp with a bearing on every other spot of its table."""

import numpy as np
import pytest

from kinematics.ar_levels import HOME_Q, neighbour_bearings, refine_feasibility, spots_per_table
from kinematics.collision import CollisionModel
from kinematics.global_actions import global_actions
from kinematics.ik import solve_feasibility
from kinematics.motion import MotionSettings, StepRequest, allowed_contacts, check_path, grasp_candidates
from kinematics.scene import load_scene


@pytest.fixture(scope="module")
def cell():
    scene = load_scene()
    gas = global_actions(scene, 2)
    return scene, gas, solve_feasibility(scene, gas), CollisionModel(scene)


def test_neighbours_are_the_other_spots_of_the_table(cell):
    scene, gas, _, _ = cell
    assert spots_per_table(scene, gas) == 2
    around = neighbour_bearings(scene, "t2-s1", 3)
    assert sorted(around) == ["neighbour@t2-s2", "neighbour@t2-s3"]
    spot = scene.places(3)["t2-s3"].position
    np.testing.assert_allclose(around["neighbour@t2-s3"][:3, 3], spot, atol=1e-12)
    assert neighbour_bearings(scene, "hi", 3) == {} and neighbour_bearings(scene, "t2-s4", 3) == {}


def test_levels_only_remove_and_the_side_grasp_beside_a_neighbour_goes(cell):
    scene, gas, table, model = cell
    levels = {level: refine_feasibility(scene, gas, table, level, model=model) for level in ("grasp", "approach", "collision")}
    alone = refine_feasibility(scene, gas, table, "collision", model=model, neighbours=False)
    assert np.array_equal(levels["grasp"], np.asarray(table.feasible, dtype=bool))
    assert not np.any(levels["approach"] & ~levels["grasp"])
    assert not np.any(levels["collision"] & ~alone) and not np.any(alone & ~levels["approach"])
    names = [ga.name for ga in gas]
    i = names.index("r2@t2-s1/side")
    assert alone[i] and not levels["collision"][i]
    # the options that are free alone all run into the bearing on t2-s2 once it is there
    around = neighbour_bearings(scene, "t2-s1", 2)
    request = StepRequest(0, "r2@t2-s1/side", ("r2",), {r: HOME_Q for r in scene.robots}, {}, support="t2")
    allowed = allowed_contacts(request, ("r2",), MotionSettings())
    empty = model.checker(["r2"], fixed_q={"r1": HOME_Q}, allowed=allowed)
    strict_empty = model.checker(["r2"], fixed_q={"r1": HOME_Q})
    full = model.checker(["r2"], fixed_q={"r1": HOME_Q}, resting=around, allowed=allowed)
    free_alone = 0
    from kinematics.ar_levels import feasible_candidates

    for target in feasible_candidates(gas[i], table, i):
        for q_grasp, q_app in grasp_candidates(target, HOME_Q):
            line = np.stack([q_app, q_grasp])
            if strict_empty.free(q_app[None])[0] and check_path(empty, line, 0.5)[0] is None:
                free_alone += 1
                hit = check_path(full, line, 0.5)[0]
                assert hit is not None and "neighbour@t2-s2" in hit[2], hit
    assert free_alone > 0

"""Motion planning per step (OMPL + coal + ruckig): every planned trajectory re-checked at <= 1 degree,
an obstacle across a known path (the planner goes round it, or names the step, the arm and the pair),
the UR3e limits, determinism, the CLI and its file."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from jaxpne.cli import main
from jaxpne.apps.cmd.motion_cmd import load_trajectory, plan_motion, step_requests
from jaxpne.apps.playback.plan_input import load_plan
from jaxpne.apps.playback.replay import prepare
from kinematics.model import transforms as tf
from kinematics.motion.collision import CollisionModel, link_poses
from kinematics.motion.step_motion import MotionPlanningError, check_path
from kinematics.motion.timing import MAX_ACCELERATION, MAX_VELOCITY, sample_segment
from kinematics.model.ur3e import Primitive
from helpers import recheck, starts

PLAN = Path(__file__).parent / "data" / "plan-b2-found.json"
STEPS = [0, 1, 4]  # pick-top r1 at t1, present-bottom r1 at cam1, pick-top r2 at t2


@pytest.fixture(scope="module")
def plan():
    return load_plan(PLAN)


@pytest.fixture(scope="module")
def playback(plan):
    return prepare(plan.names, plan.num_bearings)


def test_planned_steps_are_collision_free_at_one_degree(plan, playback):
    model = CollisionModel(playback.scene)
    result = plan_motion(plan.names, plan.num_bearings, steps=STEPS, model=model)
    assert [s.index for s in result.steps] == STEPS
    start = starts(playback, result.steps)
    for motion in result.steps:
        assert recheck(model, playback, motion, start[motion.index]) is None
        assert motion.phases[-3:] == ("approach", "dwell", "retreat")
        # the step ends at the approach configuration and reaches the global action's tool0 target
        request = step_requests(playback)[motion.index]
        grasp = motion.waypoints[motion.phases.index("dwell")]
        for k, robot in enumerate(motion.robots):
            tool = link_poses(grasp[None, 6 * k:6 * k + 6])[0, -1]
            errors = [np.linalg.norm(tool[:3, 3] - t[:3, 3]) for t in request.targets[robot]]
            assert min(errors) < 1e-6


def test_timing_within_the_ur3e_limits(plan, playback):
    motion = plan_motion(plan.names, plan.num_bearings, steps=[0]).steps[0]
    assert np.all(np.diff(motion.times) >= 0)
    for k in range(len(motion.phases)):
        a, b = motion.waypoints[k], motion.waypoints[k + 1]
        span = motion.times[k + 1] - motion.times[k]
        if np.allclose(a, b):
            continue
        fractions = np.linspace(0.0, 1.0, 401)
        q = sample_segment(a, b, fractions)
        dt = span / 400
        v = np.diff(q, axis=0) / dt
        acc = np.diff(v, axis=0) / dt
        assert np.all(np.abs(v) <= MAX_VELOCITY * 1.01)
        assert np.all(np.abs(acc) <= MAX_ACCELERATION * 1.05)
        assert np.abs(v).max() / MAX_VELOCITY.max() > 0.05  # not trivially slow
        # phase synchronised: every sample on the straight segment
        s = (q - a) @ (b - a) / ((b - a) @ (b - a))
        np.testing.assert_allclose(q, a + s[:, None] * (b - a), atol=1e-9)


def _obstacle_across_step_1(playback, size):
    """A box centred on r1's tool0 half way along step 1's straight transit (known path of that step)."""
    model = CollisionModel(playback.scene)
    straight = plan_motion(playback.names, playback.num_bearings, steps=[0], model=model).steps[0]
    assert straight.phases[0] == "transit:r1" and straight.phases[1] != "transit:r1"  # one straight segment
    middle = (straight.waypoints[0] + straight.waypoints[1]) / 2
    tool = playback.scene.robots["r1"].base @ link_poses(middle[None])[0, -1]
    return straight, [("obstacle", Primitive("box", (size, size, size)), tf.make_transform(translation=tool[:3, 3]))]


def test_obstacle_across_a_known_path_is_avoided(plan, playback):
    straight, obstacle = _obstacle_across_step_1(playback, 0.06)
    model = CollisionModel(playback.scene, obstacles=obstacle)
    checker = model.checker(["r1"], fixed_q={"r2": step_requests(playback)[0].start["r2"]})
    assert check_path(checker, straight.waypoints[:2], 1.0)[0][2][1] == "obstacle"  # the old path is blocked
    first = plan_motion(plan.names, plan.num_bearings, steps=[0], model=model).steps[0]
    assert first.phases.count("transit:r1") >= 2  # a detour
    assert recheck(model, playback, first, starts(playback, [first])[0]) is None
    again = plan_motion(plan.names, plan.num_bearings, steps=[0], model=CollisionModel(playback.scene, obstacle)).steps[0]
    np.testing.assert_array_equal(first.waypoints, again.waypoints)  # same seed, same path


def test_obstacle_on_the_target_names_step_arm_and_pair(plan, playback):
    request = step_requests(playback)[0]
    target = playback.scene.robots["r1"].base @ request.targets["r1"][0]
    obstacle = [("obstacle", Primitive("box", (0.3, 0.3, 0.3)), tf.make_transform(translation=target[:3, 3] + (0, 0, 0.2)))]
    with pytest.raises(MotionPlanningError) as err:
        plan_motion(plan.names, plan.num_bearings, steps=[0], model=CollisionModel(playback.scene, obstacle))
    assert err.value.step == 0 and err.value.robot == "r1" and "obstacle" in err.value.pair
    assert "step 1 (pick-top r1 be1 t1-s1): robot r1" in str(err.value)


def test_cli_writes_a_trajectory_file_and_rejects_bad_options(tmp_path, capsys):
    ipc = tmp_path / "plan.ipc"
    ipc.write_text("\n".join(json.loads(PLAN.read_text())["plan_names"][:1]) + "\n")
    # a one-step plan is not a valid plan of the task: bad input
    assert main(["motion", str(ipc), "--bearings", "2"]) == 2
    assert main(["motion", str(PLAN), "--planner", "astar"]) == 2
    assert main(["motion", str(PLAN), "--resolution-deg", "nan"]) == 2
    assert main(["motion", str(PLAN), "--out", str(tmp_path / "no-such-folder" / "t.json")]) == 2
    bad = tmp_path / "traj.json"
    bad.write_text('{"format": "jaxpne-trajectory-1", "steps": [{"robots": ["r1"], "waypoints": [[0, 1]], '
                   '"times": [0], "phases": []}]}')
    from jaxpne.core.errors import PlanningInputError

    with pytest.raises(PlanningInputError, match="step 1"):
        load_trajectory(bad)
    capsys.readouterr()


@pytest.mark.slow
def test_cli_plans_the_b2_plan_up_to_the_shared_inspection_spot(tmp_path, capsys):
    # the found b = 2 plan puts be1 on the inspection table while be2 still lies there (the domain lets
    # several bearings share it, the cell has one spot): the planner names that step, arm and pair
    out = tmp_path / "traj.json"
    assert main(["motion", str(PLAN), "--out", str(out)]) == 3
    text = capsys.readouterr().out
    assert "step 15 (place-hi-side r2 be1): robot r2" in text and "be2" in text


@pytest.mark.slow
def test_b1_plan_is_motion_planned_rechecked_and_replayed(tmp_path):
    # every step of the found b = 1 plan (`jaxpne plan --bearings 1 --json`), re-checked at 1 degree,
    # then played back along the planned paths
    plan_file = Path(__file__).parent / "data" / "plan-b1-found.json"
    out = tmp_path / "traj.json"
    assert main(["motion", str(plan_file), "--out", str(out)]) == 0
    plan = load_plan(plan_file)
    playback = prepare(plan.names, plan.num_bearings)
    data = load_trajectory(out, len(plan.names))
    model = CollisionModel(playback.scene)
    from kinematics.motion.step_motion import StepMotion

    motions = [StepMotion(s["step"] - 1, s["action"], tuple(s["robots"]), np.asarray(s["waypoints"]),
                          np.asarray(s["times"]), tuple(s["phases"]), s["effect_time"], 0.0, 0) for s in data["steps"]]
    start = starts(playback, motions)
    for motion in motions:
        assert recheck(model, playback, motion, start[motion.index]) is None, motion.name
    assert main(["replay", str(plan_file), "--traj", str(out)]) == 0


@pytest.mark.slow
def test_b2_capacity_one_collision_level_plan_is_motion_planned_and_rechecked():
    # the b = 2 plan found on the capacity-one domain (one bearing on the inspection table) with
    # `--mode robust --ar collision` (valid with the level's place conditions): every step planned
    # (plan_motion raises on a failing step), including the four handovers, and every segment
    # re-checked at 1 degree in the world of its state (the real resting bearings)
    from jaxpne.problems.bearing import bearing_task
    from jaxpne.apps.playback.plan_input import valid_plan_indices

    from jaxpne.planning.kinematic_reduction import bearing_reduction, conditioned_task

    plan = load_plan(Path(__file__).parent / "data" / "plan-b2-hi1-collision.json")
    task = bearing_task(2, hi_capacity_one=True)
    reduction, _ = bearing_reduction(task, 2, ar_level="collision")
    valid_plan_indices(conditioned_task(task, reduction, None, 2), plan.names)
    assert "(pick-side r2 be2 t2-s1)" in plan.names  # the grasp the level allows only with t2-s2 clear
    playback = prepare(plan.names, plan.num_bearings)
    model = CollisionModel(playback.scene)
    result = plan_motion(plan.names, plan.num_bearings, model=model)
    assert [s.index for s in result.steps] == list(range(len(plan.names)))
    assert sum(len(s.robots) == 2 for s in result.steps) == sum("handover" in n for n in plan.names) > 0
    start = starts(playback, result.steps)
    for motion in result.steps:
        assert recheck(model, playback, motion, start[motion.index]) is None, motion.name


@pytest.mark.slow
def test_a_receiver_left_beside_the_handover_place_goes_in_before_the_giver():
    # b = 3 collision-level plan, step 25 (handover-top-side r1 r2 be1): r2 handed be2 over at step 22
    # and still stands at its handover approach; with r1 at the handover place first, no transit was
    # found within the budget (not with 200 000 checked configurations either); r2 going first is
    # nearly a straight line. Every step up to it planned, that one re-checked at 1 degree.
    plan = load_plan(Path(__file__).parent / "data" / "plan-b3-hi1-collision.json")
    assert plan.names[24] == "(handover-top-side r1 r2 be1)" and plan.names[21] == "(handover-side-top r2 r1 be2)"
    playback = prepare(plan.names, plan.num_bearings)
    model = CollisionModel(playback.scene)
    result = plan_motion(plan.names, plan.num_bearings, model=model, steps=set(range(25)))
    assert [s.index for s in result.steps] == list(range(25))
    handover = result.steps[24]
    transits = [p for p in handover.phases if p.startswith("transit:")]
    assert transits.index("transit:r2") < transits.index("transit:r1"), handover.phases
    assert recheck(model, playback, handover, starts(playback, result.steps)[24]) is None


def test_unwrapping_keeps_the_shoulder_from_swinging_the_arm_down_through_the_table():
    # step 55 of the b = 9 collision-level plan: r2 after a side pick at t2-s1, its approach pose at
    # cam2 has shoulder lift 0.34; the nearest turn, -5.94, is reached from -2.89 only by swinging the
    # upper arm down through the table (no transit found), 0.34 over the top is a free straight line
    from kinematics.motion.ar_levels import HOME_Q
    from kinematics.ik.grasps import unwrap_near
    from kinematics.cell.scene import load_scene

    checker = CollisionModel(load_scene()).checker(["r2"], fixed_q={"r1": HOME_Q})
    start = np.array([0.57, -2.89, -0.39, -3.0, 1.25, 1.57])
    q = np.array([1.29, 0.34 - 2 * np.pi, -0.53, -2.85, 0.93, -0.06])
    unwrapped = unwrap_near(q, start)
    np.testing.assert_allclose(unwrapped, q + [0, 2 * np.pi, 0, 0, 0, 0])
    hit = check_path(checker, np.stack([start, q]), 0.5)[0]
    assert hit is not None and hit[2] == ("r2:wrist_2_link", "t2"), hit
    assert check_path(checker, np.stack([start, unwrapped]), 0.5)[0] is None
    np.testing.assert_allclose(unwrap_near(HOME_Q + [0, 0.3, 0, 0, 0, 0], HOME_Q), HOME_Q + [0, 0.3, 0, 0, 0, 0])


def test_the_next_steps_grasp_choice_found_by_a_child_gives_the_same_motion(plan, playback):
    # plan_motion(parallel=True) takes each step's first grasp choice from a child that found it from
    # where the step before ends; the trajectories and the checks are those found without the child,
    # also round a step left out (its start is the timeline's, not the one the child was asked for)
    from kinematics.motion.choice_prefetch import ChoicePrefetch, first_choice, start_after
    from kinematics.motion.step_motion import MotionSettings

    steps = [0, 1, 2, 4, 5]
    alone = plan_motion(plan.names, plan.num_bearings, steps=steps)
    both = plan_motion(plan.names, plan.num_bearings, steps=steps, parallel=True)
    assert [s.index for s in both.steps] == steps
    for a, b in zip(alone.steps, both.steps):
        assert np.array_equal(a.waypoints, b.waypoints) and np.array_equal(a.times, b.times)
        assert (a.phases, a.checks, a.effect_time) == (b.phases, b.checks, b.effect_time)
    # the child's answer is handed over only for the request and the start it was asked for
    model, settings = CollisionModel(playback.scene), MotionSettings()
    first, second = step_requests(playback)[:2]
    choice = first_choice(model, first, settings)
    prefetch = ChoicePrefetch(playback.scene, settings)
    try:
        after = start_after(first, choice)
        prefetch.ask(second, after)
        moved = {r: q + 1e-12 for r, q in after.items()}
        assert prefetch.take(replace(second, start=moved)) is None
        prefetch.ask(second, after)
        taken = prefetch.take(replace(second, start=after))
        mine = first_choice(model, replace(second, start=after), settings)
        assert taken.keys() == mine.keys() and all(np.array_equal(taken[r][k], mine[r][k]) for r in mine for k in (0, 1))
        assert prefetch.take(replace(second, start=after)) is None  # taken once
    finally:
        prefetch.close()

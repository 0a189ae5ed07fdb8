"""From the cameras to the motion: simulated depth cameras -> OpenCV detector -> detections file ->
``jaxpne plan --detections`` (AR on the estimated poses) -> validated plan -> ``jaxpne motion
--detections`` (every step planned), and the bearings that cannot be used reported by name."""

import json

import numpy as np
import pytest

from jaxpne.problems.bearing import bearing_task, default_placement
from jaxpne.cli import main
from jaxpne.core.validate import validate_plan
from kinematics.motion.collision import link_poses
from kinematics.cell.localization import localize
from kinematics.cell.scene import Place, load_scene


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out + out.err


def cameras_to_motion(tmp_path, capsys, b, seed, jitter_mm, ar="grasp"):
    """The whole chain through the CLI; returns (truth, detections file, plan names, trajectory)."""
    det, plan, traj = tmp_path / f"det-{seed}.json", tmp_path / f"plan-{seed}.json", tmp_path / f"traj-{seed}.json"
    code, out = run(capsys, "localize", "--bearings", b, "--seed", seed, "--jitter-mm", jitter_mm, "--out", det)
    assert code == 0, out
    scene = load_scene()
    truth = localize(scene, default_placement(b), seed=seed, jitter_m=jitter_mm / 1e3).true_xyz  # same simulation
    detected = {d["bearing"]: np.array(d["position"]) for d in json.loads(det.read_text())["detections"]}
    assert sorted(detected) == sorted(truth)
    for bearing, p in detected.items():
        assert np.linalg.norm(p - truth[bearing]) <= 0.003
    code, out = run(capsys, "plan", "--bearings", b, "--detections", det, "--ar", ar, "--json")
    assert code == 0, out
    names = json.loads(out[out.index("{"):])["plan"]
    assert validate_plan(bearing_task(b), [bearing_task(b).action_index(n) for n in names]).ok
    plan.write_text(json.dumps({"task": f"bearing-inspection-{b}", "plan": names}))
    code, out = run(capsys, "motion", plan, "--bearings", b, "--detections", det, "--out", traj)
    assert code == 0, out
    assert f"{len(names)} steps planned collision-free" in out
    return scene, truth, detected, names, json.loads(traj.read_text())


def grasp_site_at_pick(scene, trajectory, step):
    """World origin of the grasp frame at the grasp configuration of a pick step (start of the dwell)."""
    s = trajectory["steps"][step]
    (robot,) = s["robots"]
    q = np.asarray(s["waypoints"][s["phases"].index("dwell")])
    tool0 = scene.robots[robot].base @ link_poses(q[None])[0, -1]
    grasp = "top" if "-top" in s["action"] else "side"
    return (tool0 @ scene.robots[robot].gripper.tool0_to_grasp[grasp])[:3, 3]


def test_b1_from_the_cameras_to_a_motion_planned_plan(tmp_path, capsys):
    scene, truth, detected, names, trajectory = cameras_to_motion(tmp_path, capsys, 1, seed=3, jitter_mm=4.0)
    nominal = scene.places(1)["t1-s1"].position
    assert np.linalg.norm(truth["be1"] - nominal) > 0.001  # the bearing is off its spot ...
    assert names[0] == "(pick-top r1 be1 t1-s1)" and len(trajectory["steps"]) == len(names)
    site = grasp_site_at_pick(scene, trajectory, 0)
    # ... and the planned grasp is on the detected bearing (IK tolerance), not on the spot
    assert np.linalg.norm(site - detected["be1"]) < 1e-4
    assert np.linalg.norm(site - nominal) > 0.001
    # the playback draws the bearing where it was detected and follows the planned paths
    code, out = run(capsys, "replay", tmp_path / "plan-3.json", "--detections", tmp_path / "det-3.json",
                    "--traj", tmp_path / "traj-3.json")
    assert code == 0, out
    from jaxpne.apps.cmd.localize_cmd import detected_scene
    from jaxpne.apps.playback.replay import prepare

    playback = prepare(names, 1, detected_scene(tmp_path / "det-3.json", scene, {"be1": "t1-s1"}, 1))
    np.testing.assert_allclose(playback.timeline.bearing_pose("be1", 0.0)[:3, 3], detected["be1"], atol=1e-9)


def test_a_covered_bearing_and_one_out_of_reach_are_named(tmp_path, capsys):
    det = tmp_path / "det.json"
    code, out = run(capsys, "localize", "--bearings", 2, "--hide", "be2", "--out", det)
    assert code == 3 and "not detected: be2 (near t2-s1)" in out and "1 of 2 bearings detected" in out
    code, out = run(capsys, "plan", "--bearings", 2, "--detections", det)
    assert code == 2 and str(det) in out and "not detected: be2 (on t2-s1" in out and "Traceback" not in out
    # a bearing detected at the far end of t1, 0.67 m from r1's base: no robot reaches it
    assert run(capsys, "localize", "--bearings", 1, "--out", det)[0] == 0
    data = json.loads(det.read_text())
    data["detections"][0]["position"] = [-0.65, 0.60, data["detections"][0]["position"][2]]
    det.write_text(json.dumps(data))
    code, out = run(capsys, "plan", "--bearings", 1, "--detections", det)
    assert code == 3 and "out of reach" in out and "be1 at (-0.650, 0.600" in out and "r1@t1-s1/top" in out
    code, out = run(capsys, "motion", tmp_path / "none.json", "--bearings", 1, "--detections", det)
    assert code == 2  # the plan file is checked first


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_b1_on_estimated_poses_is_collision_free_where_the_bearing_really_lies(tmp_path, capsys, seed):
    """--ar collision on the estimated pose, every planned step re-checked at 1 degree in the world
    where the bearing truly lies (5 mm off its spot)."""
    from jaxpne.apps.playback.replay import prepare
    from kinematics.motion.collision import CollisionModel
    from kinematics.motion.step_motion import StepMotion
    from helpers import recheck, starts

    scene, truth, detected, names, trajectory = cameras_to_motion(tmp_path, capsys, 1, seed, 5.0, ar="collision")
    true_scene = scene.with_spot_poses({"t1-s1": Place("t1-s1", truth["be1"], np.array([0.0, 0.0, 1.0]))}, "truth")
    playback = prepare(names, 1, true_scene)
    model = CollisionModel(true_scene)
    motions = [StepMotion(s["step"] - 1, s["action"], tuple(s["robots"]), np.asarray(s["waypoints"]),
                          np.asarray(s["times"]), tuple(s["phases"]), s["effect_time"], 0.0, 0)
               for s in trajectory["steps"]]
    start = starts(playback, motions)
    for motion in motions:
        assert recheck(model, playback, motion, start[motion.index]) is None, motion.name
    assert np.linalg.norm(grasp_site_at_pick(scene, trajectory, 0) - truth["be1"]) <= 0.003

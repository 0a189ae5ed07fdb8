"""Playback without a browser: plan input, motion timeline, animation tracks (no Meshcat server)."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from jaxpne.problems.bearing import FACES, bearing_task
from jaxpne.core.errors import PlanningInputError
from jaxpne.apps.playback import arm_chain, keyframes
from kinematics.ik.grasps import APPROACH_M
from jaxpne.apps.playback.animation import build_animation, keep_changes, overlay_html, sample_times, step_labels
from jaxpne.apps.playback.plan_input import initial_spots, load_plan, parse_plan, valid_plan_indices
from jaxpne.apps.playback.replay import prepare
from jaxpne.apps.playback.scene_graph import label_png, tube_mesh
from kinematics.model import ur3e
from kinematics.cell.global_actions import global_actions
from kinematics.ik.batched_ik import solve_feasibility
from kinematics.cell.scene import load_scene

DATA = Path(__file__).parent / "data"
PLAN_B1 = [
    "(pick-top r1 be1 t1-s1)", "(present-bottom-top r1 be1 cam1)", "(present-side1 r1 be1 cam1)",
    "(present-side2 r1 be1 cam1)", "(handover-top-side r1 r2 be1)", "(present-top r2 be1 cam2)",
    "(place-hi-side r2 be1)", "(pick-hi-side r2 be1)", "(handover-side-top r2 r1 be1)", "(discard-top r1 be1)",
]


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def table1(scene):
    return solve_feasibility(scene, global_actions(scene, 1))


def timeline_for(plan, scene, table, b=1, action_s=2.0):
    return keyframes.build_timeline(plan, scene, b, dict(zip(table.names, table.q)), initial_spots(bearing_task(b)),
                                 action_s=action_s, feasible=table.by_name(),
                                 targets_in_base=dict(zip(table.names, table.targets)))


@pytest.fixture(scope="module")
def tl1(scene, table1):
    return timeline_for(PLAN_B1, scene, table1)


# --- the arm model the playback draws ----------------------------------------------------------------
def test_arm_chain_matches_the_dh_model():
    qs = np.random.default_rng(7).uniform(-2 * math.pi, 2 * math.pi, (20, 6))
    for q in qs:
        np.testing.assert_allclose(arm_chain.tool0_in_base(q), ur3e.dh_forward_kinematics(q), atol=1e-12)
    assert [j.name for j in arm_chain.revolute_joints()] == list(ur3e.JOINT_NAMES)


def test_unwrap_near_keeps_forward_kinematics_and_shortens_moves():
    from kinematics.ik.grasps import unwrap_near

    rng = np.random.default_rng(3)
    others = [0, 3, 4, 5]  # the shoulder lift may take another turn (never through the mount, test_motion.py)
    for k in range(100):
        # references anywhere inside the +-2 pi limits; within pi of one is always possible for |ref| <= pi
        wide = k % 2 == 0
        q = rng.uniform(-math.pi, math.pi, 6)
        ref = rng.uniform(-2 * math.pi, 2 * math.pi, 6) if wide else rng.uniform(-math.pi, math.pi, 6)
        out = unwrap_near(q, ref)
        np.testing.assert_allclose(ur3e.dh_forward_kinematics(out), ur3e.dh_forward_kinematics(q), atol=1e-9)
        assert ur3e.within_limits(out)
        assert out[2] == q[2]  # the elbow is never turned round
        if not wide:
            assert np.all(np.abs(out[others] - ref[others]) <= math.pi + 1e-9)


# --- timing --------------------------------------------------------------------------------------------
def test_timing_is_plan_length_times_action_duration(tl1):
    assert tl1.duration == pytest.approx(len(PLAN_B1) * 2.0)
    assert [s.start for s in tl1.steps] == pytest.approx([2.0 * k for k in range(len(PLAN_B1))])
    assert all(s.end - s.start == pytest.approx(2.0) for s in tl1.steps)
    for track in tl1.robots.values():
        assert track.times[0] == 0.0 and track.times[-1] == pytest.approx(tl1.duration)
        assert np.all(np.diff(track.times) >= 0)
    assert [tl1.step_at(s.start + 0.1).index for s in tl1.steps] == list(range(len(PLAN_B1)))
    assert tl1.step_at(tl1.duration).index == len(PLAN_B1) - 1


def test_only_the_named_robots_move(tl1):
    for step in tl1.steps:
        for robot in ("r1", "r2"):
            moved = np.abs(tl1.q_at(robot, step.end) - tl1.q_at(robot, step.start)).max() + \
                np.abs(tl1.q_at(robot, step.effect_time) - tl1.q_at(robot, step.start)).max()
            assert (moved > 1e-6) == (robot in step.robots), (step.name, robot)


def test_the_arm_reaches_each_global_action_target(scene, table1, tl1):
    targets = {n: scene.robots[r].base @ t for n, r, t in zip(table1.names, table1.robots, table1.targets)}
    for step in tl1.steps:
        for robot in step.robots:
            name = next(n for n in targets if n.startswith(f"{robot}@") and
                        n in {f"{r}@{p}/{g}" for r, p, g in _needs(scene, step)})
            reached = tl1.tool0_world(robot, step.effect_time)
            assert np.linalg.norm(reached[:3, 3] - targets[name][:3, 3]) < 2e-3, (step.name, name)
            # the approach pose: same orientation, tool0 backed off along its z axis or lifted
            approach = tl1.tool0_world(robot, step.start + keyframes.TO_APPROACH * tl1.action_s)
            np.testing.assert_allclose(approach[:3, :3], reached[:3, :3], atol=1e-6)
            back = (np.linalg.inv(reached) @ approach)[:3, 3]
            lift = approach[:3, 3] - reached[:3, 3]
            most = max(APPROACH_M) + 1e-6
            along_z = np.allclose(back[:2], 0, atol=1e-6) and -most <= back[2] <= -0.02
            lifted = np.allclose(lift[:2], 0, atol=1e-6) and 0.02 <= lift[2] <= most
            backed_then_lifted = False  # backed off the least, then lifted (the motion planner's last options)
            for d in APPROACH_M[:2]:
                lowered = approach.copy()
                lowered[2, 3] -= d
                backed = (np.linalg.inv(reached) @ lowered)[:3, 3]
                backed_then_lifted |= bool(np.allclose(backed, [0, 0, -min(APPROACH_M)], atol=1e-6))
            assert along_z or lifted or backed_then_lifted, (step.name, robot, back, lift)


def _needs(scene, step):
    from kinematics.cell.global_actions import needed_globals

    schema, args = keyframes.parse_action(step.name)
    return needed_globals(scene, schema, args, 1)


# --- the bearing: attachment follows pick / place / handover / discard ---------------------------------
def test_bearing_attachment_follows_the_plan(scene, tl1):
    holders = [tl1.holder_at("be1", s.effect_time + 1e-6) for s in tl1.steps]
    assert holders == ["r1", "r1", "r1", "r1", "r2", "r2", None, "r2", "r1", None]
    assert tl1.holder_at("be1", 0.0) is None
    # before the first grasp the bearing lies on its spot; afterwards it rides with the gripper
    spot = scene.places(1)["t1-s1"].position
    np.testing.assert_allclose(tl1.bearing_pose("be1", tl1.steps[0].effect_time - 1e-6)[:3, 3], spot, atol=1e-9)
    t_in_hand = np.linspace(tl1.steps[0].effect_time + 0.01, tl1.steps[4].effect_time - 0.01, 25)
    rel = [np.linalg.inv(tl1.tool0_world("r1", t)) @ tl1.bearing_pose("be1", t) for t in t_in_hand]
    np.testing.assert_allclose(np.stack(rel), np.broadcast_to(rel[0], (25, 4, 4)), atol=1e-9)
    assert np.ptp([tl1.bearing_pose("be1", t)[:3, 3] for t in t_in_hand], axis=0).max() > 0.1  # it moved
    # placed for human inspection: it stays on the inspection table until picked again
    hi = scene.places(1)["hi"].position
    for t in np.linspace(tl1.steps[6].effect_time + 0.01, tl1.steps[7].effect_time - 0.01, 5):
        np.testing.assert_allclose(tl1.bearing_pose("be1", t)[:3, 3], hi, atol=2e-3)
    # discarded: on the conveyor, slid along the belt (its long axis) away from the drop point, still on it
    conveyor = scene.places(1)["conveyor"].position
    centre, size = scene.surfaces["conveyor"]
    along = int(np.argmax(size[:2]))
    end = tl1.bearing_pose("be1", tl1.duration)[:3, 3]
    assert end[1 - along] == pytest.approx(conveyor[1 - along], abs=2e-3)
    assert end[2] == pytest.approx(conveyor[2], abs=2e-3)
    assert abs(end[along] - conveyor[along]) > scene.bearing.outer_diameter
    assert np.all(np.abs(end[:2] - centre[:2]) <= np.array(size[:2]) / 2)


def test_faces_are_marked_once_presented(tl1):
    presents = [s for s in tl1.steps if s.kind == "present"]
    assert [(s.bearing, s.face) for s in presents] == [
        ("be1", "bottom"), ("be1", "side1"), ("be1", "side2"), ("be1", "top")]
    for s in presents:
        assert ("be1", s.face) not in tl1.presented_at(s.effect_time - 1e-6)
        assert ("be1", s.face) in tl1.presented_at(s.effect_time)
    assert tl1.presented_at(0.0) == set()
    assert tl1.presented_at(tl1.duration) == {("be1", f) for f in FACES}


def test_two_bearings_and_infeasible_steps_are_reported(scene):
    plan = load_plan(DATA / "plan-b2.json")
    pb = prepare(plan.names, plan.num_bearings, scene)
    tl = pb.timeline
    assert tl.duration == pytest.approx(len(plan.names) * 2.5)
    # the fixture is the docs' canonical b = 2 plan: each robot works at its own table and camera,
    # be2's top face with the side grasp at t2-s1 that the spin search made reachable: no IK miss
    assert pb.infeasible_steps == []
    # step 13 moved to r1's camera: r2 cannot reach cam1 (global action robot@place:face/grasp)
    far = list(plan.names)
    assert far[12] == "(present-side1 r2 be2 cam2)"
    far[12] = "(present-side1 r2 be2 cam1)"
    assert prepare(far, 2, scene).infeasible_steps == [(13, "(present-side1 r2 be2 cam1)", ("r2@cam1:side1/top",))]
    assert tl.holder_at("be1", tl.duration) is None and tl.holder_at("be2", tl.duration) is None
    a, b = tl.bearing_pose("be1", tl.duration)[:3, 3], tl.bearing_pose("be2", tl.duration)[:3, 3]
    assert np.linalg.norm(a - b) >= scene.bearing.outer_diameter  # the second one did not land on the first
    assert tl.presented_at(tl.duration) == {(be, f) for be in ("be1", "be2") for f in FACES}


# --- errors -------------------------------------------------------------------------------------------
def test_unknown_action_is_a_clear_error(scene, table1):
    with pytest.raises(ValueError, match=r"step 2 \(juggle r1 be1\): unknown action 'juggle'.*pick-top"):
        timeline_for(["(pick-top r1 be1 t1-s1)", "(juggle r1 be1)"], scene, table1)


def test_motion_that_contradicts_the_bearings_is_an_error(scene, table1):
    with pytest.raises(ValueError, match=r"step 1 \(place-top r1 be1 t1-s1\): r1 lets it go, but be1 is not held"):
        timeline_for(["(place-top r1 be1 t1-s1)"], scene, table1)
    with pytest.raises(ValueError, match="place 't1-s5' is not in scene"):
        timeline_for(["(pick-top r1 be1 t1-s5)"], scene, table1)


def test_plan_input_formats_and_errors(tmp_path):
    js = parse_plan(json.dumps({"plan": PLAN_B1, "num_subgoals": 6, "task": "bearing-inspection-1"}))
    assert js.num_bearings == 1 and js.names == tuple(PLAN_B1)
    ipc = tmp_path / "p.ipc"
    ipc.write_text("; a comment\n" + "\n".join(PLAN_B1) + "\n; cost = 10 (unit cost)\n")
    assert load_plan(ipc, 1).names == tuple(PLAN_B1)
    with pytest.raises(PlanningInputError, match="give --bearings B"):
        load_plan(ipc)
    with pytest.raises(PlanningInputError, match="b = 1 bearings, --bearings says 2"):
        parse_plan(json.dumps({"plan": PLAN_B1, "num_subgoals": 6}), 2)
    with pytest.raises(PlanningInputError, match="num_subgoals and task disagree"):
        parse_plan(json.dumps({"plan": PLAN_B1, "num_subgoals": 6, "task": "bearing-inspection-2"}))
    # one plan reader (jaxpne.core.plans): names in "plan" (what `jaxpne plan --json` writes), or in
    # "plan_names" (older output, indices in "plan"); indices alone depend on the grounding: refused
    task = bearing_task(1)
    found = {"task": task.name, "num_subgoals": 6, "solved": True, "plan": [task.action_index(n) for n in PLAN_B1]}
    with pytest.raises(PlanningInputError, match="no action names"):
        parse_plan(json.dumps(found))
    assert parse_plan(json.dumps({**found, "plan_names": PLAN_B1})).names == tuple(PLAN_B1)
    assert parse_plan(json.dumps({**found, "plan": PLAN_B1})).names == tuple(PLAN_B1)
    with pytest.raises(PlanningInputError, match="holds no plan .*node_limit"):
        parse_plan(json.dumps({**found, "solved": False, "reason": "node_limit", "plan": []}))
    with pytest.raises(PlanningInputError, match="plan file: no such file"):
        load_plan(tmp_path / "missing.json")
    with pytest.raises(PlanningInputError, match="step 1: .*not applicable"):
        valid_plan_indices(task, PLAN_B1[1:])
    with pytest.raises(PlanningInputError, match="unmet goal"):
        valid_plan_indices(task, PLAN_B1[:-1])


def test_cli_without_output_checks_the_plan_only(capsys, tmp_path):
    from jaxpne.cli import main

    assert main(["replay", str(DATA / "plan-b2.json")]) == 0
    assert "21 steps, 52.5 s of animation" in capsys.readouterr().out
    assert main(["replay", str(DATA / "plan-b2.json"), "--bearings", "3"]) == 2
    # symbolically valid, but r1 cannot reach cam2: played anyway, with a warning per such step
    far = [n.replace("r1 be1 cam1", "r1 be1 cam2") for n in PLAN_B1]
    path = tmp_path / "far.ipc"
    path.write_text("\n".join(far) + "\n")
    assert main(["replay", str(path), "--bearings", "1"]) == 0
    out = capsys.readouterr().out
    for step, face in ((2, "bottom"), (3, "side1"), (4, "side2")):
        assert f"warning: step {step} {far[step - 1]}: IK found no solution for r1@cam2:{face}/top" in out
    assert out.count("warning:") == 3


# --- animation tracks (built without a server: only node paths are needed) ------------------------------
def _offline_vis():
    import meshcat

    return meshcat.Visualizer(window=SimpleNamespace())


def test_animation_tracks_span_the_plan(tl1):
    fps = 30
    anim = build_animation(_offline_vis(), tl1, fps).lower()
    assert len(anim) == 2 * 6 + 1 + 4 + len(PLAN_B1)  # joints, bearing pose, its face markers, labels
    for entry in anim:
        for track in entry["clip"]["tracks"]:
            times = [k["time"] for k in track["keys"]]
            assert times[0] == 0 and times[-1] == pytest.approx(tl1.duration * fps), (entry["path"], track["name"])
            assert times == sorted(times)
    labels = {e["path"]: e["clip"]["tracks"][0]["keys"] for e in anim if "/labels/" in e["path"]}
    third = labels["/meshcat/jaxpne/labels/2"]
    assert [(k["time"], k["value"]) for k in third] == [(0, False), (120, True), (180, False), (600, False)]


def test_sampling_and_key_reduction():
    t = sample_times(2.5, 30)
    assert t[0] == 0 and t[-1] == 2.5 and len(t) == 76
    assert sample_times(1.01, 10)[-1] == 1.01
    v = np.array([[0.0], [0.0], [0.0], [1.0], [1.0], [1.0]])
    assert keep_changes(v).tolist() == [0, 2, 3, 5]


def test_labels_overlay_and_bearing_mesh(scene, table1, tl1):
    assert [s.text for s in step_labels(tl1).panels][:2] == ["(pick-top r1 be1 t1-s1)", "(present-bottom-top r1 be1 cam1)"]
    assert all(label.warning == "" for label in step_labels(tl1).panels)
    far = timeline_for([n.replace("r1 be1 cam1", "r1 be1 cam2") for n in PLAN_B1], scene, table1)
    labels = step_labels(far)
    assert [labels.panels[k].warning for k in labels.of_step][:5] == ["", "IK miss", "IK miss", "IK miss", ""]
    assert "(present-side1 r1 be1 cam2)  [IK miss]" in overlay_html(far)
    assert label_png("x").startswith(b"\x89PNG")
    page = overlay_html(tl1)
    assert '"(discard-top r1 be1)"' in page and "stepSeconds = 2.0" in page
    v, f = tube_mesh(0.0175, 0.036, -0.0165, 0.0165, segments=12)
    assert v.shape == (4 * 24, 3) and f.shape == (4 * 24, 3) and f.max() < len(v)
    r = np.hypot(v[:, 0], v[:, 1])
    assert r.min() == pytest.approx(0.0175) and r.max() == pytest.approx(0.036)  # a hole in the middle
    # the outer wall's triangles face away from the axis
    tri = v[f[:24]]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = tri.mean(axis=1)
    assert np.all(np.einsum("ij,ij->i", normal[:, :2], centre[:, :2]) > 0)


CYCLE = ["(pick-top r1 be1 t1-s1)", "(place-top r1 be1 t1-s1)"]


def test_a_repeated_action_shares_its_label_panel(scene, table1):
    """Labels are drawn once per distinct text: a long plan that repeats its actions costs panels
    (PNG drawings, scene nodes, tracks) per distinct action, not per step."""
    tl = timeline_for(CYCLE * 3 + PLAN_B1, scene, table1)
    labels = step_labels(tl)
    assert len(labels.panels) == len(PLAN_B1) + 1  # the place is the one action PLAN_B1 does not have
    assert labels.of_step[:7] == [0, 1, 0, 1, 0, 1, 0]  # PLAN_B1 starts with the cycle's pick
    anim = build_animation(_offline_vis(), tl, 30).lower()
    tracks = {e["path"]: e["clip"]["tracks"][0]["keys"] for e in anim if "/labels/" in e["path"]}
    assert len(tracks) == len(labels.panels)
    pick = [(k["time"], k["value"]) for k in tracks["/meshcat/jaxpne/labels/0"]]  # 2 s a step, 30 fps
    assert pick == [(0, True), (60, False), (120, True), (180, False), (240, True), (300, False), (360, True),
                    (420, False), (960, False)]
    # consecutive steps with one label keep it shown: no hide and show at the same moment
    same = step_labels(timeline_for(CYCLE[:1], scene, table1))
    assert same.of_step == [0]


def test_batched_bearing_poses_and_quaternions_match_the_one_by_one_ones(tl1):
    from meshcat.transformations import quaternion_from_matrix

    from jaxpne.apps.playback.animation import bearing_poses, continuous_quaternions, matrix_quaternions_xyzw

    times = sample_times(tl1.duration, 7)
    poses = bearing_poses(tl1, "be1", times)
    for t, pose in zip(times, poses):
        np.testing.assert_allclose(pose, tl1.bearing_pose("be1", t), atol=1e-12)
    quats = matrix_quaternions_xyzw(poses)
    for pose, q in zip(poses, quats):
        w, x, y, z = quaternion_from_matrix(pose)
        np.testing.assert_allclose(q, [x, y, z, w], atol=1e-12)
    flipped = quats * np.where(np.arange(len(quats)) % 3 == 1, -1.0, 1.0)[:, None]
    smooth = continuous_quaternions(flipped)
    assert np.all(np.einsum("ij,ij->i", smooth[1:], smooth[:-1]) >= 0)
    np.testing.assert_allclose(np.abs(smooth), np.abs(flipped))


def test_the_playback_packer_writes_meshcat_s_bytes(scene, tl1):
    """The server's packer (C msgpack) gives the bytes meshcat's own umsgpack gives, for an
    animation and for geometry with typed arrays (msgpack extension values)."""
    import meshcat.geometry as g
    import umsgpack
    from meshcat.commands import SetAnimation, SetObject
    from meshcat.path import Path as MeshcatPath

    from jaxpne.apps.playback.server import pack_command

    vis = _offline_vis()
    commands = [SetAnimation(build_animation(vis, tl1, 10)),
                SetObject(g.TriangularMeshGeometry(*tube_mesh(0.0175, 0.036, -0.0165, 0.0165, segments=12)),
                          g.MeshLambertMaterial(color=0xB0B6BC), MeshcatPath(("meshcat", "x")))]
    for command in commands:
        data = command.lower()
        assert pack_command(data) == umsgpack.packb(data)


@pytest.mark.slow  # a Meshcat server: 5-8 s here
def test_replay_progress_bar_counts_its_stages(tmp_path, capsys):
    """The progress bar of a long replay ends at its total: every stage ticks once."""
    from jaxpne.apps.playback.replay import replay

    replay(PLAN_B1, 1, html=tmp_path / "r.html", progress=True)
    err = capsys.readouterr().err
    assert "6/6 stages" in err and "7/" not in err and "/None" not in err
    assert (tmp_path / "r.html").stat().st_size > 0 and [p.name for p in tmp_path.iterdir()] == ["r.html"]


def test_discarded_bearings_come_to_rest_apart(scene):
    # nine discards at the drop point: each rests on the belt's centre line, no two within a bearing's
    # diameter (the ride used to stop at the belt's end, stacking the fifth and later ones there)
    from jaxpne.apps.playback.keyframes import _conveyor_slide

    drop = np.eye(4)
    drop[:3, 3] = scene.places(1)["conveyor"].position
    ends = np.array([_conveyor_slide(scene, "conveyor", drop, k)[:3, 3] for k in range(9)])
    gaps = np.linalg.norm(ends[:, None] - ends[None], axis=-1) + np.eye(9)
    assert gaps.min() >= scene.bearing.outer_diameter
    np.testing.assert_allclose(ends[:, 1:], np.broadcast_to(drop[1:3, 3], (9, 2)), atol=1e-12)  # along x only
    centre, size = scene.surfaces["conveyor"]
    assert abs(ends[0, 0] - centre[0]) < size[0] / 2  # the first lies on the belt


def test_labels_rendered_by_the_child_are_the_panels_and_the_missing_ones_are_drawn_in_place():
    from jaxpne.apps.playback.label_prefetch import LabelPrefetch
    from jaxpne.apps.playback.scene_graph import LabelText, draw_labels

    labels = [LabelText("(pick-top r1 be1 t1-s1)"), LabelText("(discard-top r1 be1)", "IK miss")]
    prefetch = LabelPrefetch(labels + labels[:1])  # a repeated label is rendered once
    pngs = prefetch.result()
    assert pngs == {label: label_png(label.text, label.warning) for label in labels}
    prefetch.close()  # closing twice is harmless

    drawn = {}

    class Node:
        def __init__(self, path):
            self.path = path

        def set_object(self, geometry, material=None):
            drawn[self.path] = material.map.image.data

        def set_transform(self, pose):
            pass

    class Vis:
        def __getitem__(self, path):
            return Node(path)

    other = LabelText("(present-top r2 be1 cam2)")
    draw_labels(Vis(), labels + [other], pngs={labels[0]: b"rendered before", **{other: pngs[labels[1]]}})
    assert list(drawn.values()) == [b"rendered before", label_png(labels[1].text, labels[1].warning),
                                    pngs[labels[1]]]

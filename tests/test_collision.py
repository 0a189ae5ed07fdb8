"""The cell's collision model (coal): known colliding and free configurations, batched = plain loop."""

import math

import numpy as np
import pytest

from kinematics.ik import analytic_ik

from kinematics.model import ur3e
from kinematics.model import transforms as tf
from kinematics.motion.collision import Attachment, CollisionModel, link_poses
from kinematics.motion.collision_reference import first_collision_reference
from kinematics.cell.scene import load_scene

HOME = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])


@pytest.fixture(scope="module")
def model():
    return CollisionModel(load_scene())


def ik_branches(pose_in_base):
    q = analytic_ik.inverse_kinematics(pose_in_base)
    return q[~np.isnan(q).any(axis=1)]


def test_link_frames_match_the_dh_model():
    q = np.random.default_rng(3).uniform(-math.pi, math.pi, (50, 6))
    frames = link_poses(q)
    np.testing.assert_allclose(frames[:, -1], ur3e.dh_forward_kinematics(q), atol=1e-9)


def test_both_arms_at_home_are_free(model):
    checker = model.checker(["r1", "r2"])
    assert checker.first_collision(np.concatenate([HOME, HOME])[None]) == [None]


def test_tool_below_the_work_surface_collides(model):
    # tool0 pointing down 5 cm below the tables' top, 0.35 m in front of r1: some part of the wrist or the
    # gripper must be under the surface, whichever IK branch
    scene = model.scene
    pose_world = tf.make_transform(tf.rot_x(math.pi), (-0.35, 0.35, -0.05))
    branches = ik_branches(tf.invert(scene.robots["r1"].base) @ pose_world)
    assert len(branches)
    hits = model.checker(["r1"]).first_collision(branches)
    assert all(h is not None and h[1] in ("work-surface", "t1") for h in hits), hits


def test_arm_arm_collision_is_found(model):
    # r2's tool0 put exactly where r1's tool0 is (grippers would overlap): every IK branch collides with r1
    scene = model.scene
    q1 = ik_branches(tf.invert(scene.robots["r1"].base) @ tf.make_transform(tf.rot_x(math.pi), (0.0, 0.25, 0.25)))[0]
    tool1 = scene.robots["r1"].base @ link_poses(q1[None])[0, -1]
    branches = ik_branches(tf.invert(scene.robots["r2"].base) @ tool1)
    assert len(branches)
    hits = model.checker(["r2"], fixed_q={"r1": q1}).first_collision(branches)
    assert all(h is not None and h[0].startswith("r2:") and h[1].startswith("r1:") for h in hits), hits


def test_held_bearing_through_a_table_collides_and_allowed_pairs_are_skipped(model):
    scene = model.scene
    spot = scene.tables["t1"].spot_surface(3)
    # tool0 pointing down, the bearing 0.10 m below tool0 (the small gripper's top grasp), pushed 5 mm into t1 (the finger tip, 1 cm past the centre, stays above it)
    tool_world = tf.make_transform(tf.rot_x(math.pi), spot + (0.0, 0.0, 0.10 + scene.bearing.width / 2 - 0.005))
    q = ik_branches(tf.invert(scene.robots["r1"].base) @ tool_world)
    q = q[np.abs(q[:, 2]) > 0.1][:1]
    offset = tf.make_transform(tf.rot_x(math.pi), (0.0, 0.0, 0.10))  # bearing axis up, 0.1 m along tool z
    held = [Attachment("r1", "be1", offset)]
    hits = model.checker(["r1"], held=held).first_collision(q)
    assert hits[0] is not None and hits[0][0] == "be1", hits
    # the same pose 3 cm higher: the bearing is clear of the table and the gripper holding it is not a hit
    q_up = ik_branches(tf.invert(scene.robots["r1"].base) @ (tf.make_transform(translation=(0, 0, 0.03)) @ tool_world))
    q_up = q_up[np.argmin(np.abs(q_up - q).sum(axis=1))][None]
    assert model.checker(["r1"], held=held).first_collision(q_up) == [None]
    # a resting bearing at the spot: the gripper reaching it collides unless the pair is allowed
    rest = {"be2": tf.make_transform(translation=spot + (0, 0, scene.bearing.width / 2))}
    grasp = ik_branches(tf.invert(scene.robots["r1"].base) @ tf.make_transform(
        tf.rot_x(math.pi), spot + (0.0, 0.0, 0.10 + scene.bearing.width / 2)))
    grasp = grasp[np.argmin(np.abs(grasp - q).sum(axis=1))][None]
    assert model.checker(["r1"], resting=rest).first_collision(grasp)[0] == ("r1:gripper", "be2")
    assert model.checker(["r1"], resting=rest, allowed=[("r1:gripper", "be2")]).first_collision(grasp) == [None]


def test_batched_check_agrees_with_the_plain_loop(model):
    rng = np.random.default_rng(5)
    checker = model.checker(["r1", "r2"], held=[Attachment("r2", "be1", tf.make_transform(translation=(0, 0, 0.14)))],
                            resting={"be2": tf.make_transform(translation=(-0.65, 0.03, 0.0165))})
    q = np.concatenate([HOME, HOME]) + rng.normal(0.0, 0.8, (150, 12))
    batched = checker.first_collision(q)
    plain = first_collision_reference(checker, q)
    assert [b is None for b in batched] == [p is None for p in plain]
    assert 15 < sum(b is None for b in batched) < 140  # both kinds present
    # a reported pair is a real contact: re-checking only that configuration with the plain loop finds one
    for k in [i for i, b in enumerate(batched) if b is not None][:20]:
        assert first_collision_reference(checker, q[k:k + 1])[0] is not None


def test_margin_widens_the_check(model):
    checker = model.checker(["r1"])
    assert checker.free(HOME[None])[0]
    lowest_joint = min((model.scene.robots["r1"].base @ link_poses(HOME[None])[0])[2:, 2, 3])  # shoulder on
    assert not checker.free(HOME[None], margin=lowest_joint + 0.05)[0]  # 5 cm deeper than the work surface


def test_bad_joint_count_is_an_error(model):
    with pytest.raises(ValueError, match="joints"):
        model.checker(["r1"]).first_collision(np.zeros((1, 12)))


def test_a_short_segment_drops_far_pairs_and_agrees_with_the_plain_loop(model):
    # a straight joint-space line from home into the table in front of r1, at 0.5 degrees as the planner
    # checks: the pairs apart over the whole segment are dropped before the per-configuration test, and
    # the answer (free or which pair) is that of the plain loop at every configuration, margin or not
    scene = model.scene
    target = tf.make_transform(tf.rot_x(math.pi), (-0.35, 0.35, -0.05))
    q_goal = ik_branches(tf.invert(scene.robots["r1"].base) @ target)[0]
    steps = int(np.ceil(np.max(np.abs(q_goal - HOME)) / math.radians(0.5)))
    q = HOME + np.linspace(0.0, 1.0, steps + 1)[:, None] * (q_goal - HOME)
    checker = model.checker(["r1"], fixed_q={"r2": HOME},
                            resting={"be2": tf.make_transform(translation=(-0.65, 0.03, 0.0165))})
    for start in range(0, len(q), 64):
        chunk = q[start:start + 64]
        _, cent, extent = checker.body_boxes(chunk)
        ks, kd = checker.swept_pairs(cent, extent, 0.0)
        assert len(ks) < len(checker.static_pairs)  # the sweep drops pairs here (r2's far links, t2, ...)
        # every pair whose boxes overlap at some configuration of the chunk is kept
        a, (i, j) = checker.static_pairs[:, 1], checker.dual_pairs[:, 1:].T
        touch = np.all(np.abs(cent[:, a] - checker.static_centre) <= extent[:, a] + checker.static_extent, axis=-1)
        assert set(np.flatnonzero(touch.any(axis=0))) <= set(ks.tolist())
        touch = np.all(np.abs(cent[:, i] - cent[:, j]) <= extent[:, i] + extent[:, j], axis=-1)
        assert set(np.flatnonzero(touch.any(axis=0))) <= set(kd.tolist())
    for margin in (0.0, 0.002):
        batched = checker.first_collision(q, margin)
        assert batched == first_collision_reference(checker, q, margin)
        assert [h for h in batched if h is not None] and batched[0] is None  # both kinds along the line
        assert batched[:70] == [checker.first_collision(c[None], margin)[0] for c in q[:70]]


def test_a_polyline_checked_again_in_the_same_situation_is_answered_from_the_first_check(model, monkeypatch):
    from kinematics.motion import transit

    down = np.stack([HOME, HOME + [0.0, 0.8, 0.0, 0.0, 0.0, 0.0]])  # the shoulder turns the gripper down
    checker = model.checker(["r1"], fixed_q={"r2": HOME})
    first = transit.check_path(checker, down, 0.5)
    assert first[0][2] == ("r1:gripper", "work-surface") and first[1] == 93
    calls = []
    monkeypatch.setattr(type(checker), "first_hit", lambda self, *a, **k: calls.append(1))
    again = transit.check_path(checker, down.copy(), 0.5)
    assert again[0][2] == first[0][2] and again[1] == first[1] and not calls  # the same answer and count
    transit.check_path(checker, down, 1.0)  # another resolution is checked
    assert calls
    calls.clear()
    other = model.checker(["r1"], fixed_q={"r2": HOME}, allowed=[("r1:gripper", "work-surface")])
    transit.check_path(other, down, 0.5)  # another situation is checked (its own answer)
    assert calls

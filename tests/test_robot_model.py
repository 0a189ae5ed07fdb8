"""Robots are data: the generic URDF loader, the UR3e read through it, the general solver against the
UR3e's closed form, and the scene's robot keys (errors name the key and the file)."""

import math

import numpy as np
import pytest

from kinematics.cell.scene import load_scene
from kinematics.cell.scene_checks import SceneError
from kinematics.ik import analytic_ik
from kinematics.ik.batched_ik import REACH_BOUND, BatchedIK, SolverSettings
from kinematics.model import transforms as tf
from kinematics.model import ur3e
from kinematics.model.urdf_loader import load_urdf, parse_urdf
from kinematics.model.urdf_robot import UrdfError
from helpers import oracle_targets


def test_ur3e_urdf_file_is_the_generated_one():
    assert ur3e.URDF_PATH.read_text() == ur3e.urdf_text()


def test_ur3e_loaded_through_the_loader_is_the_joint_table():
    m = ur3e.model()
    assert m.base_link == "base_link" and m.tool_link == "tool0" and m.dof == 6
    assert len(m.joints) == len(ur3e.JOINTS)
    for a, b in zip(m.joints, ur3e.JOINTS):
        assert (a.name, a.parent, a.child, a.revolute) == (b.name, b.parent, b.child, b.revolute)
        assert np.array_equal(a.origin, b.origin)  # repr-written numbers parse back bit for bit
        assert a.limit == b.limit
    assert m.joint_names == ur3e.JOINT_NAMES
    assert np.array_equal(m.lower, ur3e.JOINT_LOWER) and np.array_equal(m.upper, ur3e.JOINT_UPPER)
    assert m.visuals == ur3e.LINK_GEOMETRY
    assert np.array_equal(m.velocity, ur3e.JOINT_VELOCITY)  # the URDF's <limit velocity>, read by the timing
    assert m.acceleration is None  # not in this URDF
    assert m.shoulder.tolist() == [0.0, 0.0, ur3e.D1]
    assert m.reach_bound <= REACH_BOUND  # the generic bound is no looser than the DH one
    assert frozenset(("wrist_3_link", "flange")) in m.adjacent


def test_model_forward_kinematics_matches_dh():
    q = np.random.default_rng(3).uniform(-2 * math.pi, 2 * math.pi, size=(200, 6))
    m = ur3e.model()
    fk = m.forward_kinematics(q)
    dh = ur3e.dh_forward_kinematics(q)
    assert np.abs(fk - dh).max() < 1e-12
    frames = m.link_frames(q[0])
    assert np.abs(frames["tool0"] - dh[0]).max() < 1e-12


def test_shipped_cell_robots_are_the_loaded_ur3e():
    scene = load_scene()
    for robot in scene.robots.values():
        assert robot.model is ur3e.model()
        assert analytic_ik.applies(robot.model)


def _ur3e_with_tcp(offset: float = 0.0, elbow_limit: float | None = None) -> str:
    """The UR3e URDF with a fixed ``tcp`` link below tool0 (and optionally another elbow limit)."""
    text = ur3e.urdf_text().replace("</robot>", f"""  <link name="tcp"/>
  <joint name="tool0-tcp" type="fixed"><parent link="tool0"/><child link="tcp"/>
    <origin xyz="0 0 {offset!r}" rpy="0 0 0"/></joint>
</robot>""")
    if elbow_limit is not None:
        text = text.replace(f'lower="{-math.pi!r}" upper="{math.pi!r}"',
                            f'lower="{-elbow_limit!r}" upper="{elbow_limit!r}"')
    return text


def test_accelerator_applies_by_chain_not_by_name():
    assert analytic_ik.applies(parse_urdf(ur3e.urdf_text(), "base_link", "tool0"))
    assert not analytic_ik.applies(parse_urdf(_ur3e_with_tcp(), "base_link", "tcp"))
    limited = parse_urdf(_ur3e_with_tcp(elbow_limit=2.0), "base_link", "tool0")
    assert limited.upper[2] == 2.0
    assert not analytic_ik.applies(limited)


def test_general_solver_agrees_with_the_closed_form():
    """The UR3e chain through the general path (a zero ``tcp`` offset, so the accelerator does not
    apply): no false negatives against the closed form (without the UR-only elbow band), and every
    positive reaches its target within tolerance inside the limits."""
    model = parse_urdf(_ur3e_with_tcp(), "base_link", "tcp")
    settings = SolverSettings()
    targets = oracle_targets(400, seed=21)
    truth, _ = analytic_ik.feasible(targets, min_abs_elbow=0.0)
    result = BatchedIK(settings, model).solve(targets)
    assert 0.2 < truth.mean() < 0.9
    assert not (truth & ~result.feasible).any(), f"{(truth & ~result.feasible).sum()} false negatives"
    ok = np.flatnonzero(result.feasible)
    pos, rot = tf.pose_errors(ur3e.dh_forward_kinematics(result.q[ok]), targets[ok])
    assert (pos < settings.pos_tol).all() and (rot < settings.rot_tol).all()
    assert model.within_limits(result.q[ok]).all()


def test_general_solver_keeps_binding_limits():
    """With the elbow limited to +-2 rad every reported solution stays inside it, and a target that
    only an elbow beyond 2 rad reaches is infeasible."""
    model = parse_urdf(_ur3e_with_tcp(elbow_limit=2.0), "base_link", "tcp")
    rng = np.random.default_rng(5)
    q = rng.uniform(-math.pi, math.pi, size=(64, 6))
    q[:, 2] = rng.uniform(2.3, 2.9, size=64) * rng.choice([-1, 1], size=64)
    targets = ur3e.dh_forward_kinematics(q)
    branches = analytic_ik.inverse_kinematics_batch(targets)  # [N, 8, 6]
    reachable = (np.abs(np.nan_to_num(branches[..., 2], nan=9.0)) <= 2.0).any(axis=1)
    result = BatchedIK(SolverSettings(), model).solve(targets)
    assert np.all(np.abs(result.q[result.feasible, 2]) <= 2.0 + 1e-9)
    assert not (result.feasible & ~reachable).any()


@pytest.mark.parametrize("mutate, message", [
    (lambda t: t.replace("<robot", "<robt", 1).replace("</robot>", "</robt>"), "expected <robot>"),
    (lambda t: t[: len(t) // 2], "not valid XML"),
    (lambda t: t.replace('<limit lower="-3.141592653589793" upper="3.141592653589793"', "<limit", 1),
     "needs <limit lower"),
    (lambda t: t.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', 1), "axis must not be zero"),
    (lambda t: t.replace('<cylinder radius="0.064"', '<cylinder radius="nan"', 1), "finite numbers"),
    (lambda t: t.replace("</robot>", '<link name="m"><visual><geometry><mesh filename="no/such.stl"/>'
                         "</geometry></visual></link></robot>"), "not found"),
])
def test_loader_errors_name_file_and_element(tmp_path, mutate, message):
    path = tmp_path / "arm.urdf"
    path.write_text(mutate(ur3e.urdf_text()))
    with pytest.raises(UrdfError, match=message) as err:
        load_urdf(path, "base_link", "tool0")
    assert str(path) in str(err.value)


def test_loader_errors_for_links(tmp_path):
    path = tmp_path / "arm.urdf"
    path.write_text(ur3e.urdf_text())
    with pytest.raises(UrdfError, match="tool link 'tcp' is not a link"):
        load_urdf(path, "base_link", "tcp")
    with pytest.raises(UrdfError, match="does not hang below"):
        load_urdf(path, "tool0", "base_link")
    with pytest.raises(UrdfError, match="cannot read"):
        load_urdf(tmp_path / "missing.urdf", "base_link", "tool0")


def _scene_with(tmp_path, robot_lines: str) -> str:
    text = (ur3e.URDF_PATH.parent / "bearing_cell.toml").read_text()
    start = text.index("[robots.r1]")
    end = text.index("[robots.r2]")
    path = tmp_path / "cell.toml"
    path.write_text(text[:start] + "[robots.r1]\n" + robot_lines + 'xyz = [-0.35, 0.0, 0.0]\ngripper = "small"\n\n'
                    + text[end:])
    return str(path)


def test_scene_robot_keys(tmp_path):
    (tmp_path / "arm.urdf").write_text(_ur3e_with_tcp(0.05))
    scene = load_scene(_scene_with(tmp_path, 'urdf = "arm.urdf"\nbase_link = "base_link"\ntool_link = "tcp"\n'))
    model = scene.robots["r1"].model
    assert model.tool_link == "tcp" and not analytic_ik.applies(model)
    assert scene.robots["r2"].model is ur3e.model()
    # none of the three keys: the UR3e
    assert load_scene(_scene_with(tmp_path, "")).robots["r1"].model is ur3e.model()
    allowed = load_scene(_scene_with(
        tmp_path, 'allowed_collisions = [["forearm_link", "gripper"]]\n')).robots["r1"].allowed_collisions
    assert allowed == (("forearm_link", "gripper"),)


@pytest.mark.parametrize("lines, message", [
    ('urdf = "builtin:ur3e"\nbase_link = "base_link"\ntool_lnk = "tool0"\n', "unknown key robots.r1.tool_lnk"),
    ('urdf = "builtin:ur3e"\nbase_link = "base_link"\n', "robots.r1 lacks the key 'tool_link'"),
    ('urdf = "builtin:ur4"\nbase_link = "base_link"\ntool_link = "tool0"\n', "no built-in robot 'ur4'"),
    ('urdf = "none.urdf"\nbase_link = "base_link"\ntool_link = "tool0"\n', "robots.r1.urdf: .*cannot read"),
    ('urdf = "builtin:ur3e"\nbase_link = "base_link"\ntool_link = "flange2"\n', "robots.r1.urdf: .*not a link"),
    ('urdf = 3\nbase_link = "base_link"\ntool_link = "tool0"\n', "robots.r1.urdf must be a string"),
    ('urdf = "builtin:ur3e"\nbase_link = "wrist_1_link"\ntool_link = "tool0"\n', "2 moving joints"),
    ('allowed_collisions = [["forearm", "gripper"]]\n', "allowed_collisions\\[0\\] names 'forearm'"),
    ('allowed_collisions = [["forearm_link"]]\n', "pair of two names"),
])
def test_scene_robot_key_errors(tmp_path, lines, message):
    with pytest.raises(SceneError, match=message):
        load_scene(_scene_with(tmp_path, lines))


def test_allowed_collisions_reach_the_collision_model(tmp_path):
    """A pair the scene allows is not checked; without it the same pair is."""
    from kinematics.motion.collision import CollisionModel, pair_checked

    plain = CollisionModel(load_scene(_scene_with(tmp_path, "")))
    scene = load_scene(_scene_with(tmp_path, 'allowed_collisions = [["upper_arm_link", "wrist_2_link"]]\n'))
    allowing = CollisionModel(scene)
    pair = ("r1:upper_arm_link", "r1:wrist_2_link")
    assert pair_checked(*pair, {}, plain.checker(("r1",)).allowed)
    assert not pair_checked(*pair, {}, allowing.checker(("r1",)).allowed)
    assert pair_checked("r2:upper_arm_link", "r2:wrist_2_link", {}, allowing.checker(("r1",)).allowed)

"""UR3e model: the generated URDF (pytorch-kinematics) against an independent DH implementation."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import torch

from kinematics.model import transforms as tf
from kinematics.model import ur3e


def reference_dh_fk(q):
    """Textbook standard-DH product, written out separately from kinematics.model.ur3e on purpose."""
    d = [0.15185, 0.0, 0.0, 0.13105, 0.08535, 0.0921]
    a = [0.0, -0.24355, -0.2132, 0.0, 0.0, 0.0]
    alpha = [math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0]
    t = np.diag([-1.0, -1.0, 1.0, 1.0])  # base_link = DH base turned by Rz(pi)
    for i in range(6):
        ct, st, ca, sa = math.cos(q[i]), math.sin(q[i]), math.cos(alpha[i]), math.sin(alpha[i])
        t = t @ np.array([[ct, -st * ca, st * sa, a[i] * ct], [st, ct * ca, -ct * sa, a[i] * st],
                          [0.0, sa, ca, d[i]], [0.0, 0.0, 0.0, 1.0]])
    return t


@pytest.fixture(scope="module")
def chain64():
    return ur3e.serial_chain(torch.float64)


def test_urdf_fk_matches_dh_at_100_random_configurations(chain64):
    rng = np.random.default_rng(0)
    q = rng.uniform(ur3e.JOINT_LOWER, ur3e.JOINT_UPPER, size=(100, 6))
    fk = chain64.forward_kinematics(torch.tensor(q)).get_matrix().numpy()
    ref = np.stack([reference_dh_fk(qi) for qi in q])
    assert np.linalg.norm(fk[:, :3, 3] - ref[:, :3, 3], axis=1).max() < 1e-6
    chordal = np.linalg.norm(fk[:, :3, :3] - ref[:, :3, :3], axis=(1, 2))
    assert chordal.max() < 1e-6
    # the module's own vectorised DH agrees with the reference too (it is what the verdicts use)
    np.testing.assert_allclose(ur3e.dh_forward_kinematics(q), ref, atol=1e-12)


def test_tool0_at_zero_configuration(chain64):
    fk = chain64.forward_kinematics(torch.zeros(1, 6, dtype=torch.float64)).get_matrix().numpy()[0]
    np.testing.assert_allclose(fk[:3, 3], [0.45675, 0.22315, 0.0665], atol=1e-7)


def test_float32_chain_is_accurate_enough_for_1mm_decisions():
    chain = ur3e.serial_chain()
    assert chain.dtype == torch.float32
    q = np.random.default_rng(1).uniform(-3, 3, size=(50, 6))
    fk = chain.forward_kinematics(torch.tensor(q, dtype=torch.float32)).get_matrix().double().numpy()
    pos, rot = tf.pose_errors(fk, ur3e.dh_forward_kinematics(q))
    assert pos.max() < 1e-5 and rot.max() < 1e-4


def test_urdf_names_frames_limits_and_geometry():
    root = ET.fromstring(ur3e.urdf_text())
    links = [link.get("name") for link in root.findall("link")]
    assert links == ["base_link", "base_link_inertia", "shoulder_link", "upper_arm_link", "forearm_link",
                     "wrist_1_link", "wrist_2_link", "wrist_3_link", "flange", "tool0"]
    joints = {j.get("name"): j for j in root.findall("joint")}
    revolute = [n for n, j in joints.items() if j.get("type") == "revolute"]
    assert tuple(revolute) == ur3e.JOINT_NAMES
    inertia = joints["base_link-base_link_inertia"].find("origin").get("rpy").split()
    assert float(inertia[2]) == pytest.approx(math.pi)
    limits = {n: float(joints[n].find("limit").get("upper")) for n in revolute}
    assert limits["elbow_joint"] == pytest.approx(math.pi)
    assert all(limits[n] == pytest.approx(2 * math.pi) for n in revolute if n != "elbow_joint")
    shapes = {g.tag for g in root.iter() if g.tag in ("cylinder", "box", "capsule", "mesh", "sphere")}
    assert shapes <= {"cylinder", "box"} and shapes


def test_link_geometry_is_exposed_as_data():
    for link, prims in ur3e.LINK_GEOMETRY.items():
        assert link in ur3e.LINK_NAMES
        for p in prims:
            assert p.shape in ("cylinder", "box")
            assert len(p.size) == (2 if p.shape == "cylinder" else 3) and min(p.size) > 0
            assert p.origin.shape == (4, 4)
    assert {"upper_arm_link", "forearm_link", "wrist_3_link"} <= set(ur3e.LINK_GEOMETRY)


def test_rotation_angle_is_accurate_for_tiny_angles():
    small = 1e-7
    r = tf.rot_z(small)
    assert tf.rotation_angle(np.eye(3), r) == pytest.approx(small, rel=1e-6)
    assert tf.rotation_angle(np.eye(3), tf.rot_x(2.0)) == pytest.approx(2.0)

"""UR3e arm model: official DH parameters, a URDF generated from them, primitive link geometry.

Frames and names follow ROS ``ur_description``: ``base_link`` -> ``base_link_inertia`` (``Rz(pi)``)
-> shoulder_link -> upper_arm_link -> forearm_link -> wrist_1_link -> wrist_2_link -> wrist_3_link
-> ``flange`` -> ``tool0``. In that model ``base_link`` is the DH base frame turned by ``Rz(pi)`` and
``tool0`` coincides with the DH frame 6, so ``T_base_link_tool0(q) = Rz(pi) A1(q1) ... A6(q6)``
(see :func:`dh_forward_kinematics`, the independent reference the tests check the URDF against).

Geometry is primitives only (cylinders and boxes: pytorch-kinematics rejects capsules, and the
Meshcat playback draws from the same data, :data:`LINK_GEOMETRY`).
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

import numpy as np

from kinematics.model import transforms as tf
from kinematics.model.urdf_loader import load_urdf
from kinematics.model.urdf_robot import Joint, Primitive, RobotModel

# --- official UR3e DH parameters (standard DH: A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)) --------
D1, A2, A3, D4, D5, D6 = 0.15185, -0.24355, -0.2132, 0.13105, 0.08535, 0.0921
DH_D = np.array([D1, 0.0, 0.0, D4, D5, D6])
DH_A = np.array([0.0, A2, A3, 0.0, 0.0, 0.0])
DH_ALPHA = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0])

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
# ur_description limits: +-2 pi everywhere except the elbow (+-pi, the arm would hit itself)
JOINT_LOWER = np.array([-2 * math.pi, -2 * math.pi, -math.pi, -2 * math.pi, -2 * math.pi, -2 * math.pi])
JOINT_UPPER = -JOINT_LOWER
# 180 deg/s base, shoulder, elbow; 360 deg/s wrists (data sheet, ur_description): the URDF's
# <limit velocity>, which the time parameterization reads (kinematics/motion/timing.py)
JOINT_VELOCITY = np.array([math.pi, math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi])
BASE_LINK, TOOL_LINK = "base_link", "tool0"
# the DH base frame expressed in base_link (ur_description's base_link_inertia)
BASE_LINK_TO_DH = tf.make_transform(tf.rot_z(math.pi))


def dh_transform(q: np.ndarray, i: int) -> np.ndarray:
    """``[..., 4, 4]`` DH transform of joint ``i`` (0-based) at angles ``q[...]``."""
    q = np.asarray(q, dtype=np.float64)
    ct, st = np.cos(q), np.sin(q)
    ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
    out = np.zeros(q.shape + (4, 4))
    out[..., 0, 0], out[..., 0, 1], out[..., 0, 2], out[..., 0, 3] = ct, -st * ca, st * sa, DH_A[i] * ct
    out[..., 1, 0], out[..., 1, 1], out[..., 1, 2], out[..., 1, 3] = st, ct * ca, -ct * sa, DH_A[i] * st
    out[..., 2, 1], out[..., 2, 2], out[..., 2, 3] = sa, ca, DH_D[i]
    out[..., 3, 3] = 1.0
    return out


def dh_forward_kinematics(q: np.ndarray) -> np.ndarray:
    """``tool0`` in ``base_link`` from the DH chain: ``q[..., 6]`` -> ``[..., 4, 4]`` (float64)."""
    q = np.asarray(q, dtype=np.float64)
    out = np.broadcast_to(BASE_LINK_TO_DH, q.shape[:-1] + (4, 4))
    for i in range(6):
        out = out @ dh_transform(q[..., i], i)
    return out


def within_limits(q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """``bool[...]``: ``q[..., 6]`` inside the joint limits."""
    return np.all((q >= JOINT_LOWER - tol) & (q <= JOINT_UPPER + tol), axis=-1)


# --- primitive geometry (the generic loader's types: kinematics.model.urdf_robot) -----------------------
_ALONG_Y = (math.pi / 2, 0.0, 0.0)  # rpy turning a cylinder's z axis onto the link's -y axis
_ALONG_X = (0.0, math.pi / 2, 0.0)  # ... onto the link's x axis
_UPPER_ARM_OFFSET = 0.12  # lateral offset of the upper-arm tube along the shoulder-lift axis
_FOREARM_OFFSET = 0.02  # ... and of the forearm tube along the elbow axis

LINK_GEOMETRY: dict[str, tuple[Primitive, ...]] = {
    "base_link_inertia": (Primitive("cylinder", (0.064, 0.09), (0.0, 0.0, 0.045)),),
    "shoulder_link": (
        Primitive("cylinder", (0.045, 0.12), (0.0, 0.0, -0.02)),
        Primitive("cylinder", (0.045, 0.12), (0.0, -0.03, 0.0), _ALONG_Y),
    ),
    "upper_arm_link": (
        Primitive("cylinder", (0.045, 0.11), (0.0, 0.0, _UPPER_ARM_OFFSET)),
        Primitive("cylinder", (0.035, -A2), (A2 / 2, 0.0, _UPPER_ARM_OFFSET), _ALONG_X),
        Primitive("cylinder", (0.038, 0.14), (A2, 0.0, 0.09)),
    ),
    "forearm_link": (
        Primitive("cylinder", (0.03, -A3), (A3 / 2, 0.0, _FOREARM_OFFSET), _ALONG_X),
        Primitive("cylinder", (0.032, D4 - _FOREARM_OFFSET + 0.03), (A3, 0.0, (D4 + _FOREARM_OFFSET) / 2 - 0.015)),
    ),
    "wrist_1_link": (Primitive("cylinder", (0.032, D5), (0.0, -D5 / 2, 0.0), _ALONG_Y),),
    "wrist_2_link": (Primitive("cylinder", (0.032, D6), (0.0, D6 / 2, 0.0), (-math.pi / 2, 0.0, 0.0)),),
    "wrist_3_link": (Primitive("cylinder", (0.032, 0.02), (0.0, 0.0, -0.01)),),
}


# --- the kinematic tree (one chain) and its URDF ----------------------------------------------------
_LIMITS = list(zip(JOINT_LOWER, JOINT_UPPER))
# The ur_description joint origins, derived from the DH parameters, in chain order base_link -> tool0.
# The URDF (for pytorch-kinematics) is written from this table; the playback walks it directly.
JOINTS: tuple[Joint, ...] = (
    Joint("base_link-base_link_inertia", "base_link", "base_link_inertia", (0, 0, 0), (0, 0, math.pi), None),
    Joint(JOINT_NAMES[0], "base_link_inertia", "shoulder_link", (0, 0, D1), (0, 0, 0), _LIMITS[0]),
    Joint(JOINT_NAMES[1], "shoulder_link", "upper_arm_link", (0, 0, 0), (math.pi / 2, 0, 0), _LIMITS[1]),
    Joint(JOINT_NAMES[2], "upper_arm_link", "forearm_link", (A2, 0, 0), (0, 0, 0), _LIMITS[2]),
    Joint(JOINT_NAMES[3], "forearm_link", "wrist_1_link", (A3, 0, D4), (0, 0, 0), _LIMITS[3]),
    Joint(JOINT_NAMES[4], "wrist_1_link", "wrist_2_link", (0, -D5, 0), (math.pi / 2, 0, 0), _LIMITS[4]),
    Joint(JOINT_NAMES[5], "wrist_2_link", "wrist_3_link", (0, D6, 0), (math.pi / 2, math.pi, math.pi), _LIMITS[5]),
    Joint("wrist_3-flange", "wrist_3_link", "flange", (0, 0, 0), (0, -math.pi / 2, -math.pi / 2), None),
    Joint("flange-tool0", "flange", "tool0", (0, 0, 0), (math.pi / 2, 0, math.pi / 2), None),
)
LINK_NAMES = (BASE_LINK,) + tuple(j.child for j in JOINTS)


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _visual_xml(p: Primitive) -> str:
    if p.shape == "cylinder":
        geom = f'<cylinder radius="{float(p.size[0])!r}" length="{float(p.size[1])!r}"/>'
    elif p.shape == "box":
        geom = f'<box size="{_fmt(p.size)}"/>'
    else:
        raise ValueError(f"unsupported primitive {p.shape!r} (pytorch-kinematics reads cylinders and boxes)")
    return f'    <visual><origin xyz="{_fmt(p.xyz)}" rpy="{_fmt(p.rpy)}"/><geometry>{geom}</geometry></visual>'


@lru_cache(maxsize=None)
def urdf_text(robot_name: str = "ur3e") -> str:
    """The UR3e URDF (ROS names and frames, primitive visuals), generated from the DH parameters."""
    lines = ['<?xml version="1.0"?>', f'<robot name="{robot_name}">']
    for link in LINK_NAMES:
        visuals = [_visual_xml(p) for p in LINK_GEOMETRY.get(link, ())]
        lines += [f'  <link name="{link}">', *visuals, "  </link>"]
    for j in JOINTS:
        kind = "fixed" if j.limit is None else "revolute"
        lines.append(f'  <joint name="{j.name}" type="{kind}">')
        lines.append(f'    <parent link="{j.parent}"/><child link="{j.child}"/>')
        lines.append(f'    <origin xyz="{_fmt(j.xyz)}" rpy="{_fmt(j.rpy)}"/>')
        if j.limit is not None:
            lines.append('    <axis xyz="0 0 1"/>')
            v = float(JOINT_VELOCITY[JOINT_NAMES.index(j.name)])
            lines.append(f'    <limit lower="{float(j.limit[0])!r}" upper="{float(j.limit[1])!r}" effort="56.0" velocity="{v!r}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


URDF_PATH = Path(__file__).resolve().parents[1] / "data" / "ur3e.urdf"  # urdf_text(), written once


@lru_cache(maxsize=None)
def model() -> RobotModel:
    """The UR3e as every robot is read: ``kinematics/data/ur3e.urdf`` through the generic loader
    (``tests/test_robot_model.py`` checks the file is :func:`urdf_text` byte for byte and that the
    loaded chain is :data:`JOINTS`). Its closed-form IK (:mod:`kinematics.ik.analytic_ik`) applies."""
    return load_urdf(URDF_PATH, BASE_LINK, TOOL_LINK, analytic="ur3e")


def serial_chain(dtype=None):
    """pytorch-kinematics ``SerialChain`` base_link -> tool0 (float32 unless ``dtype`` is given)."""
    return model().serial_chain(dtype)

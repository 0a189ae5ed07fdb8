"""The UR3e kinematic tree as the playback draws it: joint origins read from the generated URDF.

:mod:`kinematics.ur3e` publishes the URDF text (``urdf_text()``), the link names and the primitive
link geometry, but keeps its joint table private; this adapter parses the public URDF so the
playback's link frames come from the very model the IK uses (checked against the DH forward
kinematics in ``tests/test_playback_motion.py``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from kinematics import transforms as tf
from kinematics import ur3e


@dataclass(frozen=True, eq=False)
class ChainJoint:
    """One URDF joint: ``origin[4, 4]`` parent -> joint frame; revolute joints turn about local z."""

    name: str
    parent: str
    child: str
    origin: np.ndarray
    revolute: bool


def _floats(text: str | None, n: int = 3) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split()) if text else (0.0,) * n


@lru_cache(maxsize=1)
def arm_chain() -> tuple[ChainJoint, ...]:
    """The joints from ``base_link`` to ``tool0`` in chain order (the URDF is a single chain)."""
    root = ET.fromstring(ur3e.urdf_text())
    joints = []
    for j in root.findall("joint"):
        origin = j.find("origin")
        axis = j.find("axis")
        if axis is not None and _floats(axis.get("xyz")) != (0.0, 0.0, 1.0):
            raise ValueError(f"joint {j.get('name')}: the playback expects revolute joints about z")
        joints.append(ChainJoint(
            j.get("name"), j.find("parent").get("link"), j.find("child").get("link"),
            tf.pose(_floats(origin.get("xyz")), _floats(origin.get("rpy"))), j.get("type") == "revolute",
        ))
    by_parent = {j.parent: j for j in joints}
    ordered, link = [], ur3e.BASE_LINK
    while link in by_parent:
        ordered.append(by_parent[link])
        link = by_parent[link].child
    if link != ur3e.TOOL_LINK or len(ordered) != len(joints):
        raise ValueError("the UR3e URDF is not one chain from base_link to tool0")
    return tuple(ordered)


def revolute_joints() -> tuple[ChainJoint, ...]:
    return tuple(j for j in arm_chain() if j.revolute)


def link_frames(q: np.ndarray) -> dict[str, np.ndarray]:
    """``q[6]`` -> ``{link: [4, 4] pose in base_link}`` for every link of the chain."""
    q = np.asarray(q, dtype=np.float64)
    frames = {ur3e.BASE_LINK: np.eye(4)}
    current, k = np.eye(4), 0
    for joint in arm_chain():
        current = current @ joint.origin
        if joint.revolute:
            current = current @ tf.make_transform(tf.rot_z(q[k]))
            k += 1
        frames[joint.child] = current
    return frames


def tool0_in_base(q: np.ndarray) -> np.ndarray:
    return link_frames(q)[ur3e.TOOL_LINK]

"""The UR3e kinematic chain as the playback draws it: link frames from :data:`kinematics.model.ur3e.JOINTS`.

The playback walks the same joint table the URDF for the IK is written from, so its link frames
come from the very model the IK uses (checked against the DH forward kinematics in
``tests/test_playback_motion.py``).
"""

from __future__ import annotations

import numpy as np

from kinematics.model import transforms as tf
from kinematics.model import ur3e


def arm_chain() -> tuple[ur3e.Joint, ...]:
    """The joints from ``base_link`` to ``tool0`` in chain order."""
    return ur3e.JOINTS


def revolute_joints() -> tuple[ur3e.Joint, ...]:
    return tuple(j for j in ur3e.JOINTS if j.revolute)


def link_frames(q: np.ndarray) -> dict[str, np.ndarray]:
    """``q[6]`` -> ``{link: [4, 4] pose in base_link}`` for every link of the chain."""
    q = np.asarray(q, dtype=np.float64)
    frames = {ur3e.BASE_LINK: np.eye(4)}
    current, k = np.eye(4), 0
    for joint in ur3e.JOINTS:
        current = current @ joint.origin
        if joint.revolute:
            current = current @ tf.make_transform(tf.rot_z(q[k]))
            k += 1
        frames[joint.child] = current
    return frames


def tool0_in_base(q: np.ndarray) -> np.ndarray:
    return link_frames(q)[ur3e.TOOL_LINK]

"""The UR3e kinematic chain as the playback draws it: link frames from :data:`kinematics.model.ur3e.JOINTS`.

The playback walks the same joint table the URDF for the IK is written from, so its link frames
come from the very model the IK uses (checked against the DH forward kinematics in
``tests/test_playback_motion.py``).
"""

from __future__ import annotations

import numpy as np

from kinematics.model import ur3e


def arm_chain() -> tuple[ur3e.Joint, ...]:
    """The joints from ``base_link`` to ``tool0`` in chain order."""
    return ur3e.JOINTS


def revolute_joints() -> tuple[ur3e.Joint, ...]:
    return tuple(j for j in ur3e.JOINTS if j.revolute)


def link_frames(q: np.ndarray) -> dict[str, np.ndarray]:
    """``q[6]`` -> ``{link: [4, 4] pose in base_link}`` for every link of the chain: the robot model's
    own (:meth:`kinematics.model.urdf_robot.RobotModel.link_frames`, the UR3e read from its URDF)."""
    return ur3e.model().link_frames(q)


def tool0_in_base(q: np.ndarray) -> np.ndarray:
    return link_frames(q)[ur3e.TOOL_LINK]


def tool0_in_base_batch(q: np.ndarray) -> np.ndarray:
    """``q[T, 6]`` -> ``[T, 4, 4]`` tool0 in base_link: the product of :func:`link_frames`, for all
    configurations at once (a long plan's animation samples hundreds of thousands of them)."""
    q = np.asarray(q, dtype=np.float64).reshape(-1, 6)
    current = np.broadcast_to(np.eye(4), (len(q), 4, 4)).copy()
    k = 0
    for joint in ur3e.JOINTS:
        current = current @ joint.origin
        if joint.revolute:
            c, s = np.cos(q[:, k]), np.sin(q[:, k])
            rot = np.zeros((len(q), 4, 4))
            rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s, s, c
            rot[:, 2, 2] = rot[:, 3, 3] = 1.0
            current = current @ rot
            k += 1
    return current

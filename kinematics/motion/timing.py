"""Time parameterization of joint-space polylines with ruckig, within the UR3e joint limits.

Every segment is timed rest to rest with phase synchronisation: all joints follow one normalised
profile, so the arm stays on the straight joint-space segment the collision checker checked.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.model import ur3e

# UR3e: the velocity limits of its URDF (kinematics/data/ur3e.urdf: 180 deg/s base, shoulder, elbow;
# 360 deg/s wrists). The arm has no acceleration limit of its own (only torques), and its URDF gives
# none; 5 rad/s^2 is the conservative value ur_moveit_config gives MoveIt for time parameterization.
MAX_VELOCITY = ur3e.model().velocity
MAX_ACCELERATION = np.full(6, 5.0)


def segment_durations(path: np.ndarray) -> np.ndarray:
    """Rest-to-rest ruckig duration of each segment of ``path[K, 6 R]`` within the UR3e limits."""
    from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

    dof = path.shape[1]
    otg, inp, traj = Ruckig(dof), InputParameter(dof), Trajectory(dof)
    inp.max_velocity = np.tile(MAX_VELOCITY, dof // 6).tolist()
    inp.max_acceleration = np.tile(MAX_ACCELERATION, dof // 6).tolist()
    inp.max_jerk = [math.inf] * dof  # velocity- and acceleration-limited profiles
    inp.synchronization = Synchronization.Phase  # straight line in joint space
    zeros = [0.0] * dof
    out = []
    for a, b in zip(path[:-1], path[1:]):
        if np.allclose(a, b, atol=1e-12):
            out.append(0.0)
            continue
        inp.current_position, inp.target_position = a.tolist(), b.tolist()
        inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = zeros
        result = otg.calculate(inp, traj)
        if result not in (Result.Working, Result.Finished):
            raise ValueError(f"ruckig could not time a segment: {result}")
        out.append(traj.duration)
    return np.array(out)


def sample_segment(a: np.ndarray, b: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Configurations at ``fractions`` of the ruckig time of the straight segment ``a`` -> ``b``."""
    from ruckig import InputParameter, Ruckig, Synchronization, Trajectory

    dof = len(a)
    if np.allclose(a, b, atol=1e-12):
        return np.repeat(a[None], len(fractions), axis=0)
    otg, inp, traj = Ruckig(dof), InputParameter(dof), Trajectory(dof)
    inp.max_velocity = np.tile(MAX_VELOCITY, dof // 6).tolist()
    inp.max_acceleration = np.tile(MAX_ACCELERATION, dof // 6).tolist()
    inp.max_jerk = [math.inf] * dof
    inp.synchronization = Synchronization.Phase
    inp.current_position, inp.target_position = a.tolist(), b.tolist()
    otg.calculate(inp, traj)
    return np.array([traj.at_time(f * traj.duration)[0] for f in fractions])

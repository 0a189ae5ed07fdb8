"""Grasp options of a global action's tool0 target: closed-form IK branches and approach poses.

The motion planner (:mod:`kinematics.motion.step_motion`) and the AR levels (:mod:`kinematics.motion.ar_levels`) walk
the same options: per IK branch of the grasp pose (nearest the current configuration first), per
approach pose (tool0 backed off along its z axis, else lifted) the approach configuration on the
same branch family. The closed-form IK of a pose is cached: a plan visits the same spots, cameras and
the handover pose again and again, and every grasp branch asks for the IK of the same approach poses.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.ik import analytic_ik

from kinematics.model import ur3e
from kinematics.model import transforms as tf

APPROACH_M = (0.08, 0.048, 0.028)  # tool0 backs off this far along its z axis (the first that IK reaches)
ELBOW_MIN = 0.1  # |q3| below this is the stretched-elbow singularity (the feasibility rule of kinematics.ik.batched_ik)
_IK_CACHE: dict[bytes, np.ndarray] = {}
_IK_CACHE_SIZE = 20_000


def _feasible_branches(pose: np.ndarray) -> np.ndarray:
    """``[M, 6]`` the IK branches of ``pose`` that exist and keep the elbow off its singularity (cached;
    a pure function of the pose, so the cache changes no result)."""
    key = pose.tobytes()
    q = _IK_CACHE.get(key)
    if q is None:
        q = analytic_ik.inverse_kinematics(pose)
        q = q[~np.isnan(q).any(axis=1)]
        q = q[np.abs(q[:, 2]) >= ELBOW_MIN]
        if len(_IK_CACHE) >= _IK_CACHE_SIZE:
            _IK_CACHE.clear()
        _IK_CACHE[key] = q
    return q


ARM_DOWN = math.pi / 2  # shoulder lift (mod 2 pi) with the upper arm pointing straight down, into the mount


def unwrap_near(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``q`` with every joint but the elbow shifted by whole turns to lie within pi of ``ref`` (same
    forward kinematics, shortest motion), kept inside the +-2 pi limits. The shoulder lift instead
    takes the nearest turn whose way from ``ref`` does not swing the upper arm through straight down
    (``ARM_DOWN``): that way lies the table the arm stands on, so a value reached only through it
    (e.g. -5.94 from -2.89 instead of 0.34 over the top) leaves no collision-free transit."""
    out = q + 2 * math.pi * np.round((ref - q) / (2 * math.pi))
    out[2] = q[2]
    over = np.abs(out) > ur3e.JOINT_UPPER
    out[over] -= np.sign(out[over]) * 2 * math.pi
    turns = [v for v in (out[1] + 2 * math.pi * k for k in (-1, 0, 1)) if abs(v) <= ur3e.JOINT_UPPER[1]]
    clear = [v for v in turns if not _passes(ref[1], v, ARM_DOWN)]
    if clear and out[1] not in clear:
        out[1] = min(clear, key=lambda v: abs(v - ref[1]))
    return out


def _passes(a: float, b: float, angle: float) -> bool:
    """Whether the closed interval between ``a`` and ``b`` holds ``angle`` + a whole number of turns."""
    lo, hi = min(a, b), max(a, b)
    return math.floor((hi - angle) / (2 * math.pi)) >= math.ceil((lo - angle) / (2 * math.pi))


def ik_branches(target_in_base: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``[M, 6]`` closed-form IK branches of a tool0 pose that pass the feasibility rule, unwrapped
    near ``ref``, nearest first."""
    q = _feasible_branches(np.asarray(target_in_base, dtype=np.float64))
    q = np.array([unwrap_near(b, ref) for b in q]).reshape(-1, 6)
    q = q[ur3e.within_limits(q)]
    return q[np.argsort(np.abs(q - ref).sum(axis=1), kind="stable")]


def approach_poses(target_in_base: np.ndarray) -> list[np.ndarray]:
    """tool0 backed off along its own z axis (the grasp direction), then lifted straight up, then both."""
    out = [target_in_base @ tf.make_transform(translation=(0.0, 0.0, -d)) for d in APPROACH_M]
    for back in (0.0, APPROACH_M[-1]):
        for d in APPROACH_M[:2]:
            lifted = target_in_base @ tf.make_transform(translation=(0.0, 0.0, -back))
            lifted[2, 3] += d
            out.append(lifted)
    return out


def grasp_candidates(target_in_base: np.ndarray, ref: np.ndarray):
    """Yields ``(q_grasp, q_approach)`` options, lazily: per IK branch of the grasp (nearest ``ref``
    first), per reachable approach pose (in :func:`approach_poses` order) its branch nearest the grasp one."""
    poses = approach_poses(target_in_base)
    for q_grasp in ik_branches(target_in_base, ref):
        for pose in poses:
            near = ik_branches(pose, q_grasp)
            if len(near) and np.max(np.abs(near[0] - q_grasp)) < math.pi / 2:  # the same branch family
                yield q_grasp, near[0]

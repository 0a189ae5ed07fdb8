"""Closed-form inverse kinematics of the UR3e (the oracle for the batched IK).

The UR wrist has three parallel-ish axes that make the problem decouple: the wrist-2 centre follows
from the tool pose, which fixes the shoulder pan (2 choices), the wrist-2 angle (2), then the wrist-3
angle, and the remaining planar 2R arm (elbow up / down, 2): up to 8 solutions. Derived from the
standard DH chain of :mod:`kinematics.model.ur3e`; all angles come out in ``(-pi, pi]``.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.model import transforms as tf
from kinematics.model import ur3e

NUM_BRANCHES = 8
_DH_FROM_BASE_LINK = tf.invert(ur3e.BASE_LINK_TO_DH)


def inverse_kinematics(t_base_tool0: np.ndarray, clip_tol: float = 0.0) -> np.ndarray:
    """All IK branches of one pose: ``[4, 4]`` tool0 in base_link -> ``float64[8, 6]``.

    Rows of ``NaN`` are branches that do not exist (target out of reach for that branch).
    ``clip_tol`` lets arguments of ``acos`` exceed ``[-1, 1]`` by that much (clipped), for poses built
    exactly on the reach boundary; the default 0 keeps the test sharp.
    """
    t06 = _DH_FROM_BASE_LINK @ np.asarray(t_base_tool0, dtype=np.float64)
    a2, a3, d4, d6 = ur3e.A2, ur3e.A3, ur3e.D4, ur3e.D6
    out = np.full((NUM_BRANCHES, 6), np.nan)

    def safe_acos(x):
        if abs(x) > 1.0 + clip_tol:
            return None
        return math.acos(min(1.0, max(-1.0, x)))

    p05 = t06 @ np.array([0.0, 0.0, -d6, 1.0])
    r05 = math.hypot(p05[0], p05[1])
    if r05 < 1e-12:
        return out
    phi = safe_acos(d4 / r05)  # the wrist-2 centre must lie outside the d4 cylinder
    if phi is None:
        return out
    t60 = tf.invert(t06)
    row = 0
    for s1 in (1.0, -1.0):
        q1 = math.atan2(p05[1], p05[0]) + s1 * phi + math.pi / 2
        c1, sn1 = math.cos(q1), math.sin(q1)
        acos5 = safe_acos((t06[0, 3] * sn1 - t06[1, 3] * c1 - d4) / d6)
        for s5 in (1.0, -1.0):
            if acos5 is None:
                row += 2
                continue
            q5 = s5 * acos5
            sin5 = math.sin(q5)
            if abs(sin5) < 1e-10:
                q6 = 0.0  # wrist singular: wrist 1 and wrist 3 parallel, any q6 works, q4 absorbs it
            else:
                q6 = math.atan2(
                    (-t60[1, 0] * sn1 + t60[1, 1] * c1) / sin5,
                    (t60[0, 0] * sn1 - t60[0, 1] * c1) / sin5,
                )
            t01 = ur3e.dh_transform(q1, 0)
            t45 = ur3e.dh_transform(q5, 4)
            t56 = ur3e.dh_transform(q6, 5)
            t14 = tf.invert(t01) @ t06 @ tf.invert(t45 @ t56)
            # joints 2-4 are parallel to z1: the wrist-1 centre moves in frame 1's x-y plane
            px, py = t14[0, 3], t14[1, 3]
            r = math.hypot(px, py)
            acos3 = safe_acos((r * r - a2 * a2 - a3 * a3) / (2 * a2 * a3))
            for s3 in (1.0, -1.0):
                if acos3 is None or r < 1e-12:
                    row += 1
                    continue
                q3 = s3 * acos3
                q2 = math.atan2(py, px) - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
                t13 = ur3e.dh_transform(q2, 1) @ ur3e.dh_transform(q3, 2)
                t34 = tf.invert(t13) @ t14
                q4 = math.atan2(t34[1, 0], t34[0, 0])
                out[row] = tf.wrap_angle([q1, q2, q3, q4, q5, q6])
                row += 1
    return out


def inverse_kinematics_batch(t_base_tool0: np.ndarray, clip_tol: float = 0.0) -> np.ndarray:
    """``[N, 4, 4]`` -> ``float64[N, 8, 6]`` (``NaN`` rows for missing branches)."""
    return np.stack([inverse_kinematics(t, clip_tol) for t in np.asarray(t_base_tool0)])


def feasible(
    t_base_tool0: np.ndarray, min_abs_elbow: float = 0.1, fk_tol: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Exact feasibility of ``[N, 4, 4]`` targets under the jaxpne rule.

    A target is feasible iff some IK branch (checked by FK to ``fk_tol``) lies within the joint limits
    and keeps the elbow away from the stretched singularity (``|q3| >= min_abs_elbow``).

    Returns ``(bool[N] feasible, float64[N] best |q3|)``; ``best |q3|`` is the largest elbow angle
    over the existing branches (``NaN`` when none exists), a measure of distance to the boundary.
    """
    sols = inverse_kinematics_batch(t_base_tool0)  # [N, 8, 6]
    exists = ~np.isnan(sols).any(axis=-1)
    fk = ur3e.dh_forward_kinematics(np.nan_to_num(sols))
    pos_err, rot_err = tf.pose_errors(fk, np.asarray(t_base_tool0)[:, None])
    exists &= (pos_err < fk_tol) & (rot_err < fk_tol)
    elbow = np.where(exists, np.abs(np.nan_to_num(sols[..., 2])), -np.inf)
    ok = exists & ur3e.within_limits(np.nan_to_num(sols)) & (elbow >= min_abs_elbow)
    best = elbow.max(axis=1)
    return ok.any(axis=1), np.where(np.isfinite(best), best, np.nan)


def applies(model) -> bool:
    """Whether this closed-form solver (and the DH chain it is derived from) is exact for ``model``
    (a :class:`kinematics.model.urdf_robot.RobotModel`): its chain base_link -> tool0 is the UR3e's,
    joint for joint (origins, axes, limits). Decided from the data, not from names: a URDF with the
    UR3e's chain gets the accelerator, anything else goes through the general solver only."""
    ref = ur3e.model()
    if model is ref:
        return True
    if (model.base_link, model.tool_link, len(model.joints)) != (ref.base_link, ref.tool_link, len(ref.joints)):
        return False
    return all(
        (a.limit is None) == (b.limit is None) and a.prismatic == b.prismatic
        and np.array_equal(a.origin, b.origin) and tuple(a.axis) == tuple(b.axis)
        and (a.limit is None or tuple(a.limit) == tuple(b.limit))
        for a, b in zip(model.joints, ref.joints))

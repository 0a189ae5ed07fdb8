"""Closed-form UR3e IK: FK(IK(T)) == T, every configuration is recovered, the feasibility rule."""

import math

import numpy as np

from kinematics.ik import analytic_ik

from kinematics.model import ur3e
from kinematics.model import transforms as tf


def test_fk_of_every_branch_reproduces_the_target():
    rng = np.random.default_rng(2)
    q = rng.uniform(-math.pi, math.pi, size=(200, 6))
    targets = ur3e.dh_forward_kinematics(q)
    sols = analytic_ik.inverse_kinematics_batch(targets)
    exists = ~np.isnan(sols).any(axis=-1)
    assert exists.sum(axis=1).min() >= 2  # a reachable pose has at least 2 branches
    pos, rot = tf.pose_errors(ur3e.dh_forward_kinematics(np.nan_to_num(sols)), targets[:, None])
    assert pos[exists].max() < 1e-9 and rot[exists].max() < 1e-9


def test_the_generating_configuration_is_among_the_branches():
    rng = np.random.default_rng(3)
    q = rng.uniform(-math.pi, math.pi, size=(200, 6))
    sols = analytic_ik.inverse_kinematics_batch(ur3e.dh_forward_kinematics(q))
    diff = np.abs((sols - q[:, None] + math.pi) % (2 * math.pi) - math.pi).max(axis=-1)
    assert (np.nanmin(diff, axis=1) < 1e-7).all()


def test_out_of_reach_target_has_no_branch():
    target = tf.make_transform(translation=[0.8, 0.0, 0.2])
    assert np.isnan(analytic_ik.inverse_kinematics(target)).all()
    ok, best = analytic_ik.feasible(target[None])
    assert not ok[0] and np.isnan(best[0])


def test_target_inside_the_d4_cylinder_is_unreachable():
    # the wrist-2 centre can never come closer than d4 to the base axis
    target = tf.make_transform(tf.rot_x(math.pi), [0.0, 0.05, 0.3])
    assert not analytic_ik.feasible(target[None])[0][0]


def test_stretched_elbow_is_infeasible_but_bent_elbow_is_feasible():
    q_stretched = np.array([0.3, -1.0, 0.05, -1.0, 1.2, 0.4])
    q_bent = np.array([0.3, -1.0, 0.6, -1.0, 1.2, 0.4])
    ok, best = analytic_ik.feasible(ur3e.dh_forward_kinematics(np.stack([q_stretched, q_bent])))
    assert ok.tolist() == [False, True]
    assert best[0] < 0.1 <= best[1]

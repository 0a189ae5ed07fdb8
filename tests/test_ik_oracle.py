"""Batched IK decisions against the exact analytic IK on random targets around the reach boundary."""

import math

import numpy as np
import pytest

from kinematics.ik import analytic_ik

from kinematics.model import ur3e
from kinematics.model import transforms as tf
from kinematics.ik.batched_ik import BatchedIK, SolverSettings
from helpers import oracle_targets


def check_against_oracle(n: int, seed: int, settings: SolverSettings) -> dict:
    targets = oracle_targets(n, seed)
    truth, _ = analytic_ik.feasible(targets, min_abs_elbow=settings.min_abs_elbow)
    result = BatchedIK(settings).solve(targets)
    false_neg = truth & ~result.feasible
    false_pos = ~truth & result.feasible
    assert 0.2 < truth.mean() < 0.9  # the mix really straddles the boundary
    assert not false_neg.any(), f"{false_neg.sum()} false negatives of {truth.sum()} feasible targets"
    # a false positive must be a target within tolerance of a truly feasible pose: the solver's own q
    # (the |q3| >= 0.1 band is only ~0.6 mm wide in reach, so such targets exist near the band)
    fp = np.flatnonzero(false_pos)
    if fp.size:
        reached = ur3e.dh_forward_kinematics(result.q[fp])
        pos, rot = tf.pose_errors(reached, targets[fp])
        assert (pos < settings.pos_tol).all() and (rot < settings.rot_tol).all()
        assert analytic_ik.feasible(reached, min_abs_elbow=settings.min_abs_elbow)[0].all()
    # ... so none far from the boundary
    assert not false_pos[np.arange(n) % 4 == 3].any()
    return {"targets": n, "feasible": int(truth.sum()), "false_neg": int(false_neg.sum()), "false_pos": int(false_pos.sum())}


def test_no_false_negatives_on_600_targets():
    stats = check_against_oracle(600, seed=11, settings=SolverSettings())
    print(stats)


@pytest.mark.slow
def test_no_false_negatives_on_5000_targets():
    stats = check_against_oracle(5000, seed=12, settings=SolverSettings())
    print(stats)


def test_targets_stretched_in_one_branch_but_feasible_in_another():
    # early stopping on a converged retry in the elbow band must not hide a valid other branch
    rng = np.random.default_rng(13)
    q = rng.uniform(-math.pi, math.pi, size=(800, 6))
    q[:, 2] = rng.uniform(-0.1, 0.1, size=800)
    targets = ur3e.dh_forward_kinematics(q)
    truth, _ = analytic_ik.feasible(targets)
    targets = targets[truth][:300]
    assert len(targets) == 300
    assert BatchedIK(SolverSettings()).solve(targets).feasible.all()

"""The closed loop on the motion level (``jaxpne execute --motion``, :mod:`jaxpne.planning.motion_loop`):
a slip is re-localized and replanned from and the run still succeeds; the same seed, the same run;
the independent re-check finds a colliding trajectory; bad options exit 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jaxpne.cli import main
from jaxpne.planning.motion_loop import ExecutedSegment, MotionLoop
from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig, outcomes
from kinematics.cell.scene import load_scene
from kinematics.motion.ar_levels import HOME_Q
from kinematics.motion.collision import CollisionModel
from kinematics.motion.collision_reference import (first_collision_reference, first_collision_spheres,
                                                   interpolate_path, recheck_path)


@pytest.fixture(scope="module")
def loop():
    """b = 1, failing shutter 0.3, slip 0.3 per transit with a bearing (world seed 1: run 0 slips twice)."""
    task = bearing_task(1, hi_capacity_one=True)
    model = outcomes.shutter_failure(task, 0.3)
    return MotionLoop(1, load_scene(), SearchConfig.for_mode("dual", seed=0, failure=model), model, slip=0.3,
                      world_seed=1, engine="reference")


@pytest.fixture(scope="module")
def slipping_run(loop):
    return loop.run(0)


def test_a_slip_is_relocalized_replanned_and_the_run_succeeds(loop, slipping_run):
    rec = slipping_run
    assert rec.success, rec.reason
    assert rec.slips >= 1 and rec.relocalizations == rec.slips and rec.replans >= rec.slips
    slip = next(e for e in rec.events if e["event"] == "slip")
    # the cameras named the spot the bearing truly landed on, within a millimetre
    assert slip["detected_on"] == slip["landed_on"] and slip["detection_error_mm"] < 1.0
    assert rec.ar_updates >= 3  # the global actions at the landed spot: r1 top, r2 top and side
    assert rec.collisions == [] and rec.recheck_configurations > 1000
    base = loop.baseline()
    assert base.success and base.slips == 0 and base.shutter_failures == 0 and base.replans == 0
    assert rec.actions > base.actions and rec.motion_s > base.motion_s


def test_same_seed_same_run(loop, slipping_run):
    loop._memo.clear()  # plan every step again, not from the memo
    again = loop.run(0).to_dict()
    first = slipping_run.to_dict()
    for d in (again, first):
        d.pop("wall_s")
    assert again == first


def test_recheck_finds_a_colliding_segment():
    model = CollisionModel(load_scene())
    checker = model.checker(["r1"], fixed_q={"r2": HOME_Q})
    a = HOME_Q.copy()
    a[0], a[1] = -2.0, -math.pi / 2 + 0.3
    b = a.copy()
    b[0] = 2.0  # swinging the shoulder pan through r2 standing at home
    path = np.stack([a, b])
    assert first_collision_spheres(checker, path) == [None, None]  # both ends are free
    hit, count = recheck_path(checker, path, 1.0)
    assert hit is not None and set(hit[2]) == {"r1:wrist_1_link", "r2:gripper"}
    q = interpolate_path(path, 1.0)
    assert np.max(np.abs(np.diff(q, axis=0))) <= math.radians(1.0) + 1e-12
    # the plain loop (every pair through coal) and the planner's batched checker agree on the hit
    assert first_collision_reference(checker, hit[1][None]) == [hit[2]]
    assert checker.first_collision(hit[1][None]) == [hit[2]]
    assert first_collision_spheres(checker, q[:60]) == first_collision_reference(checker, q[:60])


def test_a_run_whose_recheck_collides_fails(loop, slipping_run, monkeypatch):
    seen = []

    def colliding(seg: ExecutedSegment):
        seen.append(seg)
        return ((0, seg.path[0], ("r1:forearm_link", "t1")), 1) if len(seen) == 1 else (None, 1)

    monkeypatch.setattr(loop, "_recheck", colliding)
    rec = loop.run(0)
    assert not rec.success and "re-check" in rec.reason
    assert rec.collisions and "r1:forearm_link hits t1" in rec.collisions[0]
    assert {s.phase for s in seen} >= {"transit:r1", "approach", "dwell", "retreat"}
    assert all(s.allowed == () for s in seen if s.phase.startswith("transit"))


@pytest.mark.parametrize("value", ["nan", "1.5", "-0.1", "x", "inf"])
def test_bad_slip_exits_2(value, capsys):
    assert main(["execute", "--bearings", "1", "--slip", value]) == 2
    assert "--slip" in capsys.readouterr().err


@pytest.mark.parametrize("argv, option", [
    (["--motion", "--reading", "paper"], "--reading"),
    (["--motion", "--ar", "grasp"], "--ar"),
    (["--motion", "--no-ar"], "--ar"),
    (["--out", "x.json"], "--out"),
])
def test_options_motion_cannot_run_with_exit_2(argv, option, capsys):
    assert main(["execute", "--bearings", "1", *argv]) == 2
    assert option in capsys.readouterr().err

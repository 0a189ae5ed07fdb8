"""Batched IK feasibility of the bearing cell: verdicts, layout facts, cache, action reduction."""


import numpy as np
import pytest

from jaxpne.bearing import bearing_task, default_placement
from kinematics import analytic_ik, ur3e
from kinematics import transforms as tf
from kinematics.cli import cli_ik
from kinematics.global_actions import global_actions
from kinematics.ik import FeasibilityTable, SolverSettings, cache_dir, solve_feasibility
from kinematics.reduction import action_reduction
from kinematics.report import cli_ik as report_cli_ik
from kinematics.report import format_feasibility_table
from kinematics.scene import load_scene


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("JAXPNE_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def table9(scene):
    return solve_feasibility(scene, global_actions(scene, 9), use_cache=False)


def test_batched_verdicts_match_the_analytic_oracle(scene, table9):
    truth, _ = analytic_ik.feasible(table9.targets)
    assert table9.feasible.tolist() == truth.tolist()
    assert table9.feasible.any() and not table9.feasible.all()


def test_feasible_solutions_are_real_solutions(table9):
    ok = table9.feasible
    fk = ur3e.dh_forward_kinematics(table9.q[ok])
    pos, rot = tf.pose_errors(fk, table9.targets[ok])
    assert pos.max() < 1e-3 and rot.max() < 1e-2
    np.testing.assert_allclose(pos, table9.pos_err[ok], atol=1e-12)
    assert ur3e.within_limits(table9.q[ok]).all() and (np.abs(table9.q[ok, 2]) >= 0.1).all()


def test_layout_reachability(table9):
    v = table9.by_name()
    for k in range(1, 10):
        assert not v[f"r2@t1-s{k}/top"] and not v[f"r2@t1-s{k}/side"] and not v[f"r1@t2-s{k}/top"]
    for face in ("bottom", "side1", "side2"):
        assert v[f"r1@cam1:{face}/top"] and not v[f"r1@cam2:{face}/top"]
        assert v[f"r2@cam2:{face}/top" if face != "bottom" else "r2@cam2:bottom/side"]
        assert not v[f"r2@cam1:{face}/top"]
    assert v["r2@cam2:top/side"] and not v["r2@cam1:top/side"]
    assert v["r1@conveyor/top"] and not v["r2@conveyor/top"] and not v["r2@conveyor/side"]
    assert v["r2@hi/top"] and v["r2@hi/side"] and not v["r1@hi/top"]
    assert v["r1@handover/top"] and v["r2@handover/side"] and v["r2@handover/top"]


@pytest.mark.parametrize("b", range(1, 10))
def test_initially_occupied_spots_are_reachable_and_far_spots_are_not(scene, table9, b):
    v = table9.by_name()
    robot_of = {"t1": "r1", "t2": "r2"}
    for spot in default_placement(b).values():
        assert v[f"{robot_of[spot[:2]]}@{spot}/top"], spot
    # the far end of both tables is out of reach for b = 9 (what action reduction prunes)
    assert not v["r1@t1-s9/top"] and not v["r2@t2-s9/top"]


def test_cache_round_trip_and_key(scene, tmp_path):
    actions = global_actions(scene, 2)
    first = solve_feasibility(scene, actions)
    assert not first.from_cache and len(list(cache_dir().glob("*.npz"))) == 1
    again = solve_feasibility(scene, actions)
    assert again.from_cache
    for name in ("feasible", "q", "pos_err", "rot_err"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    # other settings, other targets -> other entries
    solve_feasibility(scene, actions, settings=SolverSettings(num_retries=8))
    solve_feasibility(scene, global_actions(scene, 3))
    assert len(list(cache_dir().glob("*.npz"))) == 3


def test_solver_is_deterministic(scene):
    actions = global_actions(scene, 3)
    a = solve_feasibility(scene, actions, use_cache=False)
    b = solve_feasibility(scene, actions, use_cache=False)
    np.testing.assert_array_equal(a.q, b.q)


@pytest.mark.parametrize("b", [1, 4, 9])
def test_action_reduction_of_the_bearing_task(scene, b):
    task = bearing_task(b)
    red, table = action_reduction(task, scene)
    assert isinstance(table, FeasibilityTable)
    assert red.action_globals.shape[0] == task.num_actions and red.action_globals.shape[1] == 2
    assert red.num_globals == len(table.names) == len(global_actions(scene, b))
    # every ground action needs a global action here, and their verdicts decide the action
    assert (red.action_globals[:, 0] >= 0).all()
    keep = red.feasible_actions
    names = np.array(task.action_names)
    assert "(pick-top r1 be1 t1-s1)" in names[keep]
    assert "(pick-top r2 be1 t1-s1)" in names[~keep]
    assert "(handover-top-side r1 r2 be1)" in names[keep]
    assert 0 < keep.sum() < task.num_actions
    assert red.solve_time_s == table.time_s


def test_reduced_single_bearing_task_is_still_solvable(scene):
    task = bearing_task(1)
    red, _ = action_reduction(task, scene)
    keep = np.flatnonzero(red.feasible_actions)
    start = task.init.tobytes()
    frontier, seen = [task.init], {start}
    while frontier:
        nxt = []
        for state in frontier:
            if task.is_goal(state):
                return
            for a in keep[task.applicable_mask(state)[keep]]:
                succ = task.successor(state, a)
                key = succ.tobytes()
                if key not in seen:
                    seen.add(key)
                    nxt.append(succ)
        frontier = nxt
    pytest.fail(f"no plan after action reduction ({len(seen)} states explored)")


def test_report_and_cli(scene, table9, capsys):
    text = format_feasibility_table(table9)
    assert "r1@t1-s3/top" in text and f"{len(table9.names)} global actions, {table9.num_infeasible} infeasible" in text
    assert cli_ik(["--bearings", "2"]) == 0
    out = capsys.readouterr().out
    assert "r2@handover/side" in out and "T_A =" in out and "batched IK solve" in out
    # the keyword form `jaxpne ik` calls; the second run reads the cache written by the first
    assert report_cli_ik(num_bearings=2, scene_file=None, use_cache=True) == 0
    assert "(cache)" in capsys.readouterr().out

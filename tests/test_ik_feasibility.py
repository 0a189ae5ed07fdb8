"""Batched IK feasibility of the bearing cell: verdicts, layout facts, cache, action reduction."""


import numpy as np
import pytest

from jaxpne.problems.bearing import bearing_task, default_placement
from jaxpne.planning.kinematic_reduction import action_reduction
from kinematics.ik import analytic_ik
from kinematics.model import ur3e
from kinematics.model import transforms as tf
from kinematics.__main__ import main as ik_main
from kinematics.cell.global_actions import global_actions, make_global_action
from kinematics.ik.batched_ik import (FeasibilityTable, SolverSettings, cache_dir, cache_key, choose_candidates,
                           solve_feasibility)
from kinematics.ik.feasibility_report import format_feasibility_table, print_feasibility
from kinematics.cell.scene import load_scene


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("JAXPNE_CACHE_DIR", str(tmp_path / "cache"))


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def actions9(scene):
    return global_actions(scene, 9)


@pytest.fixture(scope="module")
def table9(scene, actions9):
    return solve_feasibility(scene, actions9, use_cache=False)


def test_batched_verdicts_match_the_analytic_oracle(scene, actions9, table9):
    # per candidate target of the cell (all spins of all global actions) ...
    for i, g in enumerate(actions9):
        truth, _ = analytic_ik.feasible(g.candidates_in_base)
        assert table9.candidate_feasible[i, : g.num_candidates].tolist() == truth.tolist(), g.name
        assert not table9.candidate_feasible[i, g.num_candidates:].any()
    # ... and per global action: feasible iff some candidate is feasible for the oracle
    any_truth = [analytic_ik.feasible(g.candidates_in_base)[0].any() for g in actions9]
    assert table9.feasible.tolist() == any_truth
    # the chosen target is a feasible one whenever there is one
    assert table9.feasible.tolist() == analytic_ik.feasible(table9.targets)[0].tolist()
    assert table9.feasible.any() and not table9.feasible.all()
    # the spins actually matter: some global action is feasible only off the nominal spin
    assert (table9.feasible & ~table9.candidate_feasible[:, 0]).any()


def test_choice_rule_on_hand_made_candidates():
    s = SolverSettings()
    owner = np.array([0, 0, 0, 1, 1, 2, 2, 2])
    feasible = np.array([False, True, True, False, False, False, False, False])
    pos = np.array([5e-3, 0.0, 0.0, 2e-3, 1e-3, 1e-3, np.inf, 1e-3])
    rot = np.zeros(8)
    # first feasible in order; else the smallest error; the first of equals; never a left-out (inf) one
    assert choose_candidates(owner, 3, feasible, pos, rot, s).tolist() == [1, 4, 5]


def test_pruning_beyond_reach_changes_no_verdict(scene, actions9, table9):
    full = solve_feasibility(scene, actions9, settings=SolverSettings(prune_beyond_reach=False), use_cache=False)
    assert full.num_solved == full.num_candidates > table9.num_solved
    np.testing.assert_array_equal(full.candidate_feasible, table9.candidate_feasible)
    np.testing.assert_array_equal(full.feasible, table9.feasible)
    np.testing.assert_array_equal(full.candidate[full.feasible], table9.candidate[table9.feasible])
    # a left-out candidate is beyond the reach bound, for the oracle too; every first candidate is solved
    left_out = ~table9.candidate_solved & ~np.isnan(table9.candidate_yaw_deg)
    assert left_out.any() and table9.candidate_solved[:, 0].all()
    assert not full.candidate_feasible[left_out].any()


def test_chosen_candidate_is_the_first_feasible_in_the_scene_order(scene, actions9, table9):
    assert table9.num_candidates == sum(g.num_candidates for g in actions9)
    for i, g in enumerate(actions9):
        ok = table9.candidate_feasible[i, : g.num_candidates]
        k = int(table9.candidate[i])
        if ok.any():
            assert k == int(np.flatnonzero(ok)[0]), g.name
        np.testing.assert_array_equal(table9.targets[i], g.candidates_in_base[k])
        assert table9.yaw_deg[i] == g.yaw_deg[k]
        np.testing.assert_allclose(table9.candidate_yaw_deg[i, : g.num_candidates], g.yaw_deg)
    v = dict(zip(table9.names, table9.yaw_deg))
    # r2's nominal side approach (from the shoulder outwards) fails at the near t2 spots; +60 (the first
    # feasible spin in the shipped order 0, 60, -60, ...) works
    for k in range(1, 5):
        i = table9.names.index(f"r2@t2-s{k}/side")
        assert not table9.candidate_feasible[i, 0] and table9.feasible[i] and v[f"r2@t2-s{k}/side"] == 60.0
    assert scene.grasp_search.yaws("side") == (0.0, 60.0, -60.0, 120.0, -120.0, 180.0)
    assert scene.grasp_search.yaws("top") == (0.0,)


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
    # with the spin search r2 side-grasps every spot of its table (the top grasp misses s8, s9)
    for k in range(1, 10):
        assert v[f"r2@t2-s{k}/side"], k


@pytest.mark.parametrize("b", range(1, 10))
def test_initially_occupied_spots_are_reachable_and_far_spots_are_not(scene, table9, b):
    v = table9.by_name()
    robot_of = {"t1": "r1", "t2": "r2"}
    for spot in default_placement(b).values():
        assert v[f"{robot_of[spot[:2]]}@{spot}/top"], spot
        if spot.startswith("t2"):  # the top face of a t2 bearing needs r2's side grasp at its spot
            assert v[f"r2@{spot}/side"], spot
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
    np.testing.assert_array_equal(again.targets, first.targets)
    np.testing.assert_array_equal(again.candidate, first.candidate)
    np.testing.assert_array_equal(again.candidate_feasible, first.candidate_feasible)
    # other settings, other targets, other candidate spins -> other entries
    solve_feasibility(scene, actions, settings=SolverSettings(num_retries=8))
    solve_feasibility(scene, global_actions(scene, 3))
    places = scene.places(2)
    fewer = [make_global_action(scene.robots[g.robot], places[g.place], g.grasp, g.yaw_deg[:1]) for g in actions]
    nominal = solve_feasibility(scene, fewer)
    assert not nominal.from_cache and len(list(cache_dir().glob("*.npz"))) == 4
    assert nominal.num_candidates == len(actions) < first.num_candidates
    # the nominal spins alone (the old rule) leave r2's side grasp at t2-s1 infeasible
    assert not nominal.by_name()["r2@t2-s1/side"] and first.by_name()["r2@t2-s1/side"]


def test_a_bad_or_foreign_ik_entry_is_solved_again_and_reported_once(scene, capsys):
    from kinematics.ik import batched_ik as ik

    actions = global_actions(scene, 1)
    first = solve_feasibility(scene, actions)
    (entry,) = cache_dir().glob("*.npz")
    with np.load(entry, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    forged = dict(arrays, feasible=np.ones_like(arrays["feasible"]))  # every candidate "feasible"
    for bad in (dict(forged, inputs_sha256=np.array("0" * 64)), dict(forged, format=np.array("candidates-v2"))):
        np.savez(entry, **bad)
        ik._reported.clear()
        again = solve_feasibility(scene, actions)
        assert not again.from_cache
        np.testing.assert_array_equal(again.feasible, first.feasible)
        assert f"ignored the cache entry {entry}" in capsys.readouterr().err
    entry.write_bytes(b"\x80\x04 a pickle or any other bytes")
    ik._reported.clear()
    assert not solve_feasibility(scene, actions).from_cache
    assert solve_feasibility(scene, actions).from_cache  # written again, and read back
    assert capsys.readouterr().err.count("ignored the cache entry") == 1


def test_cache_key_covers_the_candidate_grouping(scene):
    targets = np.stack([np.eye(4)] * 3)
    settings = SolverSettings()
    key = cache_key("h", ["a", "b"], targets, settings, [(0.0, 60.0), (0.0,)])
    assert key != cache_key("h", ["a", "b"], targets, settings, [(0.0,), (0.0, 60.0)])
    assert key != cache_key("h", ["a", "b"], targets, settings, [(0.0, -60.0), (0.0,)])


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


def test_an_unmappable_action_fails_before_the_batched_ik(scene, monkeypatch):
    """A ground action at a spot the scene lacks (b = 2's t1-s2 with one spot per table) is named
    before any IK runs: the map comes first, so a wrong reading fails in milliseconds, not seconds."""
    import jaxpne.planning.kinematic_reduction as kr

    def no_ik(*args, **kwargs):
        raise AssertionError("the batched IK ran before the map failed")

    monkeypatch.setattr(kr, "solve_feasibility", no_ik)
    with pytest.raises(ValueError, match="place 't1-s2' is not in scene"):
        kr.action_reduction(bearing_task(2), scene, num_bearings=1)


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
    assert ik_main(["--bearings", "2"]) == 0
    out = capsys.readouterr().out
    assert "r2@handover/side" in out and "T_A =" in out and "batched IK solve" in out
    # the keyword form `jaxpne ik` calls; the second run reads the cache written by the first
    assert print_feasibility(num_bearings=2, scene_file=None, use_cache=True) == 0
    assert "(cache)" in capsys.readouterr().out

"""The bearing task stays solvable after kinematic action reduction, for b = 1 ... 9, in the default cell.

Two checks: a domain-specific constructive one (a canonical plan, bearing after bearing, replayed by the
validator with the reduction's feasible actions) and a general one (the reduced task exported as
grounded PDDL and solved by Fast Downward, the plan mapped back and validated). A negative control
shows the checks catch the old rule (one side-grasp spin, from the shoulder outwards): b = 2 unsolvable.
"""

import time

import pytest

from jaxpne.problems.bearing import bearing_task, default_placement
from jaxpne.pddl.ground_writer import plan_from_symbols, write_grounded_pddl
from jaxpne.planning.kinematic_reduction import action_reduction
from jaxpne.apps.eval.peers import fast_downward_script, run_fast_downward
from jaxpne.core.task import canonical_action_name
from jaxpne.core.validate import validate_plan
from kinematics.cell.scene import default_scene_path, load_scene

OTHER_ROBOT = {"r1": "r2", "r2": "r1"}


def canonical_steps(bearing: str, spot: str) -> list[str]:
    """One bearing from its spot to the conveyor, every sub-goal on the way (the docs' 10-step plan)."""
    if spot.startswith("t1"):  # r1: bottom and sides at cam1; r2 (side grasp): top face; r1 discards
        return [f"(pick-top r1 {bearing} {spot})", f"(present-bottom-top r1 {bearing} cam1)",
                f"(present-side1 r1 {bearing} cam1)", f"(present-side2 r1 {bearing} cam1)",
                f"(handover-top-side r1 r2 {bearing})", f"(present-top r2 {bearing} cam2)",
                f"(place-hi-side r2 {bearing})", f"(pick-hi-side r2 {bearing})",
                f"(handover-side-top r2 r1 {bearing})", f"(discard-top r1 {bearing})"]
    # t2: r2 shows bottom and sides in a top grasp, puts it back and re-grasps it from the side for the
    # top face (needs r2@<spot>/side: what the spin search fixed), then as above
    return [f"(pick-top r2 {bearing} {spot})", f"(present-bottom-top r2 {bearing} cam2)",
            f"(present-side1 r2 {bearing} cam2)", f"(present-side2 r2 {bearing} cam2)",
            f"(place-top r2 {bearing} {spot})", f"(pick-side r2 {bearing} {spot})",
            f"(present-top r2 {bearing} cam2)", f"(place-hi-side r2 {bearing})", f"(pick-hi-side r2 {bearing})",
            f"(handover-side-top r2 r1 {bearing})", f"(discard-top r1 {bearing})"]


def reduced(b: int, scene=None):
    task = bearing_task(b)
    reduction, table = action_reduction(task, scene or load_scene())
    return task, reduction, table


def canonical_plan(task, b: int) -> list[int]:
    index = {canonical_action_name(n): i for i, n in enumerate(task.action_names)}
    return [index[canonical_action_name(step)] for be, spot in default_placement(b).items()
            for step in canonical_steps(be, spot)]


def solve_with_fd(task, reduction, tmp_path):
    # up-fast-downward is part of the test extra (pyproject.toml): missing, these checks fail, never skip
    assert fast_downward_script() is not None, "Fast Downward missing: pip install -e '.[test]'"
    keep = reduction.feasible_actions
    domain, problem = write_grounded_pddl(task, tmp_path, keep=keep)
    return run_fast_downward(domain, problem, timeout_s=60)


@pytest.mark.parametrize("b", range(1, 10))
def test_canonical_plan_is_valid_after_reduction(b):
    task, reduction, table = reduced(b)
    v = table.by_name()
    for be, spot in default_placement(b).items():  # the global actions the bearing's plan needs
        robot = "r1" if spot.startswith("t1") else "r2"
        assert v[f"{robot}@{spot}/top"], spot
        if robot == "r2":
            assert v[f"r2@{spot}/side"], spot  # the top face of a t2 bearing: side grasp at its spot
    plan = canonical_plan(task, b)
    result = validate_plan(task, plan, reduction.feasible_actions)
    assert result.ok, result.message
    assert len(plan) == 10 * ((b + 1) // 2) + 11 * (b // 2)


def check_fd(b: int, tmp_path) -> dict:
    task, reduction, _ = reduced(b)
    start = time.perf_counter()
    result = solve_with_fd(task, reduction, tmp_path)
    assert result.solved, f"b = {b}: Fast Downward found no plan for the reduced task ({result.note})"
    plan = plan_from_symbols(result.plan)
    check = validate_plan(task, plan, reduction.feasible_actions)
    assert check.ok, check.message
    stats = {"b": b, "length": len(plan), "fd_s": round(time.perf_counter() - start, 2)}
    print(stats)
    return stats


@pytest.mark.parametrize("b", range(1, 5))
def test_fast_downward_solves_the_reduced_task(b, tmp_path):
    check_fd(b, tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("b", range(5, 10))
def test_fast_downward_solves_the_reduced_task_large_b(b, tmp_path):
    check_fd(b, tmp_path)


def test_the_old_single_spin_rule_makes_b2_unsolvable(tmp_path):
    # negative control: the nominal side approach only (what the cell had before the spin search)
    text = default_scene_path().read_text()
    old = "side_yaw_deg = [0, 60, -60, 120, -120, 180]"
    assert old in text
    path = tmp_path / "cell.toml"
    path.write_text(text.replace(old, "side_yaw_deg = [0]"))
    task, reduction, table = reduced(2, load_scene(path))
    assert not table.by_name()["r2@t2-s1/side"]
    assert not validate_plan(task, canonical_plan(task, 2), reduction.feasible_actions).ok
    result = solve_with_fd(task, reduction, tmp_path / "pddl")
    assert not result.solved, "the be2 top face should be unreachable with the old rule"
    # Fast Downward's exit codes 10/11: unsolvability proven (translator / complete search), not a crash
    assert "(exit 10)" in result.note or "(exit 11)" in result.note, result.note

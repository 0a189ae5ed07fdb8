"""``jaxpne cell``: localize -> plan (collision level, detected poses) -> motion -> HTML -> report, each
stage's file readable by the next command alone; a step that cannot be moved is exit 70 naming the
step, the robot, the colliding bodies and the precondition the planner lacked."""

import json
from pathlib import Path

import pytest

from jaxpne.apps.cmd.cell_cmd import missing_precondition
from jaxpne.apps.cmd.motion_cmd import load_trajectory
from jaxpne.apps.playback.plan_input import load_plan
from jaxpne.cli import main
from jaxpne.core.errors import EXIT_INTERNAL, EXIT_OK
from jaxpne.core.validate import validate_plan
from jaxpne.problems.bearing import bearing_task
from kinematics.cell.scene import load_scene

DATA = Path(__file__).parent / "data"


def run_cell(out: Path, *extra: str) -> int:
    return main(["cell", "--out", str(out), "--quiet", *extra])


def check_outputs(out: Path, b: int, hi1: bool = True) -> dict:
    report = json.loads((out / "report.json").read_text())
    plan_json = json.loads((out / "plan.json").read_text())
    plan = load_plan(out / "plan.json", b)  # what jaxpne motion reads
    task = bearing_task(b, hi_capacity_one=hi1)
    assert validate_plan(task, [task.action_index(n) for n in plan.names]).ok
    traj = load_trajectory(out / "traj.json", len(plan.names))  # what jaxpne replay --traj reads
    assert [s["action"] for s in traj["steps"]] == list(plan.names)
    assert report["status"] == "ok" and report["bearings"] == b
    assert report["L"] == len(plan.names) == report["steps"] == report["steps_motion_planned"]
    assert report["D"] == plan_json["D"]
    assert report["checked_configurations"] == sum(s["checks"] for s in traj["steps"]) > 0
    assert set(report["stage_s"]) == {"localize", "plan", "motion", "playback"}
    detections = json.loads((out / "detections.json").read_text())
    assert len(detections["detections"]) == b == report["detected"]
    assert (out / "playback.html").stat().st_size == report["html_bytes"] > 10_000
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]  # every file renamed into place
    return report


def test_cell_b1_runs_every_stage_and_each_file_reads_back(tmp_path):
    out = tmp_path / "cell"
    assert run_cell(out, "--bearings", "1", "--camera-seed", "1") == EXIT_OK
    report = check_outputs(out, 1)
    assert report["reading"] == "cell" and report["ar_level"] == "collision" and report["camera_seed"] == 1


def test_missing_precondition_names_the_atom_that_put_the_obstacle_there():
    # the paper's reading lets be1 onto the inspection place while be2 lies there (step 15 of this
    # plan): the planner should have had (not (on-hi be2)) there
    task = bearing_task(2)
    names = json.loads((DATA / "plan-b2-found.json").read_text())["plan_names"]
    plan = [task.action_index(n) for n in names]
    assert names[14] == "(place-hi-side r2 be1)"
    scene = load_scene()
    surface = ("r2:forearm_link", "work-surface")
    assert missing_precondition(task, plan, 14, [surface, ("be1", "be2")], scene, 2) == ["(on-hi be2)"]
    assert missing_precondition(task, plan, 14, [surface], scene, 2) == []
    assert missing_precondition(task, plan, 0, [("r1:gripper", "be2")], scene, 2) == ["(on be2 t2-s1)"]


def test_a_step_that_cannot_be_moved_exits_70_naming_it(tmp_path, monkeypatch, capsys):
    # a made-up obstacle answer for the motion stage: what the command says and writes about it
    import jaxpne.apps.cmd.motion_cmd as motion_cmd
    from kinematics.motion.step_motion import MotionPlanningError, StepRequest

    def fails_at_step_3(names, *args, **kwargs):
        request = StepRequest(2, names[2], ("r1",), {}, {})
        raise MotionPlanningError(request, "r1", "transit", ("r1:gripper", "be1"))

    monkeypatch.setattr(motion_cmd, "plan_motion", fails_at_step_3)
    out = tmp_path / "cell"
    out.mkdir()
    (out / "traj.json").write_text("{}")  # an earlier run's: removed, not left to pass for this one's
    assert run_cell(out, "--bearings", "1", "--no-html") == EXIT_INTERNAL
    err = capsys.readouterr().err
    report = json.loads((out / "report.json").read_text())
    failure = report["motion_failure"]
    assert failure["step"] == 3 and failure["robot"] == "r1" and failure["colliding"] == [["r1:gripper", "be1"]]
    assert "step 3" in err and "robot r1" in err and "r1:gripper hits be1" in err
    assert report["status"] == "step 3 not executable" and not (out / "traj.json").exists()


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["paper", "robust"])
def test_cell_b2_default_reading_is_executable(tmp_path, mode):
    out = tmp_path / mode
    assert run_cell(out, "--bearings", "2", "--mode", mode) == EXIT_OK
    check_outputs(out, 2)


@pytest.mark.slow
def test_cell_on_the_papers_reading_fails_where_the_inspection_place_is_shared(tmp_path, capsys):
    # the paper's reading at the collision level: be1 onto the inspection place where be2 lies
    out = tmp_path / "paper"
    assert run_cell(out, "--bearings", "2", "--reading", "paper", "--no-html") == EXIT_INTERNAL
    failure = json.loads((out / "report.json").read_text())["motion_failure"]
    assert failure["action"].startswith("(place-hi-") and ["be1", "be2"] in failure["colliding"]
    assert failure["missing_preconditions"] == ["(not (on-hi be2))"]
    assert "the planner should have had (not (on-hi be2)) as a precondition of step" in capsys.readouterr().err


def test_the_motion_stages_children_run_only_where_a_core_is_free(monkeypatch):
    import os

    from jaxpne.apps.cmd.cell_cmd import spare_core

    for load, cores, spare in ((0.4, 2, True), (1.2, 2, False), (5.2, 2, False), (0.1, 1, False), (2.5, 4, True)):
        monkeypatch.setattr(os, "getloadavg", lambda: (load, load, load))
        monkeypatch.setattr(os, "cpu_count", lambda: cores)
        assert spare_core() is spare, (load, cores)


def test_cell_b1_without_a_free_core_plans_and_draws_in_one_process(tmp_path, monkeypatch):
    # no child for the labels or the grasp choices: every stage runs and the page is written
    from jaxpne.apps.cmd import cell_cmd

    monkeypatch.setattr(cell_cmd, "spare_core", lambda: False)
    out = tmp_path / "cell"
    assert run_cell(out, "--bearings", "1") == EXIT_OK
    report = json.loads((out / "report.json").read_text())
    assert report["steps_motion_planned"] == report["L"] and (out / "playback.html").stat().st_size > 0

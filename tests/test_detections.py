"""The detections file (format, every field checked with its line) and the scene built from it: the
spots' places, the global actions' grasp frames, the bearings reported by name."""

import json

import numpy as np
import pytest

from kinematics.cell.detections import (Detection, DetectionsError, apply_detections, detections_text, parse_detections,
                                   unreachable_bearings)
from kinematics.cell.global_actions import global_actions
from kinematics.cell.scene import load_scene

PLACEMENT = {"be1": "t1-s1", "be2": "t2-s1"}


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def nominal(scene, b=1):
    return {s: scene.places(b)[s].position for s in ("t1-s1", "t2-s1")}


def text_of(scene, shift=(0.002, -0.003, 0.0), **changes):
    pos = nominal(scene)
    dets = [Detection("be1", tuple(pos["t1-s1"] + shift), (0.0, 0.0, 1.0), 2e-4, 0.003),
            Detection("be2", tuple(pos["t2-s1"]), (0.0, 0.0, 1.0), 2e-4, 0.003)]
    data = json.loads(detections_text(dets, scene.name))
    for key, value in changes.items():
        k, field = key.split("__")
        data["detections"][int(k)][field] = value
    return detections_text([Detection(d["bearing"], tuple(d["position"]), tuple(d["axis"]), d["sigma_m"],
                                      d["sigma_axis_rad"]) for d in data["detections"]], scene.name)


def test_round_trip_and_lines(scene):
    text = text_of(scene)
    dets = parse_detections(text, "det.json")
    assert [d.bearing for d in dets.items] == ["be1", "be2"] and dets.scene == scene.name
    assert [d.line for d in dets.items] == [5, 6]  # one entry per line
    assert parse_detections(detections_text(dets.items, scene.name)).items == dets.items


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace('[0.65, -0.05', '[0.65, "x"'), ("det.json:6:", "detections[1].position[1]", "'x'")),
    (lambda t: t.replace('"sigma_m": 0.0002,', '"sigma_m": -1,', 1), ("det.json:5:", "detections[0].sigma_m", "from 0")),
    (lambda t: t.replace('[0.0, 0.0, 1.0]', '[0.0, 0.0, 2.0]', 1), ("det.json:5:", "detections[0].axis", "unit")),
    (lambda t: t.replace('"be2"', '"be1"'), ("det.json:6:", "be1 is detected twice", "line 5")),
    (lambda t: t.replace('"sigma_m": 0.0002,', '"sigma_m": 0.0002, "sigma_m": 1,', 1), ("det.json:5:", "given twice")),
    (lambda t: t.replace('"sigma_m"', '"sigma"', 1), ("det.json:5:", "unknown key 'sigma'")),
    (lambda t: t.replace('0.0165', 'NaN', 1), ("det.json", "NaN")),
    (lambda t: t.replace('jaxpne-detections-1', 'v0'), ("det.json:1:", '"format" must be')),
    (lambda t: t.replace('"frame": "world"', '"frame": "camera"'), ("det.json:3:", '"frame" must be "world"')),
    (lambda t: t.rstrip()[:-2], ("det.json:", "invalid JSON")),
    (lambda t: "", ("det.json", "empty")),
    (lambda t: "[1, 2]", ("det.json:1:", "must be a JSON object")),
])
def test_malformed_files_name_file_line_and_field(scene, edit, words):
    with pytest.raises(DetectionsError) as err:
        parse_detections(edit(text_of(scene)), "det.json")
    for word in words:
        assert word in str(err.value), str(err.value)


def test_scene_takes_the_detected_poses(scene):
    shift = np.array([0.002, -0.003, 0.0])
    det_scene = apply_detections(scene, parse_detections(text_of(scene, tuple(shift))), PLACEMENT)
    assert det_scene.content_hash != scene.content_hash
    np.testing.assert_allclose(det_scene.places(2)["t1-s1"].position, nominal(scene, 2)["t1-s1"] + shift)
    np.testing.assert_allclose(det_scene.places(2)["t1-s2"].position, scene.places(2)["t1-s2"].position)  # no bearing
    # every grasp frame of a global action at t1-s1 is centred on the detected bearing, not on the spot
    for ga in global_actions(det_scene, 2):
        if ga.place == "t1-s1":
            robot = det_scene.robots[ga.robot]
            sites = ga.candidates_world @ robot.gripper.tool0_to_grasp[ga.grasp]
            np.testing.assert_allclose(sites[:, :3, 3], np.tile(nominal(scene, 2)["t1-s1"] + shift, (len(sites), 1)),
                                       atol=1e-12)


@pytest.mark.parametrize("placement, text_changes, words", [
    ({"be1": "t1-s1"}, {}, ("be2 is detected but the problem has no bearing be2",)),
    ({**PLACEMENT, "be3": "t1-s2"}, {}, ("not detected: be3 (on t1-s2",)),
    (PLACEMENT, {"1__position": [0.95, -0.05, 0.0165]}, ("be2 at (0.950, -0.050) is off table t2",)),
    (PLACEMENT, {"0__position": [-0.65, -0.05, 0.05]}, ("be1 is not lying flat on table t1",)),
    (PLACEMENT, {"0__axis": [0.0, 0.5, 0.8660254]}, ("be1 is not lying flat", "30.0 deg")),
    ({"be1": "t1-s1", "be2": "t1-s2"}, {"1__position": [-0.65, 0.0, 0.0165]}, ("be1 and be2 overlap",)),
])
def test_detections_that_do_not_fit_the_problem_are_named(scene, placement, text_changes, words):
    with pytest.raises(DetectionsError) as err:
        apply_detections(scene, parse_detections(text_of(scene, **text_changes), "det.json"), placement)
    for word in ("det.json", *words):
        assert word in str(err.value), str(err.value)


def test_bearing_out_of_reach_is_named(scene):
    from kinematics.ik.batched_ik import solve_feasibility

    far = text_of(scene, **{"0__position": [-0.65, 0.60, 0.0165]})  # the far end of t1, 0.67 m from r1
    det_scene = apply_detections(scene, parse_detections(far), {"be1": "t1-s1"} | {"be2": "t2-s1"})
    gas = global_actions(det_scene, 1)
    out = unreachable_bearings(det_scene, PLACEMENT, solve_feasibility(det_scene, gas), gas)
    assert list(out) == ["be1"] and "r1@t1-s1/top" in out["be1"]
    near = apply_detections(scene, parse_detections(text_of(scene)), PLACEMENT)
    gas = global_actions(near, 1)
    assert unreachable_bearings(near, PLACEMENT, solve_feasibility(near, gas), gas) == {}

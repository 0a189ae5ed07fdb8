"""Scene file, global actions and the data-driven ground action -> global action map."""


import numpy as np
import pytest

from jaxpne.planning.kinematic_reduction import task_spots_per_table
from jaxpne.core.task import task_from_sets
from kinematics.model import transforms as tf
from kinematics.cell.action_map import action_global_map
from kinematics.cell.global_actions import global_actions, grasp_site, needed_globals, tool0_target
from kinematics.cell.scene import default_scene_path, load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def edited_scene(tmp_path, old, new):
    text = default_scene_path().read_text()
    assert old in text
    path = tmp_path / "cell.toml"
    path.write_text(text.replace(old, new))
    return load_scene(path)


def test_default_scene_layout(scene):
    assert set(scene.robots) == {"r1", "r2"}
    assert scene.robots["r1"].base[0, 3] < 0 < scene.robots["r2"].base[0, 3]  # r1 left, r2 right
    assert scene.robots["r1"].gripper.grasps == ("top",)
    assert scene.robots["r2"].gripper.grasps == ("top", "side")
    assert set(scene.tables) == {"t1", "t2"} and set(scene.cameras) == {"cam1", "cam2"}
    assert {"handover", "hi", "conveyor"} <= set(scene.fixed_places)
    b = scene.bearing
    assert b.outer_diameter > b.inner_diameter > 0 and b.width > 0


def test_cell_boxes_do_not_overlap_and_surface_places_lie_on_their_box(scene):
    """Tables, inspection table and conveyor are solid boxes: no two may share volume (the conveyor
    once overlapped table t1, and a bearing on the belt then sat inside the spot area of t1), and a
    place on a surface (the drop point on the belt, the inspection spot) has the whole bearing on its box."""
    boxes = {name: (np.asarray(t.center), np.asarray(t.size)) for name, t in scene.tables.items()}
    boxes.update({name: (np.asarray(c), np.asarray(size)) for name, (c, size) in scene.surfaces.items()})
    names = sorted(boxes)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            (ca, sa), (cb, sb) = boxes[a], boxes[b]
            overlap = np.minimum(ca + sa / 2, cb + sb / 2) - np.maximum(ca - sa / 2, cb - sb / 2)
            assert not np.all(overlap > 1e-9), f"{a} and {b} overlap by {overlap}"
    radius = scene.bearing.outer_diameter / 2
    for name, (centre, size) in scene.surfaces.items():
        p = scene.fixed_places[name].position
        assert np.all(np.abs(p[:2] - centre[:2]) <= np.asarray(size[:2]) / 2 - radius + 1e-9), name


def test_spots_follow_first_spot_and_spacing_for_any_b(scene):
    places = scene.places(12)
    t1 = scene.tables["t1"]
    assert [n for n in places if n.startswith("t1-")] == [f"t1-s{k}" for k in range(1, 13)]
    step = places["t1-s5"].position - places["t1-s4"].position
    np.testing.assert_allclose(step, t1.spacing)
    assert np.linalg.norm(step) >= scene.bearing.outer_diameter
    # a bearing lying on the table: centre half a width above the surface, axis up
    assert places["t1-s1"].position[2] == pytest.approx(t1.first_spot[2] + scene.bearing.width / 2)
    np.testing.assert_allclose(places["t2-s3"].axis, [0, 0, 1])


def test_scene_is_replaceable_by_path(tmp_path):
    s = edited_scene(tmp_path, "spacing = [0.0, 0.08, 0.0]", "spacing = [0.0, 0.10, 0.0]")
    assert s.places(3)["t1-s3"].position[1] - s.places(3)["t1-s1"].position[1] == pytest.approx(0.20)
    assert s.content_hash != load_scene().content_hash


def test_spacing_below_the_bearing_diameter_is_rejected(tmp_path):
    with pytest.raises(ValueError, match="below the bearing diameter"):
        edited_scene(tmp_path, "spacing = [0.0, 0.08, 0.0]", "spacing = [0.0, 0.05, 0.0]")


def test_broken_scene_files_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown gripper"):
        edited_scene(tmp_path, 'gripper = "small"', 'gripper = "tiny"')
    with pytest.raises(ValueError, match=r"names \?x, not a parameter"):
        edited_scene(tmp_path, 'needs = [{ robot = "?r", place = "hi", grasp = "top" }]',
                     'needs = [{ robot = "?x", place = "hi", grasp = "top" }]')
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ValueError, match="bad.toml"):
        load_scene(bad)


def test_global_action_names_and_count(scene):
    names = [g.name for g in global_actions(scene, 9)]
    assert len(names) == len(set(names))
    for expected in ("r1@t1-s3/top", "r2@cam2:top/side", "r1@handover/top", "r2@handover/side", "r1@conveyor/top"):
        assert expected in names
    # pairs no schema asks for are left out: the top face is only shown in a side grasp
    assert "r2@cam2:top/top" not in names and "r2@cam2:side1/side" not in names
    assert not any(n.startswith("r1@") and n.endswith("/side") for n in names)
    # per b: r1 2b spots + 2x3 camera faces + 3 fixed; r2 2b spots x 2 grasps + 2x5 face grasps + 3x2
    for b in (1, 4, 9):
        assert len(global_actions(scene, b)) == (2 * b + 6 + 3) + (4 * b + 10 + 6)


def test_grasp_frames(scene):
    place = scene.places(3)["t2-s2"]
    r2 = scene.robots["r2"]
    top = grasp_site(place, "top", r2)
    np.testing.assert_allclose(top[:3, 2], [0, 0, -1], atol=1e-12)  # top grasp comes from above
    side = grasp_site(place, "side", r2)
    assert abs(side[2, 2]) < 1e-12  # side grasp approaches horizontally ...
    to_bearing = place.position[:2] - r2.base[:2, 3]
    assert side[:2, 2] @ to_bearing > 0  # ... from the robot's side
    # tool0 sits the gripper's grasp offset back along the approach direction
    t0 = tool0_target(r2, place, "side")
    offset = r2.gripper.tool0_to_grasp["side"][2, 3]
    np.testing.assert_allclose(t0[:3, 3], place.position - offset * side[:3, 2], atol=1e-12)
    for g in global_actions(scene, 2):
        np.testing.assert_allclose(scene.robots[g.robot].base @ g.target_in_base, g.target_world, atol=1e-12)
        assert tf.rotation_angle(g.target_world[:3, :3] @ g.target_world[:3, :3].T, np.eye(3)) < 1e-9


def test_map_of_hand_made_actions(scene):
    cases = {
        ("pick-top", ("r1", "be1", "t1-s3")): [("r1", "t1-s3", "top")],
        ("place-side", ("r2", "be2", "t2-s1")): [("r2", "t2-s1", "side")],
        ("present-top", ("r2", "be1", "cam2")): [("r2", "cam2:top", "side")],
        ("present-bottom-top", ("r1", "be1", "cam1")): [("r1", "cam1:bottom", "top")],
        ("present-bottom-side", ("r2", "be1", "cam2")): [("r2", "cam2:bottom", "side")],
        ("present-side1", ("r1", "be1", "cam1")): [("r1", "cam1:side1", "top")],
        ("present-side2", ("r2", "be3", "cam2")): [("r2", "cam2:side2", "top")],
        ("handover-top-side", ("r1", "r2", "be1")): [("r1", "handover", "top"), ("r2", "handover", "side")],
        ("handover-side-top", ("r2", "r1", "be1")): [("r2", "handover", "side"), ("r1", "handover", "top")],
        ("place-hi-top", ("r2", "be1")): [("r2", "hi", "top")],
        ("pick-hi-side", ("r2", "be1")): [("r2", "hi", "side")],
        ("discard-top", ("r1", "be1")): [("r1", "conveyor", "top")],
        ("discard-side", ("r2", "be1")): [("r2", "conveyor", "side")],
    }
    for (schema, args), expected in cases.items():
        assert needed_globals(scene, schema, args, 3) == expected, schema


def test_unknown_schema_object_or_arity_raise_naming_it(scene):
    with pytest.raises(ValueError, match="'wave'"):
        needed_globals(scene, "wave", ("r1",), 2)
    with pytest.raises(ValueError, match="'r3'"):
        needed_globals(scene, "pick-top", ("r3", "be1", "t1-s1"), 2)
    with pytest.raises(ValueError, match="'t1-s5'"):
        needed_globals(scene, "pick-top", ("r1", "be1", "t1-s5"), 2)  # spot beyond b
    with pytest.raises(ValueError, match="'cam9:top'"):
        needed_globals(scene, "present-top", ("r2", "be1", "cam9"), 2)
    with pytest.raises(ValueError, match="3 arguments"):
        needed_globals(scene, "discard-top", ("r1", "be1", "x"), 2)


def test_map_is_data_driven(tmp_path):
    # a variant reading: discarding also needs the robot to pass the human-inspection table
    s = edited_scene(tmp_path, 'needs = [{ robot = "?r", place = "conveyor", grasp = "top" }]',
                     'needs = [{ robot = "?r", place = "conveyor", grasp = "top" }, { robot = "?r", place = "hi", grasp = "top" }]')
    assert needed_globals(s, "discard-top", ("r2", "be1"), 1) == [("r2", "conveyor", "top"), ("r2", "hi", "top")]


def test_matrix_for_a_task_built_from_sets(scene):
    atoms = ["(on be1 t1-s1)", "(free r1)", "(holding-top r1 be1)", "(discarded be1)"]
    task = task_from_sets(
        atoms,
        [
            ("(pick-top r1 be1 t1-s1)", ["(on be1 t1-s1)", "(free r1)"], ["(holding-top r1 be1)"], ["(on be1 t1-s1)"]),
            ("(discard-top r1 be1)", ["(holding-top r1 be1)"], ["(discarded be1)"], []),
            ("(handover-top-side r1 r2 be1)", ["(holding-top r1 be1)"], [], []),
        ],
        ["(on be1 t1-s1)", "(free r1)"],
        ["(discarded be1)"],
    )
    assert task_spots_per_table(task, scene) == 1
    known = [g.name for g in global_actions(scene, 1)]
    matrix, extra = action_global_map(task, scene, 1, known)
    assert extra == [] and matrix.dtype == np.int32 and matrix.shape == (3, 2)
    names = [[known[i] for i in row if i >= 0] for row in matrix]
    assert names == [["r1@t1-s1/top"], ["r1@conveyor/top"], ["r1@handover/top", "r2@handover/side"]]


def test_grasp_the_gripper_lacks_becomes_an_extra_global(scene):
    atoms = ["(free r1)"]
    task = task_from_sets(atoms, [("(pick-side r1 be1 t1-s1)", [], [], [])], [], [])
    known = [g.name for g in global_actions(scene, 1)]
    matrix, extra = action_global_map(task, scene, 1, known)
    assert extra == ["r1@t1-s1/side"] and matrix[0, 0] == len(known)


def test_cameras_look_at_their_present_point_and_faces_point_at_them(scene):
    for cam in scene.cameras.values():
        to_bearing = cam.present["top"].position - cam.pose[:3, 3]
        to_bearing /= np.linalg.norm(to_bearing)
        np.testing.assert_allclose(cam.pose[:3, 2], to_bearing, atol=1e-9)
        np.testing.assert_allclose(cam.present["top"].axis, -to_bearing, atol=1e-9)  # top face looks at it
        np.testing.assert_allclose(cam.present["bottom"].axis, to_bearing, atol=1e-9)
        for side in ("side1", "side2"):  # a side presented: the axis is across the view
            assert abs(cam.present[side].axis @ to_bearing) < 1e-9


def test_grasp_search_is_read_from_the_scene_and_validated(tmp_path, scene):
    assert scene.grasp_search.yaws("side") == (0.0, 60.0, -60.0, 120.0, -120.0, 180.0)
    assert scene.grasp_search.yaws("top") == (0.0,)
    s = edited_scene(tmp_path, "side_yaw_deg = [0, 60, -60, 120, -120, 180]", "side_yaw_deg = [0, 90]")
    assert s.grasp_search.yaws("side") == (0.0, 90.0)
    assert all(g.yaw_deg == ((0.0, 90.0) if g.grasp == "side" else (0.0,)) for g in global_actions(s, 2))
    # without the section: the documented defaults
    s = edited_scene(tmp_path, "[grasp_search]\nside_yaw_deg = [0, 60, -60, 120, -120, 180]\ntop_yaw_deg = [0]\n", "")
    assert s.grasp_search.yaws("side") == scene.grasp_search.yaws("side") and s.grasp_search.yaws("top") == (0.0,)
    for bad, match in (("side_yaw_deg = []", "non-empty list"), ("side_yaw_deg = [0, 360]", "same direction twice"),
                       ('side_yaw_deg = ["x"]', "non-empty list"), ("sdie_yaw_deg = [0]", "unknown key grasp_search.sdie")):
        with pytest.raises(ValueError, match=match):
            edited_scene(tmp_path, "side_yaw_deg = [0, 60, -60, 120, -120, 180]", bad)


def test_candidate_grasps_spin_about_the_bearing_axis(scene):
    r2 = scene.robots["r2"]
    places = scene.places(3)
    offset = r2.gripper.tool0_to_grasp["side"][2, 3]
    for name in ("t2-s1", "cam2:top", "handover"):
        place = places[name]
        nominal = grasp_site(place, "side", r2)
        for yaw in (60.0, -120.0, 180.0):
            site = grasp_site(place, "side", r2, yaw)
            np.testing.assert_allclose(site[:3, 3], place.position, atol=1e-12)  # same bearing centre
            np.testing.assert_allclose(site[:3, 0], place.axis, atol=1e-12)  # jaws across the same axis
            assert abs(site[:3, 2] @ place.axis) < 1e-12  # still onto the outer ring
            cos = np.clip(site[:3, 2] @ nominal[:3, 2], -1, 1)
            assert np.degrees(np.arccos(cos)) == pytest.approx(abs(yaw), abs=1e-9)
            # right-handed about the axis
            assert np.cross(nominal[:3, 2], site[:3, 2]) @ place.axis * np.sign(yaw) >= -1e-12
            if name.startswith("t2"):  # spots: the approach stays horizontal (never from under the table)
                assert abs(site[2, 2]) < 1e-12
            t0 = tool0_target(r2, place, "side", yaw)
            np.testing.assert_allclose(t0[:3, 3], place.position - offset * site[:3, 2], atol=1e-12)
    g = next(g for g in global_actions(scene, 3) if g.name == "r2@t2-s1/side")
    assert g.num_candidates == 6 and g.candidates_world.shape == (6, 4, 4)
    np.testing.assert_array_equal(g.candidates_world[0], g.target_world)  # candidate 0 = the nominal pose
    np.testing.assert_allclose(r2.base @ g.candidates_in_base, g.candidates_world, atol=1e-12)
    top = next(g for g in global_actions(scene, 3) if g.name == "r2@t2-s1/top")
    assert top.num_candidates == 1

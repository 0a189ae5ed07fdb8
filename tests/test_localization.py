"""Localization: a simulated top-down depth camera over each table, bearings found with OpenCV."""

import numpy as np
import pytest

from jaxpne.core.inputs import write_output_text
from kinematics.cell.detections import detections_text, read_detections
from kinematics.cell.localization import DepthCamera, detect_bearings, layout_accuracy, localize, render_depth
from kinematics.cell.scene import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene()


def test_bearings_at_the_spots_are_found_within_3_mm(scene):
    b, table = scene.bearing, scene.tables["t1"]
    xy = np.array([table.spot_surface(k)[:2] for k in (1, 2, 5, 9)])  # neighbours 8 mm apart
    camera = DepthCamera(tuple(table.center[:2]))
    depth = render_depth(camera, xy, b.outer_diameter, b.inner_diameter, b.width, seed=3)
    assert (depth == 0).mean() > 0.01  # missing pixels are there
    found = detect_bearings(depth, camera, b.outer_diameter, b.width)
    assert len(found) == 4
    for seen in found:
        assert np.min(np.linalg.norm(xy - seen.xyz[:2], axis=1)) < 0.003
        assert abs(seen.radius_m - b.outer_diameter / 2) < 0.003
        assert abs(seen.xyz[2] - b.width / 2) < 0.001  # the height measured from the top face
        assert seen.axis[2] > np.cos(np.radians(1.0))  # lying flat, within 1 degree
    empty = render_depth(camera, np.zeros((0, 2)), b.outer_diameter, b.inner_diameter, b.width, seed=4)
    assert detect_bearings(empty, camera, b.outer_diameter, b.width) == []


def test_random_layouts(scene):
    errors, missed = layout_accuracy(scene, layouts=6, seed=1)
    assert missed == 0 and len(errors) == 24
    assert np.percentile(errors, 95) <= 0.003


@pytest.mark.slow
def test_100_random_layouts_with_1_mm_noise(scene):
    errors, missed = layout_accuracy(scene, layouts=100, seed=0)
    assert missed == 0 and len(errors) == 400
    assert np.percentile(errors, 95) <= 0.003


def test_localize_names_the_bearings_and_their_uncertainty_is_calibrated(scene):
    from jaxpne.problems.bearing import default_placement

    placement = default_placement(9)  # 9 bearings, neighbours on a table 8 mm apart at their spots
    per_axis = []
    for seed in range(3):
        loc = localize(scene, placement, seed=seed, jitter_m=0.003)
        assert loc.not_found == () and loc.unmatched == ()
        assert [d.bearing for d in loc.detections] == list(placement)
        for d in loc.detections:
            error = np.asarray(d.position) - loc.true_xyz[d.bearing]
            assert np.linalg.norm(error) < 0.003
            per_axis += list(np.abs(error[:2]) / d.sigma_m)
    # sigma_m is a 1-sigma per axis: about 68 % of the errors within it, 95 % within 2 sigma
    assert 0.5 < np.mean(np.array(per_axis) < 1.0) < 0.85
    assert np.mean(np.array(per_axis) < 2.0) > 0.85


def test_a_covered_bearing_is_not_detected(scene):
    from jaxpne.problems.bearing import default_placement

    loc = localize(scene, default_placement(4), seed=1, hidden=("be2",))
    assert loc.not_found == ("be2",) and [d.bearing for d in loc.detections] == ["be1", "be3", "be4"]


def test_detections_file(tmp_path, scene):
    from jaxpne.problems.bearing import default_placement

    path = tmp_path / "det.json"
    loc = localize(scene, default_placement(2), seed=0)
    write_output_text(path, detections_text(loc.detections, scene.name), "det")
    back = read_detections(path)
    assert [d.bearing for d in back.items] == ["be1", "be2"] and back.scene == scene.name
    for a, b in zip(back.items, loc.detections):
        np.testing.assert_allclose(a.position, b.position, atol=1e-6)
    path.write_text("{")
    with pytest.raises(ValueError, match="det.json:1"):
        read_detections(path)

"""Localization: a simulated top-down depth camera over each table, bearings found with OpenCV."""

import json

import numpy as np
import pytest

from kinematics.localization import (DepthCamera, Detection, detect_bearings, layout_accuracy, read_detections,
                                     render_depth, write_detections)
from kinematics.scene import load_scene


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
    for p, radius in found:
        assert np.min(np.linalg.norm(xy - p[:2], axis=1)) < 0.003
        assert abs(radius - b.outer_diameter / 2) < 0.003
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


def test_detections_file(tmp_path):
    path = tmp_path / "det.json"
    dets = [Detection("be1", (-0.65, -0.05, 0.0165), 0.0012)]
    write_detections(path, dets)
    assert read_detections(path) == dets
    path.write_text(json.dumps({"detections": [{"bearing": "be1", "xyz": [0, "nan", 0], "sigma_m": 0.001}]}))
    with pytest.raises(ValueError, match="det.json"):
        read_detections(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="det.json"):
        read_detections(path)

"""Bearing localization from a simulated top-down depth camera, detected with OpenCV.

* :func:`render_depth`: a pinhole depth camera looking straight down over a table, rendered from the
  scene geometry by casting one ray per pixel against the table top and every bearing's top face
  (a ring: outer minus inner diameter; the bore shows the table), then Gaussian depth noise and
  missing pixels (depth 0, as real depth cameras report them);
* :func:`detect_bearings`: height above the table from the depth image, a threshold at half the
  bearing width, OpenCV morphology to close the missing pixels, ``cv2.findContours`` for the outer
  rims, and ``cv2.fitEllipse`` on each rim's points (many points, so the fit averages the noise);
  the centre is back-projected onto the plane of the bearing tops;
* :class:`Detection` and :func:`write_detections` / :func:`read_detections`: the detections file
  (JSON: ``{"detections": [{"bearing", "xyz", "sigma_m"}]}``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class DepthCamera:
    """Looking straight down from ``height`` metres above the table top at ``centre[2]`` (x, y)."""

    centre: tuple[float, float]
    height: float = 0.9
    width_px: int = 480  # across the table
    height_px: int = 640  # along the table (the long side)
    fov_deg: float = 60.0  # across

    @property
    def focal_px(self) -> float:
        return self.width_px / 2 / math.tan(math.radians(self.fov_deg) / 2)

    def rays(self) -> np.ndarray:
        """``[H, W, 2]``: per pixel, the (x, y) offset per metre of depth (image x = world x, image y = -world y)."""
        u = np.arange(self.width_px) + 0.5 - self.width_px / 2
        v = np.arange(self.height_px) + 0.5 - self.height_px / 2
        uu, vv = np.meshgrid(u, v)
        return np.stack([uu / self.focal_px, -vv / self.focal_px], axis=-1)


@dataclass(frozen=True)
class Detection:
    bearing: str
    xyz: tuple[float, float, float]  # bearing centre, world frame
    sigma_m: float  # position uncertainty (1 sigma)


def render_depth(camera: DepthCamera, bearings_xy: np.ndarray, outer_d: float, inner_d: float, width: float,
                 noise_m: float = 0.001, missing: float = 0.02, seed: int = 0) -> np.ndarray:
    """``float32[H, W]`` depth (m along the optical axis; 0 = missing) of bearings lying on the table."""
    rays = camera.rays()
    depth = np.full(rays.shape[:2], camera.height)  # the table top
    top = camera.height - width  # plane of the bearing tops
    hit_xy = np.asarray(camera.centre) + rays * top
    for xy in np.asarray(bearings_xy, dtype=np.float64).reshape(-1, 2):
        r = np.linalg.norm(hit_xy - xy, axis=-1)
        depth[(r <= outer_d / 2) & (r >= inner_d / 2)] = top
    rng = np.random.default_rng(seed)
    depth = depth + rng.normal(0.0, noise_m, depth.shape)
    depth[rng.random(depth.shape) < missing] = 0.0
    return depth.astype(np.float32)


def detect_bearings(depth: np.ndarray, camera: DepthCamera, outer_d: float, width: float,
                    min_fill: float = 0.5) -> list[tuple[np.ndarray, float]]:
    """``[(xyz[3], radius_m)]`` of the bearings seen in ``depth``, in image order."""
    import cv2

    valid = depth > 0
    height = np.where(valid, camera.height - depth, 0.0)
    mask = ((height > width / 2) & valid).astype(np.uint8)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)  # fill the missing pixels (and the bore)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    top = camera.height - width
    radius_px = outer_d / 2 / top * camera.focal_px
    out = []
    for contour in contours:
        if len(contour) < 5 or cv2.contourArea(contour) < min_fill * math.pi * radius_px ** 2:
            continue
        (cx, cy), (a, b), _ = cv2.fitEllipse(contour)
        x = camera.centre[0] + (cx - camera.width_px / 2) / camera.focal_px * top
        y = camera.centre[1] - (cy - camera.height_px / 2) / camera.focal_px * top
        out.append((np.array([x, y, width / 2]), (a + b) / 4 / camera.focal_px * top))
    return out


def match(detected: list[np.ndarray], expected: dict[str, np.ndarray], gate_m: float) -> tuple[dict, list[str]]:
    """Detections to names by nearest expected position (greedy, closest pairs first, within ``gate_m``):
    ``({name: xyz}, [names not seen])``."""
    pairs = sorted((float(np.linalg.norm(d[:2] - e[:2])), i, name)
                   for i, d in enumerate(detected) for name, e in expected.items())
    found, used = {}, set()
    for dist, i, name in pairs:
        if dist <= gate_m and name not in found and i not in used:
            found[name] = detected[i]
            used.add(i)
    return found, [n for n in expected if n not in found]


def write_detections(path, detections: list[Detection]) -> None:
    Path(path).write_text(json.dumps({"detections": [
        {"bearing": d.bearing, "xyz": list(map(float, d.xyz)), "sigma_m": float(d.sigma_m)} for d in detections]}, indent=1))


def read_detections(path) -> list[Detection]:
    """The detections file; ``ValueError`` naming the file and entry for anything malformed."""
    try:
        data = json.loads(Path(path).read_text())
        items = data["detections"]
        out = []
        for k, d in enumerate(items):
            xyz = tuple(float(v) for v in d["xyz"])
            sigma = float(d["sigma_m"])
            if len(xyz) != 3 or not all(map(math.isfinite, (*xyz, sigma))) or sigma < 0 or not isinstance(d["bearing"], str):
                raise ValueError(f"detection {k}: bad bearing, xyz or sigma_m")
            out.append(Detection(d["bearing"], xyz, sigma))
    except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
        raise ValueError(f"detections file {path}: {err}") from None
    return out


def random_layout(table, bearing, count: int, rng, gap_m: float = 0.008) -> np.ndarray:
    """``[count, 2]`` bearing centres at random on ``table``'s top, at least ``gap_m`` apart (the cell's spot gap)."""
    half = np.asarray(table.size[:2]) / 2 - bearing.outer_diameter / 2
    out: list[np.ndarray] = []
    while len(out) < count:
        p = np.asarray(table.center[:2]) + rng.uniform(-1.0, 1.0, 2) * half
        if all(np.linalg.norm(p - q) >= bearing.outer_diameter + gap_m for q in out):
            out.append(p)
    return np.array(out)


def layout_accuracy(scene, layouts: int = 100, per_table: int = 4, noise_m: float = 0.001, seed: int = 0):
    """Position errors (m) of every detected bearing over random layouts (tables in turn), and the
    number of bearings not detected."""
    rng = np.random.default_rng(seed)
    b, tables = scene.bearing, list(scene.tables.values())
    errors, missed = [], 0
    for k in range(layouts):
        table = tables[k % len(tables)]
        xy = random_layout(table, b, per_table, rng)
        camera = DepthCamera(tuple(table.center[:2]))
        depth = render_depth(camera, xy, b.outer_diameter, b.inner_diameter, b.width, noise_m=noise_m, seed=seed + k)
        found, miss = match([p for p, _ in detect_bearings(depth, camera, b.outer_diameter, b.width)],
                            {str(i): np.array([*p, b.width / 2]) for i, p in enumerate(xy)}, gate_m=b.outer_diameter / 2)
        missed += len(miss)
        errors += [float(np.linalg.norm(found[i][:2] - xy[int(i)])) for i in found]
    return np.array(errors), missed

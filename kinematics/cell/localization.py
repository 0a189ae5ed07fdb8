"""Bearing localization from a simulated top-down depth camera, detected with OpenCV.

* :func:`render_depth`: a pinhole depth camera looking straight down over a table, rendered from the
  scene geometry by casting one ray per pixel against the table top and every bearing's top face
  (a ring: outer minus inner diameter; the bore shows the table), then Gaussian depth noise and
  missing pixels (depth 0, as real depth cameras report them);
* :func:`detect_bearings`: height above the table from the depth image, a threshold at half the
  bearing width, OpenCV morphology to close the missing pixels, ``cv2.findContours`` for the outer
  rims, and ``cv2.fitEllipse`` on each rim's points (many points, so the fit averages the noise);
  the centre is back-projected onto the plane of the bearing tops; the height and the axis come from
  a least-squares plane through the top face's measured points, the uncertainties from the residuals;
* :func:`localize`: a camera over each table of the scene, bearings of a problem's placement lying
  near their spots; the detections are named by the nearest spot (:func:`match`) and come back as
  :class:`kinematics.cell.detections.Detection` (the detections file, :mod:`kinematics.cell.detections`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DepthCamera:
    """Looking straight down from ``height`` metres above the table top at ``centre[2]`` (x, y)."""

    centre: tuple[float, float]
    top_z: float = 0.0  # world z of the table top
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
class SeenBearing:
    """One bearing found in a depth image: centre ``xyz[3]`` (world), rim radius, top-face ``axis[3]``,
    1-sigma uncertainties of the centre (m) and of the axis direction (rad)."""

    xyz: np.ndarray
    radius_m: float
    axis: np.ndarray
    sigma_m: float
    sigma_axis_rad: float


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
                    min_fill: float = 0.5, inner_d: float | None = None) -> list[SeenBearing]:
    """The bearings seen in ``depth``, in image order."""
    import cv2

    valid = depth > 0
    height = np.where(valid, camera.height - depth, 0.0)
    top_face = (height > width / 2) & valid
    mask = top_face.astype(np.uint8)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    # fill the missing pixels only: a closing of the whole mask would also bridge a narrow gap of
    # measured table between two neighbours and merge them into one blob
    mask = np.where(valid, mask, cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)).astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    top = camera.height - width
    metres_per_px = top / camera.focal_px
    radius_px = outer_d / 2 / metres_per_px
    inner_px = (inner_d if inner_d is not None else 0.0) / 2 / metres_per_px
    rays = camera.rays()
    vv, uu = np.indices(depth.shape)
    out = []
    for contour in contours:
        if len(contour) < 5 or cv2.contourArea(contour) < min_fill * math.pi * radius_px ** 2:
            continue
        (cx, cy), (a, b), _ = cv2.fitEllipse(contour)
        # contour points are pixel indices; pixel i's centre lies at i + 0.5 in the image (see rays)
        cu, cv_ = cx + 0.5 - camera.width_px / 2, cy + 0.5 - camera.height_px / 2
        x = camera.centre[0] + cu * metres_per_px
        y = camera.centre[1] - cv_ * metres_per_px
        rim = contour[:, 0, :].astype(np.float64)
        radial = np.linalg.norm(rim - (cx, cy), axis=1)
        # centre of a circle fitted to N rim points with radial scatter s: about s * sqrt(2 / N) per
        # axis; the rim is pixel-quantised, so the scatter is at least a pixel's 1/sqrt(12)
        scatter = max(float(radial.std()), 1 / math.sqrt(12))
        sigma_m = scatter * math.sqrt(2.0 / len(rim)) * metres_per_px  # per axis in the table plane
        # the top face: measured pixels of the ring well inside the rim, as world points
        r = np.hypot(uu - cx, vv - cy)
        ring = top_face & (r < radius_px - 2) & (r > inner_px + 2)
        if ring.sum() < 10:  # too little of the top face measured for its height and tilt
            continue
        d = depth[ring].astype(np.float64)
        px, py = camera.centre[0] + rays[ring][:, 0] * d, camera.centre[1] + rays[ring][:, 1] * d
        pz = camera.top_z + camera.height - d
        design = np.stack([px - px.mean(), py - py.mean(), np.ones_like(px)], axis=1)
        coef, *_ = np.linalg.lstsq(design, pz, rcond=None)
        resid = pz - design @ coef
        dof = max(len(pz) - 3, 1)
        cov = float(resid @ resid) / dof * np.linalg.inv(design.T @ design)
        axis = np.array([-coef[0], -coef[1], 1.0])
        axis /= np.linalg.norm(axis)
        centre_z = coef[2] + coef[0] * (x - px.mean()) + coef[1] * (y - py.mean()) - width / 2
        out.append(SeenBearing(np.array([x, y, centre_z]), (a + b) / 4 * metres_per_px, axis, sigma_m,
                               math.sqrt(cov[0, 0] + cov[1, 1])))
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
        found, miss = match([s.xyz for s in detect_bearings(depth, camera, b.outer_diameter, b.width)],
                            {str(i): np.array([*p, b.width / 2]) for i, p in enumerate(xy)}, gate_m=b.outer_diameter / 2)
        missed += len(miss)
        errors += [float(np.linalg.norm(found[i][:2] - xy[int(i)])) for i in found]
    return np.array(errors), missed


@dataclass(frozen=True)
class Localization:
    """What :func:`localize` found: ``detections`` (named by their spots), the ``true_xyz`` of each
    simulated bearing, the bearings ``not_found`` near their spots, and ``unmatched`` detections
    (``(table, xyz)``: a bearing seen where the problem has none)."""

    detections: tuple
    true_xyz: dict
    not_found: tuple[str, ...]
    unmatched: tuple


def localize(scene, placement: dict[str, str], seed: int = 0, jitter_m: float = 0.005, noise_m: float = 0.001,
             missing: float = 0.02, hidden: tuple[str, ...] = (), min_gap_m: float = 0.004) -> Localization:
    """Simulate the bearings of ``placement`` (bearing -> spot) lying near their spots, each moved by
    up to ``jitter_m`` in a random direction (seeded; at least ``min_gap_m`` apart, two pixels of
    table between neighbours), image every table with a :class:`DepthCamera`
    over its centre and detect them. ``hidden`` bearings lie there but are covered (their pixels
    missing). Detections are named by the nearest nominal spot of the placement within half the
    spot spacing."""
    from kinematics.cell.detections import Detection, table_of_spot

    rng = np.random.default_rng(seed)
    b, nominal = scene.bearing, scene.places(max(_spot_index(scene, s) for s in placement.values()))
    true_xyz = {}
    for bearing, spot in placement.items():
        for _ in range(10_000):  # uniform in the disc of radius jitter_m, clear of the ones placed
            angle, radius = rng.uniform(0.0, 2 * math.pi), jitter_m * math.sqrt(rng.uniform())
            p = nominal[spot].position + radius * np.array([math.cos(angle), math.sin(angle), 0.0])
            if all(np.linalg.norm(p[:2] - q[:2]) >= b.outer_diameter + min_gap_m for q in true_xyz.values()):
                break
        else:
            raise ValueError(f"cannot place {bearing} within {jitter_m} m of {spot}, {min_gap_m} m clear of the others")
        true_xyz[bearing] = p
    detections, not_found, unmatched = [], [], []
    for k, table in enumerate(scene.tables.values()):
        here = [be for be, spot in placement.items() if table_of_spot(scene, spot) is table]
        if not here:
            continue
        top = float(table.center[2] + table.size[2] / 2)
        camera = DepthCamera(tuple(table.center[:2]), top_z=top)
        xy = np.array([true_xyz[be][:2] for be in here])
        depth = render_depth(camera, xy, b.outer_diameter, b.inner_diameter, b.width, noise_m=noise_m,
                             missing=missing, seed=seed * 1_000 + k)
        for be in hidden:
            if be in here:  # something covers it: no depth there
                hit_xy = np.asarray(camera.centre) + camera.rays() * camera.height
                depth[np.linalg.norm(hit_xy - true_xyz[be][:2], axis=-1) <= b.outer_diameter / 2 + 0.002] = 0.0
        seen = detect_bearings(depth, camera, b.outer_diameter, b.width, inner_d=b.inner_diameter)
        gate = float(np.linalg.norm(table.spacing)) / 2
        found, miss = match([s.xyz for s in seen], {be: nominal[placement[be]].position for be in here}, gate)
        by_xyz = {id(s.xyz): s for s in seen}
        for be in here:
            if be in found:
                s = by_xyz[id(found[be])]
                detections.append(Detection(be, tuple(map(float, s.xyz)), tuple(map(float, s.axis)), s.sigma_m,
                                            s.sigma_axis_rad))
        not_found += miss
        used = {id(v) for v in found.values()}
        unmatched += [(table.name, s.xyz) for s in seen if id(s.xyz) not in used]
    order = list(placement)
    detections.sort(key=lambda d: order.index(d.bearing))
    return Localization(tuple(detections), true_xyz, tuple(not_found), tuple(unmatched))


def _spot_index(scene, spot: str) -> int:
    """``k`` of the table spot named ``spot`` (1 for anything else)."""
    from kinematics.cell.scene import max_bearings

    return next((k for t in scene.tables.values() for k in range(1, max_bearings(scene) + 1)
                 if t.spot_name(k) == spot), 1)


def look(scene, bearings_xyz: dict, seed: int = 0, noise_m: float = 0.001, missing: float = 0.02) -> list[tuple[str, SeenBearing]]:
    """What the cameras over the tables see now: ``bearings_xyz`` (bearing -> true centre ``xyz[3]`` of
    each bearing lying somewhere) rendered by a :class:`DepthCamera` over every table (a bearing is in
    a table's image when its centre lies over the table's top) and detected: ``[(table, SeenBearing)]``,
    unnamed (the caller names them, e.g. by the bearings it expects, :func:`match`). Used by the
    closed loop to re-localize after a bearing moved where nobody put it."""
    b, out = scene.bearing, []
    for k, table in enumerate(scene.tables.values()):
        half = np.asarray(table.size[:2]) / 2
        xy = [np.asarray(p, dtype=np.float64)[:2] for p in bearings_xyz.values()
              if np.all(np.abs(np.asarray(p, dtype=np.float64)[:2] - table.center[:2]) <= half)]
        if not xy:
            continue
        top = float(table.center[2] + table.size[2] / 2)
        camera = DepthCamera(tuple(table.center[:2]), top_z=top)
        depth = render_depth(camera, np.array(xy), b.outer_diameter, b.inner_diameter, b.width, noise_m=noise_m,
                             missing=missing, seed=seed * 1_000 + k)
        out += [(table.name, s) for s in detect_bearings(depth, camera, b.outer_diameter, b.width, inner_d=b.inner_diameter)]
    return out

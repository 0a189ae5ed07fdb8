"""The detections file (bearing poses measured by a camera) and the scene built from it.

Format (JSON, ``"format": "jaxpne-detections-1"``; ``docs/motion.md``, section Localization)::

    {"format": "jaxpne-detections-1", "scene": "bearing-cell", "frame": "world",
     "meta": {...},                                    # optional, free (how it was measured)
     "detections": [{"bearing": "be1", "position": [x, y, z], "axis": [ax, ay, az],
                     "sigma_m": 0.0004, "sigma_axis_rad": 0.002}, ...]}

``position``: the bearing centre (m, world frame); ``axis``: the unit normal of its top face (the
orientation: a bearing is symmetric about its axis, so the spin about it is neither observable nor
needed); ``sigma_m`` / ``sigma_axis_rad``: 1-sigma uncertainty of the position and of the axis
direction. :func:`parse_detections` checks every key, type and value and raises
:class:`DetectionsError` naming the file, the line and the field (``detections[1].position[2]``).

:func:`apply_detections` turns the detections into a scene (:meth:`kinematics.cell.scene.Scene.with_spot_poses`):
each bearing of the problem's placement must be detected once, resting flat on the table of its spot
and clear of the other bearings; then the spot's place is the measured pose, so global actions, IK,
collision and motion follow it. :func:`unreachable_bearings` names the bearings whose measured pose
no robot reaches with any grasp.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from json import decoder as json_decoder
from json import scanner as json_scanner
from pathlib import Path

import numpy as np

FORMAT = "jaxpne-detections-1"
TOP_KEYS = {"format", "scene", "frame", "meta", "detections"}
ENTRY_KEYS = {"bearing", "position", "axis", "sigma_m", "sigma_axis_rad"}
# A bearing resting on a table lies flat on its top: the detector measures the height to ~0.1 mm and
# the tilt to ~0.1 deg, so a centre more than 5 mm off the resting height or an axis more than 10 deg
# off vertical is a bearing on something else (another bearing, the table edge), not one to pick here.
REST_HEIGHT_TOL_M = 0.005
REST_TILT_TOL_DEG = 10.0


class DetectionsError(ValueError):
    """A detections file that cannot be used, or one that does not fit the problem: names the file,
    the line where known and the field or bearing."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None):
        self.file, self.line, self.detail = file, line, message
        where = (file or "<detections>") + (f":{line}" if line is not None else "")
        super().__init__(f"{where}: {message}")


@dataclass(frozen=True)
class Detection:
    bearing: str
    position: tuple[float, float, float]  # bearing centre, world frame (m)
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)  # unit top-face normal
    sigma_m: float = 0.0  # position uncertainty (1 sigma, m)
    sigma_axis_rad: float = 0.0  # axis direction uncertainty (1 sigma, rad)
    line: int | None = field(default=None, compare=False)  # where it is in its file (for messages)


@dataclass(frozen=True)
class Detections:
    items: tuple[Detection, ...]
    source: str = "<detections>"
    scene: str | None = None  # the scene the file says it was measured in
    digest: str = ""  # sha256 of the file's text: tells scenes from different files apart


# --- reading, with the line of every object --------------------------------------------------------
class _Duplicate(Exception):
    def __init__(self, key):
        self.key = key


def _pairs(pairs):
    out = {}
    for key, value in pairs:
        if key in out:
            raise _Duplicate(key)
        out[key] = value
    return out


def _refuse_constant(name):
    raise ValueError(f"{name} is not a number (JSON has no NaN or Infinity)")


class _LineDecoder(json.JSONDecoder):
    """A JSON decoder that records where every object starts and ends (``spans[id(obj)]``)."""

    def __init__(self, text: str, source: str):
        super().__init__(object_pairs_hook=_pairs, parse_constant=_refuse_constant)
        self.text, self.source, self.spans = text, source, {}
        self.parse_object = self._parse_object
        self.scan_once = json_scanner.py_make_scanner(self)

    def line_at(self, index: int) -> int:
        return self.text.count("\n", 0, index) + 1

    def _parse_object(self, s_and_end, *args, **kwargs):
        start = s_and_end[1] - 1
        try:
            obj, end = json_decoder.JSONObject(s_and_end, *args, **kwargs)
        except _Duplicate as dup:
            hits = [m.start() for m in re.finditer(rf'"{re.escape(dup.key)}"\s*:', self.text[start:])]
            line = self.line_at(start + hits[1]) if len(hits) > 1 else self.line_at(start)
            raise DetectionsError(f"key {dup.key!r} given twice in one object", self.source, line) from None
        self.spans[id(obj)] = (start, end)
        return obj, end

    def line_of(self, obj: dict, key: str | None = None) -> int | None:
        """The line of ``obj``'s ``key`` (or of the object itself)."""
        if id(obj) not in self.spans:
            return None
        start, end = self.spans[id(obj)]
        if key is not None:
            m = re.search(rf'"{re.escape(key)}"\s*:', self.text[start:end])
            if m:
                return self.line_at(start + m.start())
        return self.line_at(start)


def _number(value, what: str, fail, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(f"{what} must be a number, got {value!r}")
    if not math.isfinite(value):
        fail(f"{what} must be a finite number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        fail(f"{what} must be from {lo:g} to {hi:g}, got {value!r}")
    return float(value)


def _vector(value, what: str, fail) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        fail(f"{what} must be a list of 3 numbers, got {value!r}")
    return tuple(_number(v, f"{what}[{i}]", fail) for i, v in enumerate(value))


def parse_detections(text: str, source: str = "<detections>") -> Detections:
    """A detections file's text -> :class:`Detections`; :class:`DetectionsError` for anything wrong."""
    dec = _LineDecoder(text, source)
    if not text.strip():
        raise DetectionsError("the detections file is empty", source)
    try:
        data = dec.decode(text)
    except json.JSONDecodeError as err:
        raise DetectionsError(f"invalid JSON: {err.msg} (column {err.colno})", source, err.lineno) from None
    except ValueError as err:  # NaN / Infinity (DetectionsError for a duplicate key passes through)
        if isinstance(err, DetectionsError):
            raise
        token = re.search(r"\b(NaN|-?Infinity)\b", text)
        raise DetectionsError(f"invalid JSON: {err}", source, dec.line_at(token.start()) if token else None) from None

    def fail_at(obj, key):
        def fail(message):
            raise DetectionsError(message, source, dec.line_of(obj, key))
        return fail

    if not isinstance(data, dict):
        raise DetectionsError(f"must be a JSON object with \"format\" and \"detections\", got {type(data).__name__}",
                              source, 1)
    for key in data:
        if key not in TOP_KEYS:
            fail_at(data, key)(f"unknown key {key!r} (known: {', '.join(sorted(TOP_KEYS))})")
    if data.get("format") != FORMAT:
        fail_at(data, "format")(f"\"format\" must be \"{FORMAT}\", got {data.get('format')!r}")
    if data.get("frame", "world") != "world":
        fail_at(data, "frame")(f"\"frame\" must be \"world\" (positions in the world frame), got {data['frame']!r}")
    scene = data.get("scene")
    if scene is not None and not isinstance(scene, str):
        fail_at(data, "scene")(f"\"scene\" must be a scene name (string), got {scene!r}")
    if "meta" in data and not isinstance(data["meta"], dict):
        fail_at(data, "meta")(f"\"meta\" must be an object, got {data['meta']!r}")
    items = data.get("detections")
    if not isinstance(items, list):
        fail_at(data, "detections")(f"\"detections\" must be a list of objects, got {items!r}")
    out, seen = [], {}
    for k, d in enumerate(items):
        what = f"detections[{k}]"
        if not isinstance(d, dict):
            fail_at(data, "detections")(f"{what} must be an object, got {d!r}")
        for key in d:
            if key not in ENTRY_KEYS:
                fail_at(d, key)(f"{what}: unknown key {key!r} (known: {', '.join(sorted(ENTRY_KEYS))})")
        for key in ("bearing", "position", "axis", "sigma_m"):
            if key not in d:
                fail_at(d, None)(f"{what} lacks the key {key!r}")
        bearing = d["bearing"]
        if not isinstance(bearing, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", bearing):
            fail_at(d, "bearing")(f"{what}.bearing must be a bearing name (e.g. \"be1\"), got {bearing!r}")
        bearing = bearing.lower()  # PDDL names are case-insensitive
        if bearing in seen:
            fail_at(d, "bearing")(f"{what}: bearing {bearing} is detected twice (also at line {seen[bearing]})")
        seen[bearing] = dec.line_of(d, "bearing")
        position = _vector(d["position"], f"{what}.position", fail_at(d, "position"))
        axis = _vector(d["axis"], f"{what}.axis", fail_at(d, "axis"))
        norm = float(np.linalg.norm(axis))
        if abs(norm - 1.0) > 0.01:
            fail_at(d, "axis")(f"{what}.axis must be a unit vector, its length is {norm:.4g}")
        sigma = _number(d["sigma_m"], f"{what}.sigma_m", fail_at(d, "sigma_m"), 0.0, 1.0)
        sigma_axis = _number(d.get("sigma_axis_rad", 0.0), f"{what}.sigma_axis_rad", fail_at(d, "sigma_axis_rad"),
                             0.0, math.pi)
        out.append(Detection(bearing, position, tuple(a / norm for a in axis), sigma, sigma_axis, dec.line_of(d)))
    return Detections(tuple(out), source, scene, hashlib.sha256(text.encode("utf-8")).hexdigest())


def read_detections(path) -> Detections:
    """Read and check a detections file (:class:`DetectionsError` naming the file for any problem)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise DetectionsError(f"cannot read the detections file: {err}", str(path)) from None
    return parse_detections(text.removeprefix("\ufeff"), str(path))


def detections_text(detections, scene: str | None = None, meta: dict | None = None) -> str:
    """The file's text for ``detections`` (one entry per line, so an error's line names the bearing)."""
    lines = [f'{{"format": "{FORMAT}",']
    if scene is not None:
        lines.append(f' "scene": {json.dumps(scene)},')
    lines.append(' "frame": "world",')
    if meta:
        lines.append(f' "meta": {json.dumps(meta)},')
    entries = [json.dumps({"bearing": d.bearing, "position": [round(float(v), 6) for v in d.position],
                           "axis": [round(float(v), 6) for v in d.axis], "sigma_m": round(float(d.sigma_m), 7),
                           "sigma_axis_rad": round(float(d.sigma_axis_rad), 6)}) for d in detections]
    lines.append(' "detections": [' + ("\n  " + ",\n  ".join(entries) + "\n " if entries else "") + "]}")
    return "\n".join(lines) + "\n"


# --- the scene from the detections ------------------------------------------------------------------
def table_of_spot(scene, spot: str):
    """The table whose spot ``spot`` is (``None`` if none)."""
    from kinematics.cell.scene import max_bearings

    count = max_bearings(scene)
    return next((t for t in scene.tables.values() if any(t.spot_name(k) == spot for k in range(1, count + 1))), None)


def apply_detections(scene, detections: Detections, placement: dict[str, str]):
    """``scene`` with each placed bearing's spot at its detected pose (:meth:`Scene.with_spot_poses`).

    ``placement``: bearing -> the spot the problem puts it on. :class:`DetectionsError` names the
    bearing for one of the problem not detected, one detected that the problem does not name, one not
    resting flat on its spot's table or off it, and two that overlap.
    """
    from kinematics.cell.scene import Place

    src = detections.source
    if detections.scene is not None and detections.scene != scene.name:
        raise DetectionsError(f"measured in scene {detections.scene!r}, the scene here is {scene.name!r}", src)
    placement = {b.lower(): s for b, s in placement.items()}
    by_bearing = {d.bearing: d for d in detections.items}
    for d in detections.items:
        if d.bearing not in placement:
            raise DetectionsError(f"bearing {d.bearing} is detected but the problem has no bearing {d.bearing} "
                                  f"(its bearings: {', '.join(sorted(placement))})", src, d.line)
    missing = [b for b in placement if b not in by_bearing]
    if missing:
        raise DetectionsError("not detected: " + ", ".join(f"{b} (on {placement[b]} in the problem)" for b in missing)
                              + "; every bearing of the problem needs a detection", src)
    b, poses = scene.bearing, {}
    for bearing, spot in placement.items():
        d, table = by_bearing[bearing], table_of_spot(scene, spot)
        if table is None:
            raise DetectionsError(f"bearing {bearing} starts on {spot!r}, not a table spot of scene {scene.name}",
                                  src, d.line)
        p, axis = np.asarray(d.position), np.asarray(d.axis)
        half, top = np.asarray(table.size[:2]) / 2, table.center[2] + table.size[2] / 2
        off = np.abs(p[:2] - table.center[:2]) - half
        if np.any(off > 0):
            raise DetectionsError(f"bearing {bearing} at ({p[0]:.3f}, {p[1]:.3f}) is off table {table.name} (its top "
                                  f"spans x {table.center[0] - half[0]:.3f} .. {table.center[0] + half[0]:.3f}, "
                                  f"y {table.center[1] - half[1]:.3f} .. {table.center[1] + half[1]:.3f})", src, d.line)
        tilt = math.degrees(math.acos(min(1.0, abs(float(axis[2])))))
        if abs(p[2] - (top + b.width / 2)) > REST_HEIGHT_TOL_M or tilt > REST_TILT_TOL_DEG or axis[2] < 0:
            raise DetectionsError(f"bearing {bearing} is not lying flat on table {table.name}: centre z {p[2]:.4f} m "
                                  f"(resting: {top + b.width / 2:.4f} +- {REST_HEIGHT_TOL_M}), axis {tilt:.1f} deg "
                                  f"off vertical (at most {REST_TILT_TOL_DEG:g}, facing up)", src, d.line)
        poses[spot] = Place(spot, p.astype(np.float64), axis.astype(np.float64))
    names = list(placement)
    for i, b1 in enumerate(names):
        for b2 in names[i + 1:]:
            gap = float(np.linalg.norm(poses[placement[b1]].position[:2] - poses[placement[b2]].position[:2]))
            if gap < b.outer_diameter:
                raise DetectionsError(f"bearings {b1} and {b2} overlap: centres {gap * 1e3:.1f} mm apart, a bearing "
                                      f"is {b.outer_diameter * 1e3:.0f} mm across", src, by_bearing[b2].line)
    return scene.with_spot_poses(poses, detections.digest)


def unreachable_bearings(scene, placement: dict[str, str], table, global_actions) -> dict[str, list[str]]:
    """Bearing -> its spot's global actions, for each bearing that no robot reaches at its (detected)
    pose with any grasp: every global action at its spot is IK-infeasible in ``table``."""
    feasible = dict(zip(table.names, np.asarray(table.feasible, dtype=bool)))
    out = {}
    for bearing, spot in placement.items():
        at_spot = [ga.name for ga in global_actions if ga.place == spot]
        if not any(feasible[name] for name in at_spot):
            out[bearing] = at_spot
    return out

"""The work cell: robot bases, grippers and grasp frames, tables with spots, cameras, other places.

Read from TOML (stdlib :mod:`tomllib`); the default cell ships as ``kinematics/data/bearing_cell.toml``
and is documented in ``docs/kinematics.md``. Units: metres and radians; poses are ``xyz`` plus URDF
``rpy`` (fixed x-y-z), all in the world frame unless said otherwise.

A *place* is where the bearing is when a robot reaches it: its centre and its axis (the direction
its top face looks). The scene file names every place like the PDDL object it stands for: spots by
each table's ``spot_names`` pattern (``"t1-s{k}"`` in the shipped cell, the names of
:mod:`jaxpne.problems.bearing`), camera faces ``cam1:top``, and the fixed places ``handover``, ``hi`` (human
inspection), ``conveyor``. Nothing here knows a domain's naming rule: it is data.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from kinematics.model import transforms as tf
from kinematics.cell.scene_checks import (SceneError, as_string, as_table, box_size, fail, finite_number, number_list,
                                     known_keys, name_pairs, positive_number, read_scene_bytes, require,
                                     section_entries, unit_vector, vector)
from kinematics.cell.scene_robots import ROBOT_KEYS, robot_model
from kinematics.model import ur3e
from kinematics.model.urdf_robot import RobotModel
from kinematics.model.ur3e import Primitive

DEFAULT_SCENE = "bearing_cell.toml"
UP = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Bearing:
    outer_diameter: float
    inner_diameter: float
    width: float


@dataclass(frozen=True)
class Gripper:
    """``tool0_to_grasp[grasp]``: ``[4, 4]`` tool0 -> grasp frame (which meets the bearing's grasp site)."""

    name: str
    tool0_to_grasp: dict[str, np.ndarray]
    geometry: tuple[Primitive, ...] = ()  # in the tool0 frame, for drawing

    @property
    def grasps(self) -> tuple[str, ...]:
        return tuple(self.tool0_to_grasp)


@dataclass(frozen=True)
class Robot:
    """A robot of the cell: its arm (``model``, read from a URDF), where its base stands, its gripper.

    ``allowed_collisions``: link pairs (of this arm, or a link and ``"gripper"``) never checked
    against each other, on top of the URDF's adjacent links (``model.adjacent``).
    """

    name: str
    base: np.ndarray  # [4, 4] base_link in world
    gripper: Gripper
    model: RobotModel = field(default_factory=ur3e.model)
    allowed_collisions: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class Place:
    """Bearing centre ``position[3]`` and unit ``axis[3]`` (top face normal), world frame."""

    name: str
    position: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class Table:
    """Spot ``k`` (1-based) lies at ``first_spot + (k - 1) * spacing`` on the surface (bearing axis up)."""

    name: str
    first_spot: np.ndarray
    spacing: np.ndarray
    size: tuple[float, float, float]  # box for drawing, centred below the spot row
    center: np.ndarray
    spot_names: str  # the scene file's name pattern, e.g. ``"t1-s{k}"`` (``{k}``: the 1-based spot index)

    def spot_name(self, k: int) -> str:
        return self.spot_names.format(k=k)

    def spot_surface(self, k: int) -> np.ndarray:
        return self.first_spot + (k - 1) * self.spacing


@dataclass(frozen=True)
class Camera:
    name: str
    pose: np.ndarray  # [4, 4] camera frame (z = viewing direction) in world, for drawing
    present: dict[str, Place]  # face -> where the bearing is held to show that face


DEFAULT_SIDE_YAW_DEG = (0.0, 60.0, -60.0, 120.0, -120.0, 180.0)


@dataclass(frozen=True, eq=False)
class GraspSearch:
    """Candidate spins of the grasp site about the bearing axis, per grasp, in degrees.

    ``yaw_deg[grasp]``: offsets from the nominal approach (0 = from the robot's shoulder side, see
    :func:`kinematics.cell.global_actions.grasp_site`), tried in this order; a grasp not listed has the
    one candidate 0. Defaults: side = 0, +-60, +-120, 180 (60 degree steps round the axis); top = 0
    (a spin about the tool axis is wrist 3 alone, so further top candidates add nothing).
    """

    yaw_deg: dict[str, tuple[float, ...]] = field(
        default_factory=lambda: {"top": (0.0,), "side": DEFAULT_SIDE_YAW_DEG})

    def yaws(self, grasp: str) -> tuple[float, ...]:
        return self.yaw_deg.get(grasp, (0.0,))


@dataclass(frozen=True)
class ActionNeed:
    """One global action a schema needs: ``robot`` and ``place`` may name parameters (``"?r"``)."""

    robot: str
    place: str
    grasp: str


@dataclass(frozen=True)
class ActionSpec:
    params: tuple[str, ...]
    needs: tuple[ActionNeed, ...]


@dataclass(frozen=True, eq=False)
class Scene:
    name: str
    bearing: Bearing
    robots: dict[str, Robot]
    tables: dict[str, Table]
    cameras: dict[str, Camera]
    fixed_places: dict[str, Place]  # handover, hi, conveyor, ...
    surfaces: dict[str, tuple[np.ndarray, tuple[float, float, float]]]  # name -> (box centre, size), drawing
    action_specs: dict[str, ActionSpec]
    content_hash: str
    source: str = field(default="")
    grasp_search: GraspSearch = field(default_factory=GraspSearch)
    # spot -> measured pose of the bearing lying there (detections, :meth:`with_spot_poses`); every
    # user of :meth:`places` (global actions, IK, collision, motion, playback) then sees that pose
    spot_poses: dict[str, Place] = field(default_factory=dict)

    def with_spot_poses(self, poses: dict[str, Place], tag: str) -> Scene:
        """This scene with the bearings on the spots of ``poses`` at those poses instead of the nominal
        spot poses. ``tag`` (e.g. a hash of the detections) goes into ``content_hash``, so caches keyed
        on the scene tell the two apart. Raises ``ValueError`` for a name that is not a table spot."""
        spots = {t.spot_name(k) for t in self.tables.values() for k in range(1, max_bearings(self) + 1)}
        unknown = sorted(set(poses) - spots)
        if unknown:
            raise ValueError(f"scene {self.name}: {', '.join(unknown)} not a table spot")
        digest = hashlib.sha256(f"{self.content_hash}|{tag}".encode()).hexdigest()
        return replace(self, spot_poses={**self.spot_poses, **poses}, content_hash=digest)

    def places(self, num_bearings: int) -> dict[str, Place]:
        """All places for ``num_bearings`` spots per table, in a fixed order."""
        out: dict[str, Place] = {}
        lift = np.array([0.0, 0.0, self.bearing.width / 2])  # centre of a bearing lying on a surface
        for table in self.tables.values():
            for k in range(1, num_bearings + 1):
                name = table.spot_name(k)
                out[name] = (self.spot_poses[name] if name in self.spot_poses
                             else Place(name, table.spot_surface(k) + lift, np.array(UP)))
        for cam in self.cameras.values():
            for face, place in cam.present.items():
                out[place.name] = place
        out.update(self.fixed_places)
        return out


def _pose(d: dict, what: str) -> np.ndarray:
    d = as_table(d, what)
    return tf.pose(vector(d.get("xyz", (0, 0, 0)), f"{what}.xyz"), vector(d.get("rpy", (0, 0, 0)), f"{what}.rpy"))


def _primitives(items, what: str) -> tuple[Primitive, ...]:
    if items is None:
        return ()
    if not isinstance(items, list):
        fail(f"{what} must be a list of shapes, got {items!r}")
    out = []
    for i, p in enumerate(items):
        p = as_table(p, f"{what}[{i}]")
        if p.get("shape") not in ("cylinder", "box"):
            fail(f"{what}[{i}].shape must be 'cylinder' or 'box', got {p.get('shape')!r}")
        n = 2 if p["shape"] == "cylinder" else 3
        size = tuple(positive_number(v, f"{what}[{i}].size[{k}]") for k, v in enumerate(number_list(require(p, "size", f"{what}[{i}]"), f"{what}[{i}].size", n)))
        xyz = tuple(vector(p.get("xyz", (0, 0, 0)), f"{what}[{i}].xyz"))
        rpy = tuple(vector(p.get("rpy", (0, 0, 0)), f"{what}[{i}].rpy"))
        out.append(Primitive(p["shape"], size, xyz, rpy))
    return tuple(out)


def _place(name: str, d: dict, lift: float = 0.0, what: str | None = None) -> Place:
    """A place from ``xyz`` (bearing centre) and ``axis``; ``lift`` raises a surface point to the centre."""
    what = what or name
    d = as_table(d, what)
    pos = vector(require(d, "xyz", what), f"{what}.xyz") + np.array([0.0, 0.0, lift])
    return Place(name, pos, unit_vector(d.get("axis", UP), f"{what}.axis"))


def _spot_names(pattern, what: str) -> str:
    """A spot name pattern such as ``"t1-s{k}"``: exactly one ``{k}`` field, nothing else to fill in."""
    try:
        ok = isinstance(pattern, str) and pattern.count("{k}") == 1 and pattern.format(k=1) != pattern.format(k=2)
    except (KeyError, IndexError, ValueError):
        ok = False
    if not ok:
        fail(f"{what} must be a name pattern with one {{k}} (the spot index), got {pattern!r}")
    return pattern


def _yaw_list(values, what: str) -> tuple[float, ...]:
    if not isinstance(values, list) or not values or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        fail(f"{what} must be a non-empty list of angles in degrees, got {values!r}")
    yaws = tuple(finite_number(v, what) for v in values)
    wrapped = [round((y + 180.0) % 360.0 - 180.0, 9) for y in yaws]
    if len(set(wrapped)) != len(wrapped):
        fail(f"{what} lists the same direction twice (angles modulo 360): {values!r}")
    return yaws


def _grasp_search(d: dict, grasps: set[str]) -> GraspSearch:
    """``[grasp_search]`` with ``<grasp>_yaw_deg = [...]`` keys; missing grasps keep the defaults."""
    if not isinstance(d, dict):
        fail(f"grasp_search must be a table ([grasp_search]), got {d!r}")
    yaw = dict(GraspSearch().yaw_deg)
    for key, values in d.items():
        grasp = key[: -len("_yaw_deg")] if key.endswith("_yaw_deg") else None
        if grasp not in grasps:
            fail(f"unknown key grasp_search.{key} (expected <grasp>_yaw_deg for a grasp of "
                  f"the grippers: {', '.join(f'{g}_yaw_deg' for g in sorted(grasps))})")
        yaw[grasp] = _yaw_list(values, f"grasp_search.{key}")
    return GraspSearch(yaw)


def parse_scene(data: dict, content_hash: str, source: str = "") -> Scene:
    """Build a :class:`Scene` from parsed TOML (see ``docs/kinematics.md`` for the keys).

    Every key is checked for presence, type and finite values; a problem raises :class:`SceneError`
    naming the key (``tables.t1.spacing``).
    """
    scene_dir = Path(source).resolve().parent if source else None
    b = as_table(require(data, "bearing", "the file"), "bearing")
    bearing = Bearing(*(positive_number(require(b, k, "bearing"), f"bearing.{k}")
                        for k in ("outer_diameter", "inner_diameter", "width")))
    grippers = {}
    for name, g in section_entries(data, "grippers").items():
        grasps = {grasp: _pose(off, f"grippers.{name}.grasps.{grasp}")
                  for grasp, off in as_table(require(g, "grasps", f"grippers.{name}"), f"grippers.{name}.grasps").items()}
        grippers[name] = Gripper(name, grasps, _primitives(g.get("geometry"), f"grippers.{name}.geometry"))
    robots = {}
    for name, r in section_entries(data, "robots").items():
        known_keys(r, ROBOT_KEYS, f"robots.{name}")
        gripper = as_string(require(r, "gripper", f"robots.{name}"), f"robots.{name}.gripper")
        if gripper not in grippers:
            fail(f"robot {name} uses unknown gripper {gripper!r}")
        model = robot_model(r, f"robots.{name}", scene_dir)
        allowed = name_pairs(r.get("allowed_collisions", []), f"robots.{name}.allowed_collisions")
        links = set(model.visuals) | set(model.collisions) | set(model.link_names) | {"gripper"}
        for i, pair in enumerate(allowed):
            for link in pair:
                if link not in links:
                    fail(f"robots.{name}.allowed_collisions[{i}] names {link!r}, not a link of "
                         f"{model.source or model.name} nor 'gripper'")
        robots[name] = Robot(name, _pose(r, f"robots.{name}"), grippers[gripper], model, allowed)
    tables = {}
    for name, t in section_entries(data, "tables").items():
        what = f"tables.{name}"
        spacing = vector(require(t, "spacing", what), f"{what}.spacing")
        if np.linalg.norm(spacing) < bearing.outer_diameter:
            fail(f"{what}.spacing {np.linalg.norm(spacing):.3f} m is below the bearing diameter")
        tables[name] = Table(name, vector(require(t, "first_spot", what), f"{what}.first_spot"), spacing,
                             box_size(require(t, "size", what), f"{what}.size"),
                             vector(require(t, "center", what), f"{what}.center"),
                             _spot_names(require(t, "spot_names", what), f"{what}.spot_names"))
    cameras = {}
    for name, c in section_entries(data, "cameras", required=False).items():
        present = {face: _place(f"{name}:{face}", p, what=f"cameras.{name}.present.{face}")
                   for face, p in as_table(require(c, "present", f"cameras.{name}"), f"cameras.{name}.present").items()}
        cameras[name] = Camera(name, _pose(c, f"cameras.{name}"), present)
    lift = bearing.width / 2
    fixed, surfaces = {}, {}
    for name, p in section_entries(data, "places", required=False).items():
        on_surface = bool(p.get("on_surface", False))
        fixed[name] = _place(name, p, lift if on_surface else 0.0, what=f"places.{name}")
        if "size" in p:
            surfaces[name] = (vector(p.get("center", p["xyz"]), f"places.{name}.center"),
                              box_size(p["size"], f"places.{name}.size"))
    specs = {}
    for schema, s in section_entries(data, "actions", required=False).items():
        raw_params = require(s, "params", f"actions.{schema}")
        if not isinstance(raw_params, list) or not all(isinstance(x, str) for x in raw_params):
            fail(f"actions.{schema}.params must be a list of strings, got {raw_params!r}")
        params = tuple(raw_params)
        needs = []
        raw_needs = s.get("needs", [])
        if not isinstance(raw_needs, list):
            fail(f"actions.{schema}.needs must be a list, got {raw_needs!r}")
        for i, n in enumerate(raw_needs):
            n = as_table(n, f"actions.{schema}.needs[{i}]")
            missing = {"robot", "place", "grasp"} - set(n)
            if missing:
                fail(f"actions.{schema}.needs[{i}] lacks {sorted(missing)}")
            for k in ("robot", "place", "grasp"):
                as_string(n[k], f"actions.{schema}.needs[{i}].{k}")
            for ref in [n["robot"], *n["place"].split(":")]:
                if ref.startswith("?") and ref not in params:
                    fail(f"actions.{schema}.needs[{i}] names {ref}, not a parameter of {params}")
            needs.append(ActionNeed(n["robot"], n["place"], n["grasp"]))
        specs[schema.lower()] = ActionSpec(params, tuple(needs))
    grasp_search = _grasp_search(data.get("grasp_search", {}), {g for gr in grippers.values() for g in gr.grasps})
    return Scene(as_string(data.get("name", "scene"), "name"), bearing, robots, tables, cameras, fixed, surfaces,
                 specs, content_hash, source, grasp_search)


def max_bearings(scene: Scene) -> int:
    """Most bearings the cell holds: spots per table whose bearing footprint (a disc of the outer
    diameter round the spot) lies on every table's top (the ``size`` box round ``center``)."""
    radius = scene.bearing.outer_diameter / 2
    counts = []
    for table in scene.tables.values():
        half = np.array(table.size[:2]) / 2
        lo, hi = table.center[:2] - half + radius, table.center[:2] + half - radius
        k = 0
        while k < 10_000:
            spot = table.spot_surface(k + 1)[:2]
            if not (np.all(spot >= lo - 1e-9) and np.all(spot <= hi + 1e-9)):
                break
            k += 1
        counts.append(k)
    return min(counts) if counts else 0


def default_scene_path() -> Path:
    return Path(__file__).resolve().parents[1] / "data" / DEFAULT_SCENE  # kinematics/data


_loaded: dict[tuple[str, bytes], Scene] = {}  # (path, bytes) -> the scene parsed from them, this process


def load_scene(path: str | Path | None = None) -> Scene:
    """Load a scene TOML file (the shipped bearing cell when ``path`` is ``None``).

    Raises :class:`SceneError` (a ``ValueError``) naming the file and the key for any unusable file.
    The file is read on every call; the same path with the same bytes returns the scene parsed the
    first time (``jaxpne plan`` loads it three times: the option check, the AR check, the AR).
    """
    path = Path(path) if path is not None else default_scene_path()
    raw = read_scene_bytes(path)
    key = (str(path), raw)
    if key not in _loaded:
        if len(_loaded) >= 8:  # a handful of scenes per process at most; no unbounded growth
            _loaded.clear()
        _loaded[key] = _parse_scene_file(path, raw)
    return _loaded[key]


def _parse_scene_file(path: Path, raw: bytes) -> Scene:
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise SceneError(f"line {line}: not UTF-8 text (byte 0x{raw[err.start]:02x})", str(path)) from None
    if not text.strip():
        raise SceneError("the scene file is empty", str(path))
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"not valid TOML: {err}", str(path)) from None
    try:
        return parse_scene(data, hashlib.sha256(raw).hexdigest(), str(path))
    except SceneError as err:
        raise SceneError(str(err), str(path)) from None

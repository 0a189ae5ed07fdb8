"""The work cell: robot bases, grippers and grasp frames, tables with spots, cameras, other places.

Read from TOML (stdlib :mod:`tomllib`); the default cell ships as ``kinematics/data/bearing_cell.toml``
and is documented in ``docs/kinematics.md``. Units: metres and radians; poses are ``xyz`` plus URDF
``rpy`` (fixed x-y-z), all in the world frame unless said otherwise.

A *place* is where the bearing is when a robot reaches it: its centre and its axis (the direction
its top face looks). The scene file names every place like the PDDL object it stands for: spots by
each table's ``spot_names`` pattern (``"t1-s{k}"`` in the shipped cell, the names of
:mod:`jaxpne.bearing`), camera faces ``cam1:top``, and the fixed places ``handover``, ``hi`` (human
inspection), ``conveyor``. Nothing here knows a domain's naming rule: it is data.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from kinematics import transforms as tf
from kinematics.ur3e import Primitive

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
    name: str
    base: np.ndarray  # [4, 4] base_link in world
    gripper: Gripper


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
    :func:`kinematics.global_actions.grasp_site`), tried in this order; a grasp not listed has the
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

    def places(self, num_bearings: int) -> dict[str, Place]:
        """All places for ``num_bearings`` spots per table, in a fixed order."""
        out: dict[str, Place] = {}
        lift = np.array([0.0, 0.0, self.bearing.width / 2])  # centre of a bearing lying on a surface
        for table in self.tables.values():
            for k in range(1, num_bearings + 1):
                out[table.spot_name(k)] = Place(table.spot_name(k), table.spot_surface(k) + lift, np.array(UP))
        for cam in self.cameras.values():
            for face, place in cam.present.items():
                out[place.name] = place
        out.update(self.fixed_places)
        return out


def _vec(values, what: str, n: int = 3) -> np.ndarray:
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"scene: {what} must be {n} numbers, got {values!r}")
    return arr


def _unit(values, what: str) -> np.ndarray:
    v = _vec(values, what)
    norm = np.linalg.norm(v)
    if norm < 1e-9:
        raise ValueError(f"scene: {what} must be a non-zero vector")
    return v / norm


def _pose(d: dict, what: str) -> np.ndarray:
    return tf.pose(_vec(d.get("xyz", (0, 0, 0)), f"{what}.xyz"), _vec(d.get("rpy", (0, 0, 0)), f"{what}.rpy"))


def _primitives(items, what: str) -> tuple[Primitive, ...]:
    out = []
    for i, p in enumerate(items or ()):
        if p.get("shape") not in ("cylinder", "box"):
            raise ValueError(f"scene: {what}[{i}].shape must be 'cylinder' or 'box', got {p.get('shape')!r}")
        size = tuple(float(v) for v in p["size"])
        xyz = tuple(float(v) for v in p.get("xyz", (0, 0, 0)))
        rpy = tuple(float(v) for v in p.get("rpy", (0, 0, 0)))
        out.append(Primitive(p["shape"], size, xyz, rpy))
    return tuple(out)


def _place(name: str, d: dict, lift: float = 0.0) -> Place:
    """A place from ``xyz`` (bearing centre) and ``axis``; ``lift`` raises a surface point to the centre."""
    pos = _vec(d["xyz"], f"{name}.xyz") + np.array([0.0, 0.0, lift])
    return Place(name, pos, _unit(d.get("axis", UP), f"{name}.axis"))


def _spot_names(pattern, what: str) -> str:
    """A spot name pattern such as ``"t1-s{k}"``: exactly one ``{k}`` field, nothing else to fill in."""
    try:
        ok = isinstance(pattern, str) and pattern.count("{k}") == 1 and pattern.format(k=1) != pattern.format(k=2)
    except (KeyError, IndexError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"scene: {what} must be a name pattern with one {{k}} (the spot index), got {pattern!r}")
    return pattern


def _yaw_list(values, what: str) -> tuple[float, ...]:
    if not isinstance(values, list) or not values or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        raise ValueError(f"scene: {what} must be a non-empty list of angles in degrees, got {values!r}")
    yaws = tuple(float(v) for v in values)
    wrapped = [round((y + 180.0) % 360.0 - 180.0, 9) for y in yaws]
    if len(set(wrapped)) != len(wrapped):
        raise ValueError(f"scene: {what} lists the same direction twice (angles modulo 360): {values!r}")
    return yaws


def _grasp_search(d: dict, grasps: set[str]) -> GraspSearch:
    """``[grasp_search]`` with ``<grasp>_yaw_deg = [...]`` keys; missing grasps keep the defaults."""
    if not isinstance(d, dict):
        raise ValueError(f"scene: grasp_search must be a table ([grasp_search]), got {d!r}")
    yaw = dict(GraspSearch().yaw_deg)
    for key, values in d.items():
        grasp = key[: -len("_yaw_deg")] if key.endswith("_yaw_deg") else None
        if grasp not in grasps:
            raise ValueError(f"scene: unknown key grasp_search.{key} (expected <grasp>_yaw_deg for a grasp of "
                             f"the grippers: {', '.join(f'{g}_yaw_deg' for g in sorted(grasps))})")
        yaw[grasp] = _yaw_list(values, f"grasp_search.{key}")
    return GraspSearch(yaw)


def parse_scene(data: dict, content_hash: str, source: str = "") -> Scene:
    """Build a :class:`Scene` from parsed TOML (see ``docs/kinematics.md`` for the keys)."""
    b = data["bearing"]
    bearing = Bearing(float(b["outer_diameter"]), float(b["inner_diameter"]), float(b["width"]))
    grippers = {}
    for name, g in data["grippers"].items():
        grasps = {grasp: _pose(off, f"grippers.{name}.grasps.{grasp}") for grasp, off in g["grasps"].items()}
        grippers[name] = Gripper(name, grasps, _primitives(g.get("geometry"), f"grippers.{name}.geometry"))
    robots = {}
    for name, r in data["robots"].items():
        if r["gripper"] not in grippers:
            raise ValueError(f"scene: robot {name} uses unknown gripper {r['gripper']!r}")
        robots[name] = Robot(name, _pose(r, f"robots.{name}"), grippers[r["gripper"]])
    tables = {}
    for name, t in data["tables"].items():
        spacing = _vec(t["spacing"], f"tables.{name}.spacing")
        if np.linalg.norm(spacing) < bearing.outer_diameter:
            raise ValueError(f"scene: tables.{name}.spacing {np.linalg.norm(spacing):.3f} m is below the bearing diameter")
        tables[name] = Table(name, _vec(t["first_spot"], f"tables.{name}.first_spot"), spacing,
                             tuple(float(v) for v in t["size"]), _vec(t["center"], f"tables.{name}.center"),
                             _spot_names(t["spot_names"], f"tables.{name}.spot_names"))
    cameras = {}
    for name, c in data["cameras"].items():
        present = {face: _place(f"{name}:{face}", p) for face, p in c["present"].items()}
        cameras[name] = Camera(name, _pose(c, f"cameras.{name}"), present)
    lift = bearing.width / 2
    fixed, surfaces = {}, {}
    for name, p in data.get("places", {}).items():
        on_surface = bool(p.get("on_surface", False))
        fixed[name] = _place(name, p, lift if on_surface else 0.0)
        if "size" in p:
            surfaces[name] = (_vec(p.get("center", p["xyz"]), f"places.{name}.center"), tuple(float(v) for v in p["size"]))
    specs = {}
    for schema, s in data.get("actions", {}).items():
        params = tuple(s["params"])
        needs = []
        for i, n in enumerate(s.get("needs", ())):
            missing = {"robot", "place", "grasp"} - set(n)
            if missing:
                raise ValueError(f"scene: actions.{schema}.needs[{i}] lacks {sorted(missing)}")
            for ref in [n["robot"], *n["place"].split(":")]:
                if ref.startswith("?") and ref not in params:
                    raise ValueError(f"scene: actions.{schema}.needs[{i}] names {ref}, not a parameter of {params}")
            needs.append(ActionNeed(n["robot"], n["place"], n["grasp"]))
        specs[schema.lower()] = ActionSpec(params, tuple(needs))
    grasp_search = _grasp_search(data.get("grasp_search", {}), {g for gr in grippers.values() for g in gr.grasps})
    return Scene(data.get("name", "scene"), bearing, robots, tables, cameras, fixed, surfaces, specs,
                 content_hash, source, grasp_search)


def default_scene_path() -> Path:
    return Path(__file__).resolve().parent / "data" / DEFAULT_SCENE


def load_scene(path: str | Path | None = None) -> Scene:
    """Load a scene TOML file (the shipped bearing cell when ``path`` is ``None``)."""
    path = Path(path) if path is not None else default_scene_path()
    raw = path.read_bytes()
    try:
        data = tomllib.loads(raw.decode())
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"scene file {path}: {err}") from None
    try:
        return parse_scene(data, hashlib.sha256(raw).hexdigest(), str(path))
    except KeyError as err:
        raise ValueError(f"scene file {path}: missing key {err}") from None

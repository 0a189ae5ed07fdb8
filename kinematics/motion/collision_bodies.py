"""The bodies of the collision model (:mod:`kinematics.motion.collision`): coal primitives on the UR3e link
frames (computed for many configurations at once), the gripper's, a bearing's and the cell's, and the
pairs of one arm that are never checked (adjacent among the links that carry geometry)."""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np

from kinematics.model import transforms as tf
from kinematics.model import ur3e
from kinematics.cell.scene import Scene
from kinematics.model.ur3e import Primitive

BEARING_CLEARANCE = 0.001  # a bearing's collision cylinder is this much shorter at each face, so one resting
# on a surface (face exactly on it) does not touch it
CAMERA_BODY = ((0.05, 0.045, 0.07), (0.0, 0.0, -0.035))  # box size and centre in the camera frame (as drawn)
GRIPPER, TOOL = "gripper", "tool0"


# --- link frames, vectorised ------------------------------------------------------------------------
LINKS = ur3e.LINK_NAMES  # chain order base_link ... tool0 (ur3e.JOINTS, the table the URDF is written from)


def link_poses(q: np.ndarray) -> np.ndarray:
    """``q[N, 6]`` -> ``[N, len(LINKS), 4, 4]`` every link frame in base_link."""
    q = np.asarray(q, dtype=np.float64)
    n = q.shape[0]
    out = np.empty((n, len(LINKS), 4, 4))
    current = np.broadcast_to(np.eye(4), (n, 4, 4))
    out[:, 0] = current
    k = 0
    for i, joint in enumerate(ur3e.JOINTS, start=1):
        current = current @ joint.origin
        if joint.revolute:
            c, s = np.cos(q[:, k]), np.sin(q[:, k])
            rz = np.zeros((n, 4, 4))
            rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1] = c, -s, s, c
            rz[:, 2, 2] = rz[:, 3, 3] = 1.0
            current = current @ rz
            k += 1
        out[:, i] = current
    return out


# --- bodies -------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Body:
    """One primitive: ``part`` names it in reports; ``frame`` = index into :data:`LINKS` (robot bodies)
    or -1 (``offset`` is then its world pose); ``radius``: of the bounding sphere round the body's
    centre (the broad phase)."""

    part: str
    owner: str | None
    frame: int
    offset: np.ndarray
    geometry: object
    radius: float
    half: np.ndarray  # [3] half extents in the body frame (box: size / 2; cylinder: r, r, length / 2)


def _coal_geometry(p: Primitive):
    if p.shape == "cylinder":
        return coal.Cylinder(float(p.size[0]), float(p.size[1]))
    if p.shape == "box":
        return coal.Box(*(float(v) for v in p.size))
    raise ValueError(f"no collision geometry for primitive {p.shape!r}")


def _bounding_radius(p: Primitive) -> float:
    """Radius of the sphere round the primitive's centre that holds it."""
    if p.shape == "cylinder":
        return float(np.hypot(p.size[0], p.size[1] / 2))
    return float(np.linalg.norm(np.asarray(p.size, dtype=np.float64)) / 2)


def _body(part, owner, frame, offset, p: Primitive) -> Body:
    half = np.asarray(p.size, dtype=np.float64) / 2 if p.shape == "box" else \
        np.array([p.size[0], p.size[0], p.size[1] / 2], dtype=np.float64)
    return Body(part, owner, frame, np.asarray(offset, dtype=np.float64), _coal_geometry(p), _bounding_radius(p), half)


def bearing_primitive(scene: Scene) -> Primitive:
    """The bearing as a solid cylinder along its axis (z), a little shorter than the ring (see above)."""
    return Primitive("cylinder", (scene.bearing.outer_diameter / 2, scene.bearing.width - 2 * BEARING_CLEARANCE))


def robot_bodies(scene: Scene, robot: str) -> list[Body]:
    """The arm's link primitives and its gripper's, in link frames."""
    out = []
    for frame, link in enumerate(LINKS):
        for p in ur3e.LINK_GEOMETRY.get(link, ()):
            out.append(_body(f"{robot}:{link}", robot, frame, p.origin, p))
    for p in scene.robots[robot].gripper.geometry:
        out.append(_body(f"{robot}:{GRIPPER}", robot, LINKS.index(TOOL), p.origin, p))
    return out


def cell_bodies(scene: Scene) -> list[Body]:
    """Tables, other surfaces and camera bodies in world (the work surface is the half-space)."""
    out = []
    for name, t in scene.tables.items():
        out.append(_body(name, None, -1, tf.make_transform(translation=t.center), Primitive("box", t.size)))
    for name, (centre, size) in scene.surfaces.items():
        out.append(_body(name, None, -1, tf.make_transform(translation=centre), Primitive("box", size)))
    size, centre = CAMERA_BODY
    for name, cam in scene.cameras.items():
        out.append(_body(name, None, -1, cam.pose @ tf.make_transform(translation=centre), Primitive("box", size)))
    return out


# links without geometry in between (flange, tool0) do not separate: wrist_3 carries the gripper
_GEOMETRY_LINKS = [link for link in LINKS if link in ur3e.LINK_GEOMETRY] + [GRIPPER]


def self_pair_excluded(a: str, b: str) -> bool:
    """Parts of one robot: excluded when adjacent among the links that carry geometry."""
    la, lb = a.split(":", 1)[1], b.split(":", 1)[1]
    if la not in _GEOMETRY_LINKS or lb not in _GEOMETRY_LINKS:
        return False
    return abs(_GEOMETRY_LINKS.index(la) - _GEOMETRY_LINKS.index(lb)) <= 1

"""The Meshcat scene of the bearing cell: arms, grippers, tables, cameras, bearings, step labels.

Everything the animation moves is a pure-transform group (a robot joint, a bearing, a face marker,
a label) and its geometry sits on child nodes: the exported animation drives the groups only, and
the static HTML replays geometry and animation in an order Meshcat does not guarantee. Animated
properties are never also set statically: three.js only writes a value that differs from the one it
saw when the animation was loaded, so a static ``visible = False`` sent after the animation would
hide a marker for good (the static HTML sends the animation first).

Node layout (``ROOT`` = ``jaxpne``, i.e. ``/meshcat/jaxpne`` in the viewer):

* ``ROOT/robots/<r>`` (base pose) ``/<joint>`` (fixed origin) ``/q`` (animated rotation about z) ...,
  the links' primitives (``kinematics.model.ur3e.LINK_GEOMETRY``) and the gripper's on child nodes;
* ``ROOT/bearings/<be>`` (animated pose) with ``body``, ``seal-*`` and ``faces/<face>`` (animated
  visibility) children;
* ``ROOT/labels/<k>`` (animated visibility): the ``k``-th distinct step label (an action name and its
  IK warning), shown while a step with that label plays: a long plan that repeats its actions
  draws each label once, so drawing and file size grow with the distinct labels, not the steps;
* ``ROOT/cell/...``: static tables, spots, inspection table, conveyor, cameras.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import numpy as np

from jaxpne.apps.playback.arm_chain import arm_chain
from kinematics.model import transforms as tf
from kinematics.model import ur3e
from kinematics.cell.scene import Scene
from kinematics.model.ur3e import Primitive

ROOT = "jaxpne"
FACE_COLORS = {"top": 0xE53935, "bottom": 0x1E88E5, "side1": 0x43A047, "side2": 0xFB8C00}
ROBOT_COLORS = {"r1": 0x5C6BC0, "r2": 0x26A69A}
STEEL, SEAL, GRIPPER = 0xB0B6BC, 0x37474F, 0x424242
# the default view: from the operator's side (negative y), above the work surface
CAMERA_POSITION = np.array([0.0, -0.95, 0.95])
LABEL_POSITION = np.array([0.0, 0.55, 0.62])
LABEL_WIDTH_M = 0.9
LABEL_PIXELS = (1024, 96)


def robot_path(robot: str) -> str:
    return f"{ROOT}/robots/{robot}"


def bearing_path(bearing: str) -> str:
    return f"{ROOT}/bearings/{bearing}"


def face_path(bearing: str, face: str) -> str:
    return f"{bearing_path(bearing)}/faces/{face}"


def label_path(index: int) -> str:
    return f"{ROOT}/labels/{index}"


def joint_paths(robot: str) -> dict[str, str]:
    """Revolute joint name -> path of its animated rotation group; also ``"tool0"`` -> tool0 group."""
    out, path = {}, robot_path(robot)
    for joint in arm_chain():
        path = f"{path}/{joint.name}"
        if joint.revolute:
            path = f"{path}/q"
            out[joint.name] = path
    out[ur3e.TOOL_LINK] = path
    return out


def _material(color: int, **kwargs):
    import meshcat.geometry as g

    return g.MeshPhongMaterial(color=color, reflectivity=0.3, **kwargs)


def _put(vis, path: str, geometry, material, pose: np.ndarray | None = None):
    node = vis[path]
    node.set_object(geometry, material)
    if pose is not None:
        node.set_transform(pose)


_Z_FROM_Y = tf.make_transform(tf.rot_x(math.pi / 2))  # three.js cylinders run along y, ours along z


def draw_primitive(vis, path: str, primitive: Primitive, color: int):
    import meshcat.geometry as g

    if primitive.shape == "cylinder":
        radius, length = primitive.size
        _put(vis, path, g.Cylinder(length, radius), _material(color), primitive.origin @ _Z_FROM_Y)
    elif primitive.shape == "box":
        _put(vis, path, g.Box(list(primitive.size)), _material(color), primitive.origin)
    else:
        raise ValueError(f"cannot draw primitive {primitive.shape!r}")


def draw_robot(vis, scene: Scene, robot: str):
    """The arm as nested joint groups; its rotation groups start at joint angle 0."""
    color = ROBOT_COLORS.get(robot, 0x7E57C2)
    path = robot_path(robot)
    vis[path].set_transform(scene.robots[robot].base)
    for joint in arm_chain():
        path = f"{path}/{joint.name}"
        vis[path].set_transform(joint.origin)
        if joint.revolute:
            path = f"{path}/q"
        for i, primitive in enumerate(ur3e.LINK_GEOMETRY.get(joint.child, ())):
            draw_primitive(vis, f"{path}/{joint.child}-{i}", primitive, color)
    for i, primitive in enumerate(scene.robots[robot].gripper.geometry):
        draw_primitive(vis, f"{path}/gripper-{i}", primitive, GRIPPER)


def tube_mesh(r_in: float, r_out: float, z0: float, z1: float, segments: int = 40):
    """Vertices ``[V, 3]`` and triangles ``[F, 3]`` of a hollow cylinder about z, from ``z0`` to ``z1``.

    Each of the four surfaces has its own vertices so the viewer's computed normals stay sharp.
    """
    theta = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    c, s = np.cos(theta), np.sin(theta)
    verts, faces = [], []

    def ring_pair(pa, pb, outward: bool):
        base = sum(len(v) for v in verts)
        verts.append(np.concatenate([pa, pb]))
        for k in range(segments):
            a0, a1 = base + k, base + (k + 1) % segments
            b0, b1 = a0 + segments, a1 + segments
            faces.extend([(a0, a1, b1), (a0, b1, b0)] if outward else [(a0, b1, a1), (a0, b0, b1)])

    def circle(r, z):
        return np.stack([r * c, r * s, np.full(segments, z)], axis=1)

    ring_pair(circle(r_out, z0), circle(r_out, z1), True)  # outer wall, facing out
    ring_pair(circle(r_in, z0), circle(r_in, z1), False)  # inner wall, facing the axis
    ring_pair(circle(r_out, z1), circle(r_in, z1), True)  # top annulus, facing +z
    ring_pair(circle(r_out, z0), circle(r_in, z0), False)  # bottom annulus, facing -z
    return np.concatenate(verts), np.array(faces, dtype=np.uint32)


def _tube(r_in, r_out, z0, z1):
    import meshcat.geometry as g

    v, f = tube_mesh(r_in, r_out, z0, z1)
    return g.TriangularMeshGeometry(v, f)


def draw_bearing(vis, scene: Scene, bearing: str):
    """A hollow steel ring with dark seals, and a coloured marker per face (hidden until presented)."""
    b = scene.bearing
    r_out, r_in, w = b.outer_diameter / 2, b.inner_diameter / 2, b.width
    path = bearing_path(bearing)
    _put(vis, f"{path}/body", _tube(r_in, r_out, -w / 2, w / 2), _material(STEEL))
    seal_in, seal_out = r_in + 0.15 * (r_out - r_in), r_out - 0.2 * (r_out - r_in)
    for name, z in (("seal-top", w / 2), ("seal-bottom", -w / 2 - 0.0008)):
        _put(vis, f"{path}/{name}", _tube(seal_in, seal_out, z, z + 0.0008), _material(SEAL))
    # top / bottom: a ring on the face; side1 / side2: a band round the upper / lower half of the outer ring
    gap = 0.0015
    markers = {
        "top": _tube(seal_in, seal_out, w / 2 + 0.0008, w / 2 + 0.0025),
        "bottom": _tube(seal_in, seal_out, -w / 2 - 0.0025, -w / 2 - 0.0008),
        "side1": _tube(r_out, r_out + 0.0015, gap, w / 2 - gap),
        "side2": _tube(r_out, r_out + 0.0015, -w / 2 + gap, -gap),
    }
    for face, geometry in markers.items():
        _put(vis, f"{face_path(bearing, face)}/mark", geometry, _material(FACE_COLORS[face]))


def draw_cell(vis, scene: Scene, num_bearings: int):
    """Work surface, tables with their spots, the other surfaces (inspection table, conveyor), cameras."""
    import meshcat.geometry as g

    cell = f"{ROOT}/cell"
    xs = [t.center[0] for t in scene.tables.values()] + [c[0] for c, _ in scene.surfaces.values()]
    ys = [t.center[1] for t in scene.tables.values()] + [c[1] for c, _ in scene.surfaces.values()]
    size = (max(xs) - min(xs) + 0.5, max(ys) - min(ys) + 1.0, 0.02)
    centre = ((max(xs) + min(xs)) / 2, (max(ys) + min(ys)) / 2, -0.03)
    _put(vis, f"{cell}/work-surface", g.Box(list(size)), _material(0xD7CCC8), tf.make_transform(translation=centre))
    spot_radius = scene.bearing.outer_diameter / 2 + 0.006
    for name, table in scene.tables.items():
        _put(vis, f"{cell}/tables/{name}/top", g.Box(list(table.size)), _material(0x8D6E63),
             tf.make_transform(translation=table.center))
        for k in range(1, num_bearings + 1):
            pose = tf.make_transform(translation=table.spot_surface(k) + [0, 0, 0.0005]) @ _Z_FROM_Y
            _put(vis, f"{cell}/tables/{name}/spots/{k}", g.Cylinder(0.001, spot_radius), _material(0xEFEBE9), pose)
    colors = {"hi": 0x90CAF9, "conveyor": 0x263238}
    for name, (centre, box) in scene.surfaces.items():
        _put(vis, f"{cell}/surfaces/{name}", g.Box(list(box)), _material(colors.get(name, 0x9E9E9E)),
             tf.make_transform(translation=centre))
    for name, cam in scene.cameras.items():
        path = f"{cell}/cameras/{name}"
        vis[path].set_transform(cam.pose)  # z = viewing direction
        _put(vis, f"{path}/body", g.Box([0.05, 0.045, 0.07]), _material(0x212121),
             tf.make_transform(translation=(0, 0, -0.035)))
        _put(vis, f"{path}/lens", g.Cylinder(0.025, 0.016), _material(0x546E7A),
             tf.make_transform(translation=(0, 0, 0.012)) @ _Z_FROM_Y)


def label_png(text: str, warning: str = "") -> bytes:
    """``LABEL_PIXELS`` white panel with ``text`` in black (and ``warning`` in red), as PNG bytes."""
    from PIL import Image, ImageDraw, ImageFont

    width, height = LABEL_PIXELS
    image = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    full = f"{text}  {warning}" if warning else text
    size = int(height * 0.6)
    font = ImageFont.load_default(size=size)
    while size > 10 and draw.textlength(full, font=font) > width - 32:  # shrink long names to fit
        size -= 2
        font = ImageFont.load_default(size=size)
    draw.text((16, height / 2), text, fill=(20, 20, 20), font=font, anchor="lm")
    if warning:
        x = 16 + draw.textlength(text + "  ", font=font)
        draw.text((x, height / 2), warning, fill=(200, 30, 30), font=font, anchor="lm")
    out = io.BytesIO()
    image.quantize(colors=8).save(out, format="PNG", optimize=True)  # a few colours: a third of the bytes
    return out.getvalue()


def label_pose() -> np.ndarray:
    """The label panel faces the default camera, text along world x."""
    normal = CAMERA_POSITION - LABEL_POSITION
    return tf.frame_from_z_and_x(normal, (1.0, 0.0, 0.0), LABEL_POSITION)


@dataclass(frozen=True)
class LabelText:
    text: str
    warning: str = ""


def draw_labels(vis, labels: list[LabelText], progress=None, pngs: dict | None = None):
    """One panel per distinct label; the animation shows the current step's only. ``progress(n)``:
    called after each ``n`` panels drawn; ``pngs``: label -> its :func:`label_png` bytes rendered
    beforehand (:mod:`jaxpne.apps.playback.label_prefetch`), the others are rendered here."""
    import meshcat.geometry as g

    width, height = LABEL_PIXELS
    box = g.Box([LABEL_WIDTH_M, LABEL_WIDTH_M * height / width, 0.002])
    pngs = pngs or {}
    for k, label in enumerate(labels):
        png = pngs.get(label)
        texture = g.ImageTexture(g.PngImage(png if png is not None else label_png(label.text, label.warning)))
        vis[label_path(k)].set_transform(label_pose())
        _put(vis, f"{label_path(k)}/panel", box, g.MeshBasicMaterial(map=texture))
        if progress is not None:
            progress(1)


def set_default_view(vis):
    """Camera from the operator's side; hide grid and axes (the work surface stands in for them)."""
    # the camera node is y-up inside the z-up "rotated" frame: world (x, y, z) -> (x, z, -y)
    x, y, z = CAMERA_POSITION
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(x), float(z), float(-y)])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)


def draw_scene(vis, scene: Scene, num_bearings: int, bearings, labels: list[LabelText], progress=None,
               label_pngs: dict | None = None):
    draw_cell(vis, scene, num_bearings)
    for robot in scene.robots:
        draw_robot(vis, scene, robot)
    for bearing in bearings:
        draw_bearing(vis, scene, bearing)
    draw_labels(vis, labels, progress, label_pngs)
    set_default_view(vis)

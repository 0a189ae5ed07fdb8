"""Reading a URDF into a :class:`kinematics.model.urdf_robot.RobotModel`, and finding the file a
scene names (a path, or a description of the optional ``example-robot-data`` wheel).

Errors (missing file, not XML, unknown link, a joint without limits, a mesh that is not there)
raise :class:`kinematics.model.urdf_robot.UrdfError` naming the file and the element.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

from kinematics.model.urdf_robot import Joint, Mesh, Primitive, RobotModel, UrdfError


# --- parsing ----------------------------------------------------------------------------------------
def _floats(text: str | None, n: int, default, what: str, source: str) -> tuple[float, ...]:
    if text is None:
        return tuple(default)
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise UrdfError(f"{source}: {what} must be {n} numbers, got {text!r}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{source}: {what} must be {n} finite numbers, got {text!r}")
    return values


def _origin(el, what: str, source: str):
    o = el.find("origin")
    if o is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (_floats(o.get("xyz"), 3, (0, 0, 0), f"{what} origin xyz", source),
            _floats(o.get("rpy"), 3, (0, 0, 0), f"{what} origin rpy", source))


def resolve_mesh(filename: str, urdf_dir: Path, package_dirs: tuple[Path, ...], source: str) -> Path:
    """The file a URDF mesh ``filename`` names: ``package://pkg/rel`` is looked up as ``<d>/pkg/rel``
    for each of ``package_dirs`` and each ancestor of the URDF's folder; ``file://`` and plain paths
    are taken relative to the URDF's folder."""
    if filename.startswith("package://"):
        rel = filename[len("package://"):]
        pkg, _, rest = rel.partition("/")
        roots = [*package_dirs, *urdf_dir.parents, urdf_dir]
        for root in roots:
            candidate = Path(root) / pkg / rest
            if candidate.is_file():
                return candidate.resolve()
            if Path(root).name == pkg and (Path(root) / rest).is_file():
                return (Path(root) / rest).resolve()
        raise UrdfError(f"{source}: mesh {filename!r} not found (looked for package {pkg!r} in "
                        f"{', '.join(str(r) for r in roots[:4])}, ...)")
    path = Path(filename.removeprefix("file://"))
    path = path if path.is_absolute() else urdf_dir / path
    if not path.is_file():
        raise UrdfError(f"{source}: mesh {filename!r} not found ({path})")
    return path.resolve()


def _geometry(el, what: str, source: str, urdf_dir: Path, package_dirs, check_meshes: bool):
    xyz, rpy = _origin(el, what, source)
    g = el.find("geometry")
    if g is None or len(g) == 0:
        raise UrdfError(f"{source}: {what} has no <geometry>")
    shape = g[0]
    if shape.tag == "box":
        size = _floats(shape.get("size"), 3, None, f"{what} box size", source)
        return Primitive("box", size, xyz, rpy)
    if shape.tag == "cylinder":
        size = (_floats(shape.get("radius"), 1, None, f"{what} cylinder radius", source)[0],
                _floats(shape.get("length"), 1, None, f"{what} cylinder length", source)[0])
        return Primitive("cylinder", size, xyz, rpy)
    if shape.tag == "sphere":
        return Primitive("sphere", _floats(shape.get("radius"), 1, None, f"{what} sphere radius", source), xyz, rpy)
    if shape.tag == "mesh":
        filename = shape.get("filename")
        if not filename:
            raise UrdfError(f"{source}: {what} mesh without a filename")
        scale = _floats(shape.get("scale"), 3, (1, 1, 1), f"{what} mesh scale", source)
        path = (str(resolve_mesh(filename, urdf_dir, package_dirs, source)) if check_meshes else filename)
        return Mesh(path, scale, xyz, rpy)
    raise UrdfError(f"{source}: {what} has unsupported geometry <{shape.tag}>")


def _joint(el, source: str) -> Joint:
    name = el.get("name") or ""
    kind = el.get("type")
    what = f"joint {name!r}"
    parent, child = el.find("parent"), el.find("child")
    if parent is None or child is None or not parent.get("link") or not child.get("link"):
        raise UrdfError(f"{source}: {what} needs <parent link=...> and <child link=...>")
    xyz, rpy = _origin(el, what, source)
    if kind == "fixed":
        return Joint(name, parent.get("link"), child.get("link"), xyz, rpy, None)
    if kind not in ("revolute", "continuous", "prismatic"):
        raise UrdfError(f"{source}: {what} has type {kind!r} (supported: fixed, revolute, continuous, prismatic)")
    axis_el = el.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3, (1, 0, 0), f"{what} axis", source)
    norm = math.sqrt(sum(a * a for a in axis))
    if norm < 1e-9:
        raise UrdfError(f"{source}: {what} axis must not be zero")
    if abs(norm - 1.0) > 1e-12:
        axis = tuple(a / norm for a in axis)
    lim = el.find("limit")
    velocity = acceleration = None
    if lim is not None:
        for key in ("velocity", "acceleration"):
            if lim.get(key) is not None:
                value = _floats(lim.get(key), 1, None, f"{what} limit {key}", source)[0]
                if value <= 0:
                    raise UrdfError(f"{source}: {what} limit {key} must be positive, got {value!r}")
                velocity, acceleration = ((value, acceleration) if key == "velocity" else (velocity, value))
    if kind == "continuous":
        limit = (-2 * math.pi, 2 * math.pi)
    else:
        if lim is None or lim.get("lower") is None or lim.get("upper") is None:
            raise UrdfError(f"{source}: {what} ({kind}) needs <limit lower=... upper=...>")
        limit = (_floats(lim.get("lower"), 1, None, f"{what} limit lower", source)[0],
                 _floats(lim.get("upper"), 1, None, f"{what} limit upper", source)[0])
        if not limit[0] < limit[1]:
            raise UrdfError(f"{source}: {what} limit lower {limit[0]!r} must be below upper {limit[1]!r}")
    return Joint(name, parent.get("link"), child.get("link"), xyz, rpy, limit, axis, kind == "prismatic",
                 velocity, acceleration)


def parse_urdf(text: str, base_link: str, tool_link: str, source: str = "", package_dirs=(),
               check_meshes: bool = True, analytic: str | None = None) -> RobotModel:
    """A :class:`RobotModel` from URDF ``text`` (``source`` names it in errors and resolves meshes)."""
    where = source or "URDF text"
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise UrdfError(f"{where}: not valid XML: {err}") from None
    if root.tag != "robot":
        raise UrdfError(f"{where}: the root element is <{root.tag}>, expected <robot>")
    urdf_dir = Path(source).resolve().parent if source else Path.cwd()
    package_dirs = tuple(Path(p) for p in package_dirs)
    visuals, collisions, links = {}, {}, set()
    for link in root.findall("link"):
        name = link.get("name")
        if not name:
            raise UrdfError(f"{where}: a <link> without a name")
        links.add(name)
        for tag, out in (("visual", visuals), ("collision", collisions)):
            items = tuple(_geometry(el, f"link {name!r} {tag}", where, urdf_dir, package_dirs, check_meshes)
                          for el in link.findall(tag))
            if items:
                out[name] = items
    joints = [_joint(el, where) for el in root.findall("joint")]
    by_child = {}
    for j in joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise UrdfError(f"{where}: joint {j.name!r} names link {end!r}, which the URDF lacks")
        if j.child in by_child:
            raise UrdfError(f"{where}: link {j.child!r} is the child of two joints (not a tree)")
        by_child[j.child] = j
    for link, what in ((base_link, "base link"), (tool_link, "tool link")):
        if link not in links:
            raise UrdfError(f"{where}: {what} {link!r} is not a link of the URDF "
                            f"(links: {', '.join(sorted(links))})")
    chain, link = [], tool_link
    while link != base_link:
        if link not in by_child:
            raise UrdfError(f"{where}: tool link {tool_link!r} does not hang below base link {base_link!r}")
        chain.append(by_child[link])
        link = by_child[link].parent
    chain.reverse()
    if not any(j.revolute for j in chain):
        raise UrdfError(f"{where}: no moving joint between {base_link!r} and {tool_link!r}")
    adjacent = frozenset(frozenset((j.parent, j.child)) for j in joints)
    return RobotModel(root.get("name") or "robot", source, text, base_link, tool_link, tuple(chain),
                      visuals, collisions, adjacent, analytic)


def load_urdf(path: str | Path, base_link: str, tool_link: str, package_dirs=(),
              analytic: str | None = None) -> RobotModel:
    """Read a URDF file (see :func:`parse_urdf`); errors name the file."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise UrdfError(f"{path}: cannot read the URDF ({err.strerror or err})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw.count(b"\n", 0, err.start) + 1
        raise UrdfError(f"{path}: line {line}: not UTF-8 text") from None
    return parse_urdf(text, base_link, tool_link, str(path), package_dirs, analytic=analytic)


# --- where a scene's ``urdf = "..."`` points ---------------------------------------------------------
EXAMPLE_ROBOT_DATA = "example-robot-data:"  # prefix of a URDF shipped by the optional extra ``robots``
BUILTIN = "builtin:"  # prefix of a robot shipped with this package (``builtin:ur3e``)


def example_robot_data_root() -> Path:
    """The ``robots`` folder of the installed ``example-robot-data`` wheel (``pip install
    'jaxpne[robots]'``): ``<site-packages>/cmeel.prefix/share/example-robot-data/robots``; its URDFs
    name meshes as ``package://example-robot-data/robots/...``, which :func:`resolve_mesh` finds
    from the URDF's ancestors."""
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise UrdfError("example-robot-data is not installed (it is the optional extra: "
                        "pip install 'jaxpne[robots]')") from None
    root = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not root.is_dir():
        raise UrdfError(f"example-robot-data is installed but has no robots folder at {root}")
    return root


def urdf_path(spec: str, relative_to: Path | None = None) -> Path:
    """The URDF file a scene names: ``builtin:<name>`` (``kinematics/data/<name>.urdf``, e.g.
    ``builtin:ur3e``), ``example-robot-data:<path under robots/>`` or a path (relative paths against
    ``relative_to``, the scene file's folder)."""
    if spec.startswith(BUILTIN):
        path = Path(__file__).resolve().parents[1] / "data" / f"{spec[len(BUILTIN):]}.urdf"
        if not path.is_file():
            raise UrdfError(f"no built-in robot {spec[len(BUILTIN):]!r} (kinematics/data has "
                            f"{', '.join(sorted(p.stem for p in path.parent.glob('*.urdf')))})")
        return path
    if spec.startswith(EXAMPLE_ROBOT_DATA):
        rel = spec[len(EXAMPLE_ROBOT_DATA):]
        path = example_robot_data_root() / rel
        if not path.is_file():
            raise UrdfError(f"example-robot-data has no {rel!r} (URDFs lie in {example_robot_data_root()})")
        return path
    path = Path(spec)
    return path if path.is_absolute() or relative_to is None else relative_to / path

"""The arm of a scene's ``[robots.<r>]`` entry: which URDF, which chain (see ``docs/kinematics.md``).

Models are read once per process per (file, bytes, chain), so two robots with the same arm share
one model and, downstream, one IK solver.
"""

from __future__ import annotations

from pathlib import Path

from kinematics.cell.scene_checks import as_string, fail, require
from kinematics.model import ur3e
from kinematics.model.urdf_loader import load_urdf, urdf_path
from kinematics.model.urdf_robot import RobotModel, UrdfError

ROBOT_KEYS = ("xyz", "rpy", "gripper", "urdf", "base_link", "tool_link", "allowed_collisions")
_models: dict[tuple[str, str, str, bytes], RobotModel] = {}  # (path, base, tool, bytes) -> model, this process


def robot_model(r: dict, what: str, scene_dir: Path | None) -> RobotModel:
    """The arm of ``[robots.<r>]``: ``urdf`` (a path relative to the scene file, or
    ``example-robot-data:<path>``), ``base_link``, ``tool_link``; none of the three: the UR3e
    (``kinematics/data/ur3e.urdf``, ``base_link`` -> ``tool0``)."""
    if not any(k in r for k in ("urdf", "base_link", "tool_link")):
        return ur3e.model()
    spec = as_string(require(r, "urdf", what), f"{what}.urdf")
    base = as_string(require(r, "base_link", what), f"{what}.base_link")
    tool = as_string(require(r, "tool_link", what), f"{what}.tool_link")
    try:
        path = urdf_path(spec, scene_dir)
        if path.resolve() == ur3e.URDF_PATH and (base, tool) == (ur3e.BASE_LINK, ur3e.TOOL_LINK):
            return ur3e.model()  # the shipped UR3e: one model object per process (solver and caches)
        raw = path.read_bytes() if path.is_file() else b""
        key = (str(path.resolve()), base, tool, raw)
        if key not in _models:
            _models[key] = load_urdf(path, base, tool)
        model = _models[key]
    except UrdfError as err:
        fail(f"{what}.urdf: {err}")
    if model.dof not in (6, 7):
        fail(f"{what}: the chain {base} -> {tool} of {spec} has {model.dof} moving joints "
             f"(an arm of 6 or 7 joints is expected)")
    return model

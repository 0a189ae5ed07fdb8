"""Global actions (a robot reaching a place with a grasp) and the ground-action -> global-action map.

A global action ``robot@place/grasp`` (e.g. ``r1@t1-s3/top``, ``r2@cam2:top/side``) is bearing
independent: its tool0 target follows from the place (bearing centre and axis), the grasp site on
the bearing and the gripper's tool0 -> grasp offset:

  ``T_world_tool0 = T_world_site(place, grasp, robot) @ inv(T_tool0_grasp)``

Grasp sites (z = the direction the gripper moves in to grasp). The bearing is symmetric about its
axis, so the grasp may spin freely about it; the *nominal* spin (yaw 0) is fixed by the robot's
shoulder position ``s``, with ``p`` = the unit component of ``centre - s`` normal to the axis, and a
candidate with yaw ``psi`` uses ``p_psi = Rot(axis, psi) p`` instead:

* ``top``:  at the centre, ``z = -axis`` (coming onto the top face), ``x = p_psi`` (the spin about z
  is irrelevant for reachability: wrist 3 turns +-2 pi, so one candidate suffices);
* ``side``: at the centre, ``z = p_psi`` (yaw 0: coming from the robot's side, outwards, onto the
  outer ring), ``x = axis``.

Every candidate is the nominal target turned by ``psi`` about the bearing axis through the bearing
centre, so the bearing's centre and axis are the same in all of them. The candidate yaws per grasp
come from the scene (``[grasp_search] side_yaw_deg = [...]``, :class:`kinematics.cell.scene.GraspSearch`);
a global action is feasible iff some candidate is (:func:`kinematics.ik.batched_ik.solve_feasibility`).

Which global actions a ground action needs is data: the ``[actions.<schema>]`` tables of the scene
file (``params`` = the schema's parameter names in order, ``needs`` = list of
``{robot, place, grasp}`` whose ``?x`` tokens name parameters; ``"?c:top"`` becomes ``cam1:top``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kinematics.model import transforms as tf
from kinematics.cell.scene import Place, Robot, Scene


@dataclass(frozen=True, eq=False)
class GlobalAction:
    """One global action and its candidate tool0 targets.

    ``target_world`` / ``target_in_base``: ``float64[4, 4]`` nominal (yaw 0) tool0 pose in world /
    the robot's base_link (the candidate the table chooses is ``FeasibilityTable.targets``);
    ``yaw_deg[K]``: the candidate spins about the bearing axis; ``candidates_world`` /
    ``candidates_in_base``: ``float64[K, 4, 4]`` their tool0 poses, in the order of ``yaw_deg``.
    """

    name: str
    robot: str
    place: str
    grasp: str
    target_world: np.ndarray
    target_in_base: np.ndarray
    yaw_deg: tuple[float, ...] = (0.0,)
    candidates_world: np.ndarray | None = None
    candidates_in_base: np.ndarray | None = None

    def __post_init__(self):
        if self.candidates_world is None:  # a single (nominal) candidate
            object.__setattr__(self, "candidates_world", self.target_world[None])
            object.__setattr__(self, "candidates_in_base", self.target_in_base[None])

    @property
    def num_candidates(self) -> int:
        return len(self.yaw_deg)


def global_name(robot: str, place: str, grasp: str) -> str:
    return f"{robot}@{place}/{grasp}"


def shoulder_position(robot: Robot) -> np.ndarray:
    """``[3]`` the shoulder in world (the first joint's origin; the UR3e's pan axis at height d1):
    the reference for the free grasp spin."""
    return (robot.base @ np.append(robot.model.shoulder, 1.0))[:3]


def rotate_about(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """``v[3]`` turned by ``angle`` (rad, right-handed) about the unit ``axis[3]`` (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    return v * c + tf.cross3(axis, v) * s + axis * (axis @ v) * (1.0 - c)


def grasp_site(place: Place, grasp: str, robot: Robot, yaw_deg: float = 0.0) -> np.ndarray:
    """``[4, 4]`` world pose of the grasp site on the bearing at ``place`` for ``robot``.

    ``yaw_deg`` spins the approach about the bearing axis (0: the nominal spin from the shoulder side).
    """
    axis = place.axis
    d = place.position - shoulder_position(robot)
    p = d - axis * (d @ axis)
    if np.linalg.norm(p) < 1e-9:  # shoulder on the bearing axis: any normal direction will do
        p = np.cross(axis, [1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.cross(axis, [0.0, 1.0, 0.0])
    p = p / np.linalg.norm(p)
    if yaw_deg:
        p = rotate_about(p, axis, np.deg2rad(yaw_deg))
        p = p - axis * (p @ axis)  # exactly normal to the axis again (round-off)
        p = p / np.linalg.norm(p)
    if grasp == "top":
        return tf.frame_from_z_and_x(-axis, p, place.position)
    if grasp == "side":
        return tf.frame_from_z_and_x(p, axis, place.position)
    raise ValueError(f"unknown grasp {grasp!r} (known: top, side)")


def tool0_target(robot: Robot, place: Place, grasp: str, yaw_deg: float = 0.0) -> np.ndarray:
    """``[4, 4]`` world pose of tool0 when ``robot`` holds the bearing at ``place`` with ``grasp``."""
    if grasp not in robot.gripper.tool0_to_grasp:
        raise ValueError(f"robot {robot.name}'s gripper {robot.gripper.name} has no {grasp!r} grasp")
    return grasp_site(place, grasp, robot, yaw_deg) @ tf.invert(robot.gripper.tool0_to_grasp[grasp])


def make_global_action(robot: Robot, place: Place, grasp: str, yaw_deg=(0.0,)) -> GlobalAction:
    """The global action ``robot@place/grasp`` with one candidate target per spin in ``yaw_deg``.

    ``target_world`` / ``target_in_base`` are always the nominal (yaw 0) pose, whatever the list.
    """
    yaws = tuple(float(y) for y in yaw_deg)
    if not yaws:
        raise ValueError(f"global action {global_name(robot.name, place.name, grasp)}: no candidate yaw")
    world = tool0_target(robot, place, grasp)
    cands = np.stack([world if y == 0.0 else tool0_target(robot, place, grasp, y) for y in yaws])
    to_base = tf.invert(robot.base)
    return GlobalAction(global_name(robot.name, place.name, grasp), robot.name, place.name, grasp,
                        world, to_base @ world, yaws, cands, to_base @ cands)


def _matches(pattern: str, name: str) -> bool:
    """``"?c:top"`` matches ``"cam1:top"``: each ``?x`` stands for one ``:``-free segment."""
    parts, segments = pattern.split(":"), name.split(":")
    return len(parts) == len(segments) and all(p.startswith("?") or p == s for p, s in zip(parts, segments))


def used_place_grasps(scene: Scene, places) -> set[tuple[str, str]]:
    """``(place, grasp)`` pairs some action spec can ask for (so e.g. ``cam1:top/top`` is left out)."""
    return {
        (place, need.grasp)
        for spec in scene.action_specs.values()
        for need in spec.needs
        for place in places
        if _matches(need.place, place)
    }


def global_actions(scene: Scene, num_bearings: int) -> list[GlobalAction]:
    """The scene's global actions with ``num_bearings`` spots per table.

    Every robot x place x grasp of the robot's gripper whose (place, grasp) pair an action spec can
    ask for. Order: robots in scene order, then places (spots, camera faces, fixed places), then
    grasps in gripper order. Each carries the scene's candidate spins for its grasp
    (``scene.grasp_search``).
    """
    if num_bearings < 1:
        raise ValueError(f"number of bearings must be >= 1, got {num_bearings}")
    places = scene.places(num_bearings)
    used = used_place_grasps(scene, places)
    return [
        make_global_action(robot, place, grasp, scene.grasp_search.yaws(grasp))
        for robot in scene.robots.values()
        for place in places.values()
        for grasp in robot.gripper.grasps
        if (place.name, grasp) in used
    ]


# --- the ground action -> global action map ---------------------------------------------------------
def _substitute(token: str, binding: dict[str, str]) -> str:
    return ":".join(binding[part] if part.startswith("?") else part for part in token.split(":"))


def needed_globals(
    scene: Scene, schema: str, args: Sequence[str], num_bearings: int, places: dict | None = None
) -> list[tuple[str, str, str]]:
    """``(robot, place, grasp)`` triples that ground action ``(schema *args)`` needs.

    Raises ``ValueError`` naming the culprit for an unknown schema, a wrong arity, an unknown robot or
    an unknown place (e.g. a spot beyond ``num_bearings``): nothing is silently dropped. ``places``:
    ``scene.places(num_bearings)`` when the caller already has it (a map over every ground action
    builds it once instead of once per action).
    """
    spec = scene.action_specs.get(schema.lower())
    label = f"({schema} {' '.join(args)})"
    if spec is None:
        raise ValueError(f"action {label}: schema {schema!r} has no [actions.{schema}] entry in scene {scene.name}")
    if len(args) != len(spec.params):
        raise ValueError(f"action {label}: {len(args)} arguments, the scene spec says {spec.params}")
    binding = {p: a.lower() for p, a in zip(spec.params, args)}
    if places is None:
        places = scene.places(num_bearings)
    out = []
    for need in spec.needs:
        robot, place = _substitute(need.robot, binding), _substitute(need.place, binding)
        if robot not in scene.robots:
            raise ValueError(f"action {label}: robot {robot!r} is not in scene {scene.name} (robots: {sorted(scene.robots)})")
        if place not in places:
            raise ValueError(f"action {label}: place {place!r} is not in scene {scene.name} for b={num_bearings}")
        out.append((robot, place, need.grasp))
    return out

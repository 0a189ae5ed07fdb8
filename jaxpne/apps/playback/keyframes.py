"""A plan as motion: per-robot joint keyframes, where each bearing is, which faces were presented.

Pure NumPy (no Meshcat), so the timing and the bookkeeping are unit-tested on their own.

Every action takes ``action_s`` seconds. The robots its global actions name (one, or two for a
handover) move in joint space, with the phases below as fractions of the action:

  0 .. 0.3  current configuration -> approach configuration (tool0 backed off along its z axis,
            or lifted where that is out of reach: :func:`kinematics.ik.grasps.approach_poses`)
  0.3 .. 0.5  approach -> the IK solution of the global action (from the feasibility table)
  0.5 .. 0.7  dwell at the target; the effect (grasp, release, hand over, face shown) happens at 0.6
  0.7 .. 0.9  back to the approach configuration
  0.9 .. 1    rest

Robots that the action does not name keep still. A held bearing follows the gripper (its pose in
tool0 is fixed at the grasp, from the global action's target tool0 pose, so a step whose IK misses
its target does not shift the bearing for the rest of the plan); a released one stays where it was let go; one discarded on the conveyor
slides along the belt so the next one does not land on it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from jaxpne.apps.playback.arm_chain import tool0_in_base
from jaxpne.core.task import canonical_action_name
from kinematics.ik.grasps import approach_poses, ik_branches, unwrap_near
from kinematics.model import transforms as tf
from kinematics.cell.global_actions import global_name, make_global_action, needed_globals
from kinematics.cell.scene import Scene

# schema -> (kind, face it presents); the kinds are what the playback knows how to show
ACTION_KINDS: dict[str, tuple[str, str | None]] = {
    "pick-top": ("pick", None),
    "pick-side": ("pick", None),
    "pick-hi-top": ("pick", None),
    "pick-hi-side": ("pick", None),
    "place-top": ("place", None),
    "place-side": ("place", None),
    "place-hi-top": ("place", None),
    "place-hi-side": ("place", None),
    "present-top": ("present", "top"),
    "present-bottom-top": ("present", "bottom"),
    "present-bottom-side": ("present", "bottom"),
    "present-side1": ("present", "side1"),
    "present-side2": ("present", "side2"),
    "handover-top-side": ("handover", None),
    "handover-side-top": ("handover", None),
    "discard-top": ("discard", None),
    "discard-side": ("discard", None),
}

# phase boundaries (fractions of an action), see the module docstring
TO_APPROACH, AT_TARGET, LEAVE_TARGET, BACK_AT_APPROACH, EFFECT = 0.3, 0.5, 0.7, 0.9, 0.6
# a relaxed ready pose: upper arm up, forearm level, tool pointing down
HOME_Q = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
BEARING_PARAM = "?b"  # the parameter that names the bearing in every schema of the scene's specs


def parse_action(name: str) -> tuple[str, tuple[str, ...]]:
    """``"(pick-top r1 be1 t1-s1)"`` -> ``("pick-top", ("r1", "be1", "t1-s1"))``."""
    parts = canonical_action_name(name).strip("()").split()
    if not parts:
        raise ValueError(f"empty action {name!r}")
    return parts[0], tuple(parts[1:])


def ease(s: np.ndarray) -> np.ndarray:
    """Smoothstep: zero velocity at both ends of a segment."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def approach_configuration(target_in_base: np.ndarray, q_target: np.ndarray) -> np.ndarray:
    """Joint configuration at the first reachable pose of :func:`kinematics.ik.grasps.approach_poses`
    (the poses and IK branches the motion planner walks), on the branch nearest ``q_target`` (so the
    last stretch is short); where no candidate is reachable, the target configuration itself (the arm
    then goes straight there)."""
    for pose in approach_poses(target_in_base):
        near = ik_branches(pose, np.asarray(q_target, dtype=np.float64))
        if len(near):
            return near[0]
    return np.asarray(q_target, dtype=np.float64).copy()


@dataclass(frozen=True, eq=False)
class RobotTrack:
    """Joint keyframes ``q[K, 6]`` at ``times[K]`` (non-decreasing), smoothstep between them."""

    times: np.ndarray
    q: np.ndarray

    def at(self, t) -> np.ndarray:
        """``q[6]`` at time ``t`` or ``q[T, 6]`` for times ``t[T]``."""
        t_arr = np.atleast_1d(np.asarray(t, dtype=np.float64))
        i = np.clip(np.searchsorted(self.times, t_arr, side="right") - 1, 0, len(self.times) - 1)
        j = np.minimum(i + 1, len(self.times) - 1)
        span = self.times[j] - self.times[i]
        s = np.where(span > 0, (t_arr - self.times[i]) / np.where(span > 0, span, 1.0), 1.0)
        s = np.where(j == i, 0.0, s)
        out = self.q[i] + ease(s)[:, None] * (self.q[j] - self.q[i])
        return out if np.ndim(t) else out[0]


@dataclass(frozen=True)
class Step:
    """One plan step on the timeline (times in seconds)."""

    index: int  # 0-based
    name: str
    schema: str
    kind: str
    robots: tuple[str, ...]  # the robots that move
    bearing: str
    face: str | None  # the face a present step shows
    start: float
    end: float
    effect_time: float
    infeasible: tuple[str, ...]  # global actions of the step that failed IK (motion then misses the target)


@dataclass(frozen=True, eq=False)
class BearingSegment:
    """From ``start`` on: held by ``holder`` at ``offset`` (tool0 -> bearing), or resting at ``pose``.

    A resting bearing may slide linearly from ``pose`` to ``end_pose`` until ``slide_end`` (conveyor).
    """

    start: float
    holder: str | None
    offset: np.ndarray | None = None
    pose: np.ndarray | None = None
    end_pose: np.ndarray | None = None
    slide_end: float | None = None


@dataclass(frozen=True, eq=False)
class Timeline:
    steps: tuple[Step, ...]
    action_s: float
    robot_bases: dict[str, np.ndarray]  # [4, 4] base_link in world
    robots: dict[str, RobotTrack]
    bearings: dict[str, tuple[BearingSegment, ...]]
    faces: tuple[tuple[float, str, str], ...]  # (time, bearing, face), the moment each face was shown

    @property
    def duration(self) -> float:
        return len(self.steps) * self.action_s

    def q_at(self, robot: str, t):
        return self.robots[robot].at(t)

    def tool0_world(self, robot: str, t: float) -> np.ndarray:
        return self.robot_bases[robot] @ tool0_in_base(self.q_at(robot, t))

    @functools.cached_property
    def _segment_starts(self) -> dict[str, np.ndarray]:
        return {b: np.array([seg.start for seg in segments]) for b, segments in self.bearings.items()}

    def segment_index(self, bearing: str, t) -> np.ndarray:
        """Index of the last segment that started at or before each time of ``t`` (0 for earlier
        times); segments are appended in time order, so a binary search finds it."""
        starts = self._segment_starts[bearing]
        return np.maximum(np.searchsorted(starts, np.asarray(t, dtype=np.float64), side="right") - 1, 0)

    def _segment(self, bearing: str, t: float) -> BearingSegment:
        """The last segment that started at or before ``t`` (the first one for earlier times)."""
        return self.bearings[bearing][int(self.segment_index(bearing, t))]

    def holder_at(self, bearing: str, t: float) -> str | None:
        return self._segment(bearing, t).holder

    def bearing_pose(self, bearing: str, t: float) -> np.ndarray:
        """``[4, 4]`` world pose of the bearing (z = its axis, the top face normal) at time ``t``."""
        seg = self._segment(bearing, t)
        if seg.holder is not None:
            return self.tool0_world(seg.holder, t) @ seg.offset
        if seg.end_pose is None or seg.slide_end is None or seg.slide_end <= seg.start:
            return seg.pose
        s = float(ease(np.array((t - seg.start) / (seg.slide_end - seg.start))))
        out = seg.pose.copy()
        out[:3, 3] = seg.pose[:3, 3] + s * (seg.end_pose[:3, 3] - seg.pose[:3, 3])
        return out

    def presented_at(self, t: float) -> set[tuple[str, str]]:
        return {(b, f) for time, b, f in self.faces if time <= t}

    def step_at(self, t: float) -> Step:
        if not self.steps:
            raise ValueError("empty plan: no step")
        k = int(np.clip(math.floor(t / self.action_s), 0, len(self.steps) - 1))
        return self.steps[k]


def resting_pose(position: np.ndarray, axis=(0.0, 0.0, 1.0)) -> np.ndarray:
    """World pose of a bearing lying with its top face along ``axis`` (spin about the axis: fixed)."""
    axis = np.asarray(axis, dtype=np.float64)
    hint = (1.0, 0.0, 0.0) if abs(axis[0]) < 0.9 else (0.0, 1.0, 0.0)
    return tf.frame_from_z_and_x(axis, hint, position)


def _conveyor_slide(scene: Scene, place: str, released: np.ndarray, count: int) -> np.ndarray | None:
    """Where the ``count``-th (0-based) bearing discarded at ``place`` ends up on the belt, or None."""
    if place not in scene.surfaces:
        return None
    centre, size = scene.surfaces[place]
    long_axis = int(np.argmax(size[:2]))
    direction = np.zeros(3)
    toward = centre[long_axis] - released[long_axis, 3]
    direction[long_axis] = 1.0 if toward >= 0 else -1.0
    radius = scene.bearing.outer_diameter / 2
    step = scene.bearing.outer_diameter * 1.25
    # The k-th bearing discarded rides (k + 1) steps down the belt, so each comes to rest apart from the
    # others. Beyond the belt's far end a bearing has left the cell (it stays drawn there, out of every
    # arm's reach); capping the ride at the end, as before, stacked the fifth and later discards of a
    # plan into each other there.
    out = released.copy()
    out[:3, 3] = released[:3, 3] + direction * (count + 1) * step
    return out


def build_timeline(
    plan: Sequence[str],
    scene: Scene,
    num_bearings: int,
    joint_solutions: Mapping[str, np.ndarray],
    initial_spots: Mapping[str, str],
    action_s: float = 2.5,
    feasible: Mapping[str, bool] | None = None,
    targets_in_base: Mapping[str, np.ndarray] | None = None,
) -> Timeline:
    """The motion of ``plan`` (ground action names) in ``scene``.

    ``joint_solutions``: global-action name (``"r1@t1-s1/top"``) -> ``q[6]`` (the feasibility table's
    solutions); ``feasible``: the table's verdicts (steps using an infeasible one are flagged);
    ``initial_spots``: bearing -> spot it starts on; ``targets_in_base``: the table's chosen tool0
    target per global action (in the robot's base_link; default: the nominal grasp), which fixes
    where a grasped bearing sits in the gripper. Raises ``ValueError`` naming the step for an
    action the playback cannot show or one that contradicts where the bearings are.
    """
    if action_s <= 0:
        raise ValueError(f"action duration must be positive, got {action_s}")
    places = scene.places(num_bearings)
    bases = {name: robot.base for name, robot in scene.robots.items()}
    approach_of: dict[str, np.ndarray] = {}  # global action -> its approach configuration
    nominal_of: dict[str, np.ndarray] = {}  # global action -> its tool0 target in the world
    current = {name: HOME_Q.copy() for name in scene.robots}
    keys: dict[str, list[tuple[float, np.ndarray]]] = {name: [(0.0, HOME_Q.copy())] for name in scene.robots}
    segments: dict[str, list[BearingSegment]] = {}
    for bearing, spot in initial_spots.items():
        if spot not in places:
            raise ValueError(f"bearing {bearing} starts on {spot!r}, not a place of scene {scene.name} for b={num_bearings}")
        segments[bearing] = [BearingSegment(0.0, None, pose=resting_pose(places[spot].position, places[spot].axis))]
    faces: list[tuple[float, str, str]] = []
    steps: list[Step] = []
    discarded_at: dict[str, int] = {}

    def tool0_world_at_q(robot: str, q: np.ndarray) -> np.ndarray:
        return bases[robot] @ tool0_in_base(q)

    def pose_at_effect(bearing: str, target_q: Mapping[str, np.ndarray]) -> np.ndarray:
        """The bearing's world pose at this step's effect time (its holder, if any, is at its target)."""
        seg = segments[bearing][-1]
        if seg.holder is None:
            return seg.end_pose if seg.end_pose is not None else seg.pose
        return tool0_world_at_q(seg.holder, target_q[seg.holder]) @ seg.offset

    for index, name in enumerate(plan):
        schema, args = parse_action(name)
        label = f"step {index + 1} {canonical_action_name(name)}"
        if schema not in ACTION_KINDS:
            raise ValueError(f"{label}: unknown action {schema!r}; the playback shows {', '.join(sorted(ACTION_KINDS))}")
        kind, face = ACTION_KINDS[schema]
        try:
            needs = needed_globals(scene, schema, args, num_bearings)
        except ValueError as err:
            raise ValueError(f"{label}: {err}") from None
        params = scene.action_specs[schema].params
        if BEARING_PARAM not in params:
            raise ValueError(f"{label}: the scene's spec of {schema} names no {BEARING_PARAM} parameter")
        bearing = args[params.index(BEARING_PARAM)]
        if bearing not in segments:
            raise ValueError(f"{label}: bearing {bearing!r} is not on any spot initially (known: {sorted(segments)})")
        start = index * action_s
        t_eff = start + EFFECT * action_s
        target_q: dict[str, np.ndarray] = {}
        target_world: dict[str, np.ndarray] = {}  # the global action's nominal tool0 pose
        infeasible = []
        for robot, place, grasp in needs:
            g = global_name(robot, place, grasp)
            if g not in joint_solutions:
                raise ValueError(f"{label}: no joint solution for global action {g}")
            if feasible is not None and not feasible.get(g, False):
                infeasible.append(g)
            q_goal_raw = np.asarray(joint_solutions[g], dtype=np.float64)
            if g not in approach_of:  # a function of the global action alone: a long plan repeats them
                approach_of[g] = approach_configuration(tool0_in_base(q_goal_raw), q_goal_raw)
                if targets_in_base is not None and g in targets_in_base:
                    nominal_of[g] = bases[robot] @ np.asarray(targets_in_base[g], dtype=np.float64)
                else:
                    nominal_of[g] = make_global_action(scene.robots[robot], places[place], grasp).target_world
            q_app = unwrap_near(approach_of[g], current[robot])
            q_goal = unwrap_near(q_goal_raw, q_app)
            target_q[robot] = q_goal
            target_world[robot] = nominal_of[g]
            for frac, q in ((0.0, current[robot]), (TO_APPROACH, q_app), (AT_TARGET, q_goal),
                            (LEAVE_TARGET, q_goal), (BACK_AT_APPROACH, q_app), (1.0, q_app)):
                keys[robot].append((start + frac * action_s, q.copy()))
            current[robot] = q_app
        robots = tuple(dict.fromkeys(robot for robot, _, _ in needs))
        holder = segments[bearing][-1].holder

        def require(condition: bool, what: str):
            if not condition:
                where = f"held by {holder}" if holder else "not held"
                raise ValueError(f"{label}: {what}, but {bearing} is {where}")

        if kind == "pick":
            require(holder is None and len(robots) == 1, f"{robots[0]} picks it")
            offset = tf.invert(target_world[robots[0]]) @ pose_at_effect(bearing, target_q)
            segments[bearing].append(BearingSegment(t_eff, robots[0], offset=offset))
        elif kind in ("place", "discard"):
            require(holder == robots[0], f"{robots[0]} lets it go")
            released = pose_at_effect(bearing, target_q)
            slide = None
            if kind == "discard":
                place = needs[0][1]
                slide = _conveyor_slide(scene, place, released, discarded_at.get(place, 0))
                discarded_at[place] = discarded_at.get(place, 0) + 1
            segments[bearing].append(BearingSegment(t_eff, None, pose=released, end_pose=slide,
                                                    slide_end=start + action_s if slide is not None else None))
        elif kind == "present":
            require(holder == robots[0], f"{robots[0]} presents it")
            faces.append((t_eff, bearing, face))
        elif kind == "handover":
            require(holder in robots and len(robots) == 2, f"{' and '.join(robots)} hand it over")
            receiver = next(r for r in robots if r != holder)
            offset = tf.invert(target_world[receiver]) @ pose_at_effect(bearing, target_q)
            segments[bearing].append(BearingSegment(t_eff, receiver, offset=offset))
        steps.append(Step(index, canonical_action_name(name), schema, kind, robots, bearing, face,
                          start, start + action_s, t_eff, tuple(infeasible)))

    end = len(steps) * action_s
    tracks = {}
    for robot, ks in keys.items():
        ks.append((end, current[robot].copy()))
        tracks[robot] = RobotTrack(np.array([k[0] for k in ks]), np.stack([k[1] for k in ks]))
    return Timeline(tuple(steps), float(action_s), bases, tracks,
                    {b: tuple(s) for b, s in segments.items()}, tuple(faces))

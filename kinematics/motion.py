"""Collision-free motion per plan step: OMPL in joint space, straight approach and retreat, ruckig timing.

A step (:class:`StepRequest`, plain data the caller builds from the plan) moves one robot (two for a
handover) from where it is to the approach configuration of its global action (tool0 backed off from
the grasp), straight in to the grasp configuration, and straight back out; the effect (grasp,
release, hand-over, face shown) happens at the grasp configuration. Phases:

One robot moves at a time (a handover: the giver comes in and holds the bearing still at the
handover place, then the receiver comes in; after the effect the giver backs out first, or the
receiver where the giver is in its way):

* ``transit``: start -> approach, planned by OMPL (RRT-Connect by default) in the robot's 6-D joint
  space, the other robot standing still, held bearings attached to their grippers; the path is
  simplified (OMPL's ``PathSimplifier``: vertex reduction and collapsing, no B-spline, so the path
  stays a polyline whose segments were each checked);
* ``approach``: approach -> grasp, a straight joint-space segment; the gripper may touch the bearing
  it grasps and, as in MoveIt's pick pipeline (``allow_gripper_support_collision``), the gripper and
  wrists the support surface the bearing lies on (:func:`allowed_contacts`);
* ``retreat``: grasp -> approach with the bearings as they are after the effect.

Every segment is checked at ``resolution_deg`` (largest joint change between checked configurations)
by the batched coal checker of :mod:`kinematics.collision`; a segment or a query that cannot be made
collision-free raises :class:`MotionPlanningError` naming the step, the robot, the phase and the
colliding pair. The polyline is timed by ruckig, rest to rest per segment with phase synchronisation
(every joint on the same normalised profile, so the motion stays on the checked straight segment),
within the UR3e joint velocity and acceleration limits below. Deterministic: OMPL's random number
generator is seeded per query from ``MotionSettings.seed`` and the step index, and the simplifier
runs a fixed number of rounds (no time limits in the result; a time limit only bounds failure).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from kinematics import analytic_ik, ur3e
from kinematics import transforms as tf
from kinematics.collision import Attachment, Checker, CollisionModel
from kinematics.timing import segment_durations

APPROACH_M = (0.08, 0.048, 0.028)  # tool0 backs off this far along its z axis (the first that IK reaches)
# the parts that may touch the support surface of the bearing being grasped (see allow_support_contact):
# a bearing lying flat is only 1.65 cm high at its centre, so a side grasp brings the wrist tubes
# (radius 3.2 cm) round the tool axis below the table top
SUPPORT_CONTACT_PARTS = ("gripper", "wrist_3_link", "wrist_2_link")
ELBOW_MIN = 0.1  # |q3| below this is the stretched-elbow singularity (the feasibility rule of kinematics.ik)


@dataclass(frozen=True)
class MotionSettings:
    seed: int = 0
    planner: str = "rrtconnect"  # rrtconnect | rrt | prm (see PLANNERS)
    plan_time_s: float = 10.0  # per OMPL query; only a failure depends on it
    resolution_deg: float = 0.5  # largest joint change between checked configurations while planning
    margin_m: float = 0.002  # clearance OMPL keeps in transit (the segments' re-check uses 0)
    dwell_s: float = 0.3  # at the grasp configuration, for the effect
    simplify_rounds: int = 3
    allow_support_contact: bool = True


@dataclass(frozen=True, eq=False)
class StepRequest:
    """One plan step to move. ``robots``: the moving robots (giver first in a handover); ``start``: every
    robot's ``q[6]`` at the step start; ``targets``: per moving robot its candidate tool0 poses
    ``[K, 4, 4]`` in base_link at the grasp (the global action's IK-feasible candidates, the
    feasibility table's choice first; they differ only by a spin about the bearing axis);
    ``held_before`` / ``resting_before``: the bearings until the effect, ``*_after`` from it on;
    ``bearing``: the one the step handles; ``support``: the part it stands on (a table or surface), if any."""

    index: int
    name: str
    robots: tuple[str, ...]
    start: dict
    targets: dict
    held_before: tuple[Attachment, ...] = ()
    held_after: tuple[Attachment, ...] = ()
    resting_before: dict = field(default_factory=dict)
    resting_after: dict = field(default_factory=dict)
    bearing: str | None = None
    support: str | None = None


@dataclass(frozen=True, eq=False)
class StepMotion:
    """The timed polyline of one step: ``waypoints[K, 6 R]`` (the moving robots' joints, in ``robots``
    order) at ``times[K]``; ``phases[K - 1]`` names each segment; ``effect_time`` when the effect happens."""

    index: int
    name: str
    robots: tuple[str, ...]
    waypoints: np.ndarray
    times: np.ndarray
    phases: tuple[str, ...]
    effect_time: float
    plan_time_s: float
    checks: int

    @property
    def duration(self) -> float:
        return float(self.times[-1])


class MotionPlanningError(ValueError):
    """A step that cannot be moved collision-free; names the step, the robot, the phase and the pair."""

    def __init__(self, step: StepRequest, robot: str, phase: str, pair, detail: str = ""):
        what = detail or f"{pair[0]} hits {pair[1]}"
        super().__init__(f"step {step.index + 1} {step.name}: robot {robot}, {phase}: {what}")
        self.step, self.robot, self.phase, self.pair = step.index, robot, phase, pair


def interpolate(a: np.ndarray, b: np.ndarray, resolution_rad: float) -> np.ndarray:
    """``[M, D]`` configurations from ``a`` to ``b`` (both included), no joint changing more than
    ``resolution_rad`` between neighbours."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n = max(1, int(math.ceil(np.max(np.abs(b - a)) / resolution_rad)))
    return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)


def check_path(checker: Checker, path: np.ndarray, resolution_deg: float, margin: float = 0.0):
    """First collision along the polyline ``path[K, D]`` checked at ``resolution_deg``: ``(segment,
    configuration, pair)`` or ``None``, and the number of configurations checked."""
    count = 0
    for k in range(len(path) - 1):
        q = interpolate(path[k], path[k + 1], math.radians(resolution_deg))
        hit = checker.first_hit(q, margin)
        count += len(q)
        if hit is not None:
            return (k, q[hit[0]], hit[1]), count
    return None, count


PLANNERS = ("rrtconnect", "rrt", "prm")


def _planner(og, si, name: str):
    if name == "rrtconnect":
        return og.RRTConnect(si)
    if name == "rrt":
        return og.RRT(si)
    if name == "prm":
        return og.PRM(si)
    raise ValueError(f"unknown planner {name!r} (known: {', '.join(PLANNERS)})")


def plan_transit(checker: Checker, q_start, q_goal, settings: MotionSettings, seed: int):
    """Collision-free joint path ``[K, 6]`` from ``q_start`` to ``q_goal`` for the one moving robot of
    ``checker`` (OMPL), or ``(None, pair)`` with the pair that blocks the start, the goal or the query."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    q_start, q_goal = np.asarray(q_start, dtype=np.float64), np.asarray(q_goal, dtype=np.float64)
    margin = settings.margin_m
    if checker.first_collision(np.stack([q_start, q_goal]), margin) != [None, None]:
        margin = 0.0  # an end of the query lies within the clearance (it is checked at 0 below)
    for q, what in ((q_start, "start"), (q_goal, "approach")):
        hit = checker.first_collision(q[None])[0]
        if hit is not None:
            return None, (hit, f"the {what} configuration is in collision"), 0
    direct, count = check_path(checker, np.stack([q_start, q_goal]), settings.resolution_deg, margin)
    if direct is None:
        return np.stack([q_start, q_goal]), None, count
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(1 + seed)  # before any RNG of this query is created (OMPL takes 0 as 'no seed')
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    low = np.maximum(np.minimum(q_start, q_goal) - math.pi, ur3e.JOINT_LOWER)
    high = np.minimum(np.maximum(q_start, q_goal) + math.pi, ur3e.JOINT_UPPER)
    for j in range(6):
        bounds.setLow(j, float(low[j]))
        bounds.setHigh(j, float(high[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    si = setup.getSpaceInformation()
    counter = [count]
    resolution = math.radians(settings.resolution_deg)

    def state_q(s):
        return np.array([s[j] for j in range(6)])

    setup.setStateValidityChecker(lambda s: checker.first_collision(state_q(s)[None], margin)[0] is None)

    class SegmentValidator(ob.MotionValidator):  # one batched check per segment instead of per state
        def checkMotion(self, s1, s2, *rest):
            q = interpolate(state_q(s1), state_q(s2), resolution)
            counter[0] += len(q)
            return checker.first_hit(q, margin) is None

    validator = SegmentValidator(si)
    si.setMotionValidator(validator)
    start, goal = space.allocState(), space.allocState()
    for j in range(6):
        start[j], goal[j] = float(q_start[j]), float(q_goal[j])
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(_planner(og, si, settings.planner))
    solved = setup.solve(settings.plan_time_s)
    if not solved or str(solved) != "Exact solution":
        return None, (direct[2], f"no path in {settings.plan_time_s:g} s, the straight line"), counter[0]
    path = setup.getSolutionPath()
    simplifier = og.PathSimplifier(si)
    for _ in range(settings.simplify_rounds):
        simplifier.reduceVertices(path)
        simplifier.collapseCloseVertices(path)
    simplifier.reduceVertices(path)
    out = np.array([state_q(path.getState(i)) for i in range(path.getStateCount())])
    del simplifier, path, setup, validator, si, space  # free the OMPL objects before returning
    return out, None, counter[0]


def unwrap_near(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``q`` with every joint but the elbow shifted by whole turns to lie within pi of ``ref`` (same
    forward kinematics, shortest motion), kept inside the +-2 pi limits."""
    out = q + 2 * math.pi * np.round((ref - q) / (2 * math.pi))
    out[2] = q[2]
    over = np.abs(out) > ur3e.JOINT_UPPER
    out[over] -= np.sign(out[over]) * 2 * math.pi
    return out


def ik_branches(target_in_base: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``[M, 6]`` closed-form IK branches of a tool0 pose that pass the feasibility rule, unwrapped
    near ``ref``, nearest first."""
    q = analytic_ik.inverse_kinematics(target_in_base)
    q = q[~np.isnan(q).any(axis=1)]
    q = q[np.abs(q[:, 2]) >= ELBOW_MIN]
    q = np.array([unwrap_near(b, ref) for b in q]).reshape(-1, 6)
    q = q[ur3e.within_limits(q)]
    return q[np.argsort(np.abs(q - ref).sum(axis=1), kind="stable")]


def approach_poses(target_in_base: np.ndarray) -> list[np.ndarray]:
    """tool0 backed off along its own z axis (the grasp direction), then lifted straight up, then both."""
    out = [target_in_base @ tf.make_transform(translation=(0.0, 0.0, -d)) for d in APPROACH_M]
    for back in (0.0, APPROACH_M[-1]):
        for d in APPROACH_M[:2]:
            lifted = target_in_base @ tf.make_transform(translation=(0.0, 0.0, -back))
            lifted[2, 3] += d
            out.append(lifted)
    return out


def grasp_candidates(target_in_base: np.ndarray, ref: np.ndarray):
    """Yields ``(q_grasp, q_approach)`` options, lazily: per IK branch of the grasp (nearest ``ref``
    first), per reachable approach pose (in :func:`approach_poses` order) its branch nearest the grasp one."""
    poses = approach_poses(target_in_base)
    for q_grasp in ik_branches(target_in_base, ref):
        for pose in poses:
            near = ik_branches(pose, q_grasp)
            if len(near) and np.max(np.abs(near[0] - q_grasp)) < math.pi / 2:  # the same branch family
                yield q_grasp, near[0]


def allowed_contacts(step: StepRequest, robots, settings: MotionSettings) -> list[tuple[str, str]]:
    """Pairs of parts that may touch while ``robots`` approach, dwell and retreat in ``step``."""
    pairs = []
    for robot in robots:
        if step.bearing is not None:
            pairs += [(f"{robot}:gripper", step.bearing), (f"{robot}:wrist_3_link", step.bearing)]
        if settings.allow_support_contact and step.support is not None:
            pairs += [(f"{robot}:{part}", step.support) for part in SUPPORT_CONTACT_PARTS]
            if step.bearing is not None:
                pairs.append((step.bearing, step.support))
    return pairs


def choose_grasps(model: CollisionModel, step: StepRequest, settings: MotionSettings, skip: int = 0):
    """Per moving robot ``(q_approach, q_grasp)``: the nearest IK branch whose grasp and approach
    configurations and straight approach and retreat are collision-free (the others at their start,
    a handover giver at its grasp, where it waits for the receiver); ``skip``: pass over that many
    good options of the first robot (the next try of a handover). Raises :class:`MotionPlanningError`
    with the most frequent pairs."""
    allowed = allowed_contacts(step, step.robots, settings)
    chosen: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for robot in step.robots:
        fixed = {r: (chosen[r][1] if r in chosen else q) for r, q in step.start.items() if r != robot}
        worlds = [(model.checker([robot], fixed_q=fixed, held=held, resting=resting, allowed=allowed),
                   model.checker([robot], fixed_q=fixed, held=held, resting=resting))
                  for held, resting in ((step.held_before, step.resting_before), (step.held_after, step.resting_after))]
        hits: dict = {}
        options = (c for target in step.targets[robot] for c in grasp_candidates(target, np.asarray(step.start[robot])))
        for q_grasp, q_app in options:
            hit = None
            for touching, strict in worlds:  # the approach configuration as in transit, the line with contacts
                hit = strict.first_collision(q_app[None])[0]
                hit = (0, q_app, hit) if hit is not None else check_path(touching, np.stack([q_app, q_grasp]),
                                                                          settings.resolution_deg)[0]
                if hit is not None:
                    break
            if hit is None and robot == step.robots[0] and skip > 0:
                skip -= 1
                continue
            if hit is None:
                chosen[robot] = (q_app, q_grasp)
                break
            hits[hit[2]] = hits.get(hit[2], 0) + 1
        if robot not in chosen:
            ranked = sorted(hits.items(), key=lambda kv: -kv[1])
            detail = "; ".join(f"{a} hits {b} ({n} options)" for (a, b), n in ranked[:3])
            raise MotionPlanningError(step, robot, "grasp, approach and retreat (every IK branch and spin)",
                                      ranked[0][0] if ranked else None, detail or "no IK branch reaches the target")
    return chosen


HANDOVER_TRIES = 6  # giver options tried where the receiver cannot come in or back out


def plan_step(model: CollisionModel, step: StepRequest, settings: MotionSettings = MotionSettings()) -> StepMotion:
    """The motion of one step (see the module docstring); raises :class:`MotionPlanningError`.

    A handover whose receiver fails with the giver's first option is tried again with the giver's
    next good options (up to :data:`HANDOVER_TRIES`); the first failure is the one reported."""
    first_error = None
    for attempt in range(HANDOVER_TRIES if len(step.robots) > 1 else 1):
        try:
            return _plan_step(model, step, settings, attempt)
        except MotionPlanningError as err:
            first_error = first_error or err
            if attempt > 0 and err.robot == step.robots[0] and "every IK branch" in str(err):
                break  # the giver has no further option
    raise first_error


def _plan_step(model: CollisionModel, step: StepRequest, settings: MotionSettings, attempt: int) -> StepMotion:
    t0 = time.perf_counter()
    robots = step.robots
    chosen = choose_grasps(model, step, settings, skip=attempt)
    current = {r: np.asarray(q, dtype=np.float64) for r, q in step.start.items()}
    full = [np.concatenate([current[r] for r in robots])]
    phases, checks = [], 0
    allowed = allowed_contacts(step, robots, settings)

    def move(robot, phase, path):
        for q in path[1:]:
            current[robot] = q
            full.append(np.concatenate([current[r] for r in robots]))
            phases.append(phase)

    def straight(robot, phase, goal, held, resting):
        others = {r: q for r, q in current.items() if r != robot}
        checker = model.checker([robot], fixed_q=others, held=held, resting=resting, allowed=allowed)
        hit, count = check_path(checker, np.stack([current[robot], goal]), settings.resolution_deg)
        if hit is not None:
            raise MotionPlanningError(step, robot, phase, hit[2])
        if phase == "retreat":  # backed out, the contacts of the grasp are over: the end must be clear
            end = model.checker([robot], fixed_q=others, held=held, resting=resting).first_collision(goal[None])[0]
            if end is not None:
                raise MotionPlanningError(step, robot, "end of the retreat", end)
        move(robot, phase, np.stack([current[robot], goal]))
        return count

    # one robot moves at a time: a handover giver comes in and holds the bearing still at the
    # handover place, then the receiver comes in; after the effect the giver backs out first
    for k, robot in enumerate(robots):
        others = {r: q for r, q in current.items() if r != robot}
        checker = model.checker([robot], fixed_q=others, held=step.held_before, resting=step.resting_before)
        path, pair, count = plan_transit(checker, current[robot], chosen[robot][0], settings,
                                         seed=settings.seed * 100003 + step.index * 17 + k)
        checks += count
        if path is None:
            raise MotionPlanningError(step, robot, f"transit to the approach pose ({pair[1]})", pair[0])
        move(robot, f"transit:{robot}", path)
        checks += straight(robot, "approach", chosen[robot][1], step.held_before, step.resting_before)
    full.append(full[-1].copy())  # dwell at the grasp for the effect
    phases.append("dwell")
    at_grasp, last_error = (dict(current), list(full), list(phases)), None
    for order in (robots, robots[::-1]):  # the giver backs out first; if it is in the way, the receiver
        current.update(at_grasp[0])
        full[:], phases[:] = at_grasp[1], at_grasp[2]
        try:
            for robot in order:
                checks += straight(robot, "retreat", chosen[robot][0], step.held_after, step.resting_after)
            break
        except MotionPlanningError as err:
            last_error = last_error or err
    else:
        raise last_error
    waypoints = np.stack(full)
    durations = segment_durations(waypoints)
    dwell = phases.index("dwell")
    durations[dwell] = settings.dwell_s
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return StepMotion(step.index, step.name, robots, waypoints, times, tuple(phases),
                      float(times[dwell] + settings.dwell_s / 2), time.perf_counter() - t0, checks)

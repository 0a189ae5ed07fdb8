"""Closed-loop execution on the motion level (``jaxpne execute --motion``): plan, move, observe, replan.

One run of the cell (the consistent reading, one bearing on the inspection place; AR at the collision
level on the bearings where the cameras saw them) is executed step by step:

* every step gets its trajectory from the arms' *current* configuration (:func:`kinematics.motion.step_motion.plan_step`:
  grasp choice, OMPL transit, straight approach and retreat, coal, ruckig timing), planned in the
  world the robot believes in: the bearings at their detected poses (a placed bearing where its place
  is, a held one where its grasp put it);
* the world (a separate, true state: where every bearing truly lies or how it sits in a gripper)
  draws its deviations from the run's own seeded stream (``PCG64`` keyed by the world seed and the
  run): (a) the failure model's symbolic failures (the failing shutter: a ``present-*`` changes
  nothing), (b) a held bearing **slipping out of the gripper during a transit** with probability
  ``slip`` per transit of a robot holding one, at a point drawn uniformly along the transit's joint
  path. The arm stops there; the bearing falls and comes to rest on the free spot of the table
  nearest below where it slipped (the nearest table to its centre in the plane, then that table's
  nearest spot that holds no bearing), within ``SLIP_JITTER_M`` of the spot's centre in a random
  direction (uniform in the disc, clear of its neighbours). Why that model: the bearing task names
  where a bearing lies only by the spots of its tables (``(on be t1-s3)``); a bearing anywhere else
  (on the floor, on the belt, across two spots) would be a state the task has no words for, so the
  model keeps the outcome inside the task and perturbs its pose as a real drop would (the arms'
  transits run a few decimetres over the tables, a bearing that falls rolls off the point under it);
* on a deviation the loop observes: after a slip, the simulated depth cameras over the tables
  (:func:`kinematics.cell.localization.look`, the OpenCV detector of ``jaxpne localize``) image the
  tables, the detections are named by the bearings expected where they are believed to lie, and the
  one left over is the bearing the gripper lost (the gripper reports itself empty); its spot is the
  nearest one to the detection. The symbolic state (holding -> on the spot, the spot no longer
  clear, the gripper free), the scene (the spot at the detected pose) and AR (the IK table and the
  collision level of the global actions at that spot, the rest kept) are updated, and the planner
  searches again from the observed state; the next step starts where the arm stopped. A symbolic
  deviation (a failed shutter) is seen in the outcome and replanned from (the bearings did not move);
* every executed trajectory segment is kept with the *true* world it ran in, and after the run it is
  re-checked configuration by configuration, at most ``RECHECK_DEG`` apart, by
  :func:`kinematics.motion.collision_reference.recheck_path` on a collision model of its own (the
  plain loop through coal with an exact bounding-sphere cut; not the planner's batched checker); a
  colliding configuration fails the run.

A run succeeds when the goal holds (every bearing inspected, placed for human inspection and put on
the conveyor) and the re-check finds no collision. It fails with a reason otherwise: a step the
motion planner cannot move (a fault: the plan came from the collision level), no plan from the
observed state, an observation that does not explain what happened, or the step limit.
Deterministic: the world's stream, the planner's seeds and OMPL's seeds depend only on the seeds,
the run and the step counters.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from jaxpne.core import bits
from jaxpne.core.task import Task
from jaxpne.planning.kinematic_reduction import bearing_reduction, conditioned_task, resting_places
from jaxpne.planning.planner import plan_task
from jaxpne.problems.bearing import bearing_task, default_placement
from jaxpne.search import SearchConfig
from kinematics.cell.detections import apply_detections, detections_text, parse_detections
from kinematics.cell.global_actions import global_actions, global_name, needed_globals
from kinematics.cell.localization import localize, look, match
from kinematics.cell.scene import UP, Place, Scene
from kinematics.ik.batched_ik import solve_feasibility
from kinematics.model import transforms as tf
from kinematics.motion.ar_levels import HOME_Q, feasible_candidates, refine_feasibility, support_of
from kinematics.motion.collision import Attachment, CollisionModel
from kinematics.motion.collision_bodies import LINKS, TOOL, link_poses
from kinematics.motion.collision_reference import recheck_path
from kinematics.motion.step_motion import (MotionPlanningError, MotionSettings, StepMotion, StepRequest,
                                           allowed_contacts, plan_step)
from kinematics.motion.timing import segment_durations

SLIP_JITTER_M = 0.005  # a slipped bearing comes to rest within 5 mm of its spot's centre
MIN_GAP_M = 0.004  # ... and at least this clear of its neighbours (two pixels of table between them)
RECHECK_DEG = 1.0  # the re-check's joint resolution
WORLD_STREAM = 0x5119  # second word of the world's seed sequence (the symbolic loop's is 0x0E0C)
PLAN_MEMO = 4096  # step motions kept across runs (the same request planned again gives the same motion)
_TOOL = LINKS.index(TOOL)


@dataclass(frozen=True, eq=False)
class ExecutedSegment:
    """One executed piece of a step: the moving robots' polyline ``path[K, 6 R]`` in the true world it
    ran in (the other robots at ``fixed_q``, the bearings ``held`` and ``resting`` where they truly
    were, the contacts the step's grasp allows)."""

    step: int
    action: str
    phase: str
    robots: tuple[str, ...]
    path: np.ndarray
    fixed_q: dict
    held: tuple
    resting: dict
    allowed: tuple


@dataclass
class MotionRunRecord:
    """One closed-loop run on the motion level."""

    run: int
    success: bool = False
    reason: str = ""
    actions: int = 0  # steps executed (a step stopped by a slip included)
    first_plan_length: int = 0
    shutter_failures: int = 0  # symbolic failures drawn by the world
    slips: int = 0
    replans: int = 0  # searches after the first
    resumed: int = 0  # deviations answered by resuming on the plan's own path
    relocalizations: int = 0
    ar_updates: int = 0  # global actions whose IK and collision level were redone
    motion_s: float = 0.0  # seconds of executed motion (the ruckig-timed trajectories)
    recheck_configurations: int = 0
    collisions: list = field(default_factory=list)  # what the re-check found, one line each
    events: list = field(default_factory=list)  # the deviations, in order
    wall_s: float = 0.0

    def to_dict(self, baseline: "MotionRunRecord | None" = None) -> dict:
        out = dataclasses.asdict(self)
        out["motion_s"] = round(self.motion_s, 3)
        out["wall_s"] = round(self.wall_s, 3)
        if baseline is not None:
            out["extra_actions"] = self.actions - baseline.actions
            out["extra_motion_s"] = round(self.motion_s - baseline.motion_s, 3)
        return out


def tool0_world(scene: Scene, robot: str, q) -> np.ndarray:
    """World pose of ``robot``'s tool0 at ``q[6]``."""
    return scene.robots[robot].base @ link_poses(np.asarray(q, dtype=np.float64)[None])[0][_TOOL]


def place_frame(place: Place) -> np.ndarray:
    return tf.frame_from_z_and_x(np.asarray(place.axis, dtype=float), (1.0, 0.0, 0.0), np.asarray(place.position, dtype=float))


def bearing_locations(task: Task, state: np.ndarray, bearings) -> dict:
    """Bearing -> ``("held", robot)``, ``("at", place)`` (a spot or ``hi``) or ``("gone", None)`` (on the
    belt), read from the atoms of the bearing domain true in ``state``."""
    out = {}
    for name in task.state_atoms(state):
        words = name.strip("()").split()
        head, args = words[0], words[1:]
        if head in ("holding-top", "holding-side"):
            out[args[1]] = ("held", args[0])
        elif head == "on":
            out[args[0]] = ("at", args[1])
        elif head == "on-hi":
            out[args[0]] = ("at", "hi")
        elif head == "discarded":
            out[args[0]] = ("gone", None)
    return {be: out.get(be, ("gone", None)) for be in bearings}


def _stream(*words) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(w) % 2**32 for w in words])))


class MotionLoop:
    """The cell of ``b`` bearings, localized once (camera seed), AR at the collision level; :meth:`run`
    executes one closed-loop run, :meth:`baseline` the first plan with no deviation."""

    def __init__(self, num_bearings: int, scene: Scene, config: SearchConfig, failure_model=(), slip: float = 0.0,
                 settings: MotionSettings = MotionSettings(), camera_seed: int = 0, jitter_m: float = 0.003,
                 world_seed: int = 1, engine: str = "auto", policy: str = "reuse", search_tries: int = 3):
        self.b, self.nominal_scene, self.config, self.slip = num_bearings, scene, config, float(slip)
        self.failure = dict(failure_model)
        self.settings, self.world_seed, self.engine = settings, world_seed, engine
        self.policy, self.search_tries = policy, search_tries
        self.task = bearing_task(num_bearings, hi_capacity_one=True)
        self.bearings = [f"be{i}" for i in range(1, num_bearings + 1)]
        self.atom = {name: i for i, name in enumerate(self.task.atoms)}
        placement = default_placement(num_bearings)
        loc = localize(scene, placement, seed=camera_seed, jitter_m=jitter_m)
        if loc.not_found or loc.unmatched:
            raise ValueError(f"camera seed {camera_seed}: not detected: {', '.join(loc.not_found) or 'a blob near no spot'}")
        detections = parse_detections(detections_text(loc.detections, scene.name, {"seed": camera_seed}))
        self.scene0 = apply_detections(scene, detections, placement)
        t0 = time.perf_counter()
        self.reduction0, table = bearing_reduction(self.task, num_bearings, self.scene0, ar_level="collision")
        gas = global_actions(self.scene0, num_bearings)
        self.candidates0 = {ga.name: feasible_candidates(ga, table, i) for i, ga in enumerate(gas)}
        self.ar_s = time.perf_counter() - t0
        self.true0 = {be: tf.frame_from_z_and_x(np.array(UP), (1.0, 0.0, 0.0), np.asarray(p, dtype=float))
                      for be, p in loc.true_xyz.items()}
        self.resting_places = resting_places(self.task, self.scene0, num_bearings)
        self.model = CollisionModel(self.scene0)  # the planner's (the bearings are passed per check)
        self.recheck_model = CollisionModel(scene)  # the re-check's own
        self._memo: dict = {}
        self._first = None

    # --- planning ------------------------------------------------------------------------------------
    def _search(self, state, scene, reduction, seed):
        at = dataclasses.replace(self.task, init=state.copy())
        for t in range(self.search_tries):
            cfg = self.config.replace(seed=(seed + 104729 * t) % 2**32)
            try:
                outcome = plan_task(at, cfg, engine=self.engine, bearings=self.b, scene=scene, reduction=reduction)
            except Exception as err:  # UnsolvableError: the goal is unreachable from the observed state
                return None, str(err)
            if outcome.result.solved:
                return outcome, ""
        return None, f"no plan from the observed state within {self.config.max_nodes} nodes ({self.search_tries} seeds)"

    def first_plan(self):
        if self._first is None:
            self._first = self._search(self.task.init, self.scene0, self.reduction0, self.config.seed or 0)
        return self._first

    def _update_ar(self, scene, reduction, candidates, spot):
        """AR redone for the global actions at ``spot`` (its pose changed): their IK and collision level."""
        gas = global_actions(scene, self.b)
        changed = [ga for ga in gas if ga.place == spot]
        table = solve_feasibility(scene, changed)
        refined = refine_feasibility(scene, changed, table, "collision", model=self.model,
                                     resting_places=self.resting_places, num_spots=self.b)
        feasible = reduction.global_feasible.copy()
        clear = list(reduction.global_clear or ((),) * reduction.num_globals)
        candidates = dict(candidates)
        for j, ga in enumerate(changed):
            g = reduction.global_names.index(ga.name)
            feasible[g] = bool(table.feasible[j] and refined.feasible[j])
            clear[g] = refined.clear[j]
            candidates[ga.name] = feasible_candidates(ga, table, j)
        reduction = replace(reduction, global_feasible=feasible, global_clear=tuple(clear) if any(clear) else ())
        return reduction, candidates, len(changed)

    # --- one run ---------------------------------------------------------------------------------------
    def baseline(self) -> MotionRunRecord:
        """The first plan executed with no deviation (the reference for extra actions and time)."""
        return self.run(-1, deviations=False)

    def run(self, run: int, deviations: bool = True) -> MotionRunRecord:
        t0 = time.perf_counter()
        rec = MotionRunRecord(run)
        rng = _stream(self.world_seed, run + 1, WORLD_STREAM)
        task, b = self.task, self.b
        state = task.init.copy()
        scene, reduction, candidates = self.scene0, self.reduction0, self.candidates0
        q = {r: HOME_Q.copy() for r in scene.robots}
        true_rest = dict(self.true0)  # bearing -> world pose where it truly lies
        true_held: dict = {}  # bearing -> Attachment (truth)
        believed_held: dict = {}  # bearing -> Attachment (what the planner believes)
        segments: list[ExecutedSegment] = []
        outcome, why = self.first_plan()
        rec.first_plan_length = len(outcome.plan) if outcome is not None else 0
        limit = 20 * max(rec.first_plan_length, 10) + 100
        executed = 0
        while outcome is not None:
            plan = list(outcome.plan)
            path = [state]
            for a in plan:
                path.append(task.successor(path[-1], a))
            position, deviated = 0, False
            while position < len(plan) and executed < limit:
                a = plan[position]
                request = self._request(executed, a, state, scene, candidates, q, believed_held)
                try:
                    motion = self._plan_step(request, scene)
                except MotionPlanningError as err:
                    rec.reason = f"motion planning failed: {err}"
                    outcome = None
                    break
                executed += 1
                rec.actions += 1
                held_here = [att for att in true_held.values() if att.robot in request.robots]
                slip_at = None
                if deviations and self.slip > 0 and held_here:
                    holder = held_here[0].robot
                    transit = [k for k, ph in enumerate(motion.phases) if ph == f"transit:{holder}"]
                    if transit and rng.random() < self.slip:
                        slip_at = self._slip_point(motion, transit, rng)
                if slip_at is not None:  # the step stops where the bearing slipped
                    k, frac = slip_at
                    wp = motion.waypoints
                    q_slip = wp[k] + frac * (wp[k + 1] - wp[k])
                    cut = np.vstack([wp[:k + 1], q_slip[None]])
                    phases = motion.phases[:k] + (motion.phases[k],)
                    world = (tuple(true_held.values()), dict(true_rest))
                    self._keep(segments, request, cut, phases, world, world, q)
                    rec.motion_s += float(np.sum(segment_durations(cut))) if len(cut) > 1 else 0.0
                    for i, r in enumerate(request.robots):
                        q[r] = q_slip[6 * i: 6 * i + 6]
                    att = held_here[0]
                    fell = tool0_world(scene, att.robot, q[att.robot]) @ att.offset
                    spot = self._landing_spot(task, state, fell[:3, 3], true_rest, rng)
                    rec.slips += 1
                    if spot is None:
                        rec.reason = "a slipped bearing found no free spot to land on"
                        outcome = None
                        break
                    spot_name, pose = spot
                    del true_held[att.bearing]
                    true_rest[att.bearing] = pose
                    # observe: the gripper is empty; the cameras find where the bearing went
                    seen = self._relocalize(att.bearing, scene, state, true_rest, rng, believed_held)
                    rec.relocalizations += 1
                    if isinstance(seen, str):
                        rec.reason = seen
                        outcome = None
                        break
                    observed_spot, place = seen
                    rec.events.append({"step": executed, "event": "slip", "bearing": att.bearing, "robot": att.robot,
                                       "action": task.action_names[a], "landed_on": spot_name,
                                       "detected_on": observed_spot,
                                       "detection_error_mm": round(1e3 * float(np.linalg.norm(
                                           place.position[:2] - pose[:3, 3][:2])), 3)})
                    believed_held.pop(att.bearing, None)
                    state = self._observed_slip(state, att.robot, att.bearing, observed_spot)
                    scene = scene.with_spot_poses({observed_spot: place}, f"slip:{run}:{executed}")
                    reduction, candidates, n = self._update_ar(scene, reduction, candidates, observed_spot)
                    rec.ar_updates += n
                    deviated = True
                    break
                # the whole step ran; the world decides its symbolic outcome
                world_before = (tuple(true_held.values()), dict(true_rest))
                rec.motion_s += motion.duration
                fails = deviations and rng.random() < self.failure.get(task.action_schemas[a], 0.0)
                before = state
                state = before if fails else task.successor(before, a)
                rec.shutter_failures += bool(fails)
                grasp_q = self._grasp_q(motion)
                self._physical_effect(task, before, state, request, grasp_q, scene, true_held, true_rest,
                                      believed_held)
                self._keep(segments, request, motion.waypoints, motion.phases, world_before,
                           (tuple(true_held.values()), dict(true_rest)), q)
                end = motion.waypoints[-1]
                for i, r in enumerate(request.robots):
                    q[r] = end[6 * i: 6 * i + 6]
                position += 1
                if fails:
                    rec.events.append({"step": executed, "event": "failed", "action": task.action_names[a]})
                if not np.array_equal(state, path[position]):
                    matches = [k for k, s in enumerate(path) if np.array_equal(s, state)] if self.policy == "reuse" else []
                    if matches:
                        position = matches[-1]
                        rec.resumed += 1
                        continue
                    deviated = True
                    break
            if outcome is None:
                break
            if bool(((state & task.goal) == task.goal).all()):
                rec.success, rec.reason = True, "goal reached"
                break
            if executed >= limit:
                rec.reason = f"step limit of {limit} actions reached"
                break
            if not deviated:
                rec.reason = "the plan ended without the goal (a bug)"
                break
            rec.replans += 1
            outcome, why = self._search(state, scene, reduction,
                                        (self.config.seed or 0) + 7919 * (run + 1) + 104729 * self.search_tries * rec.replans)
            if outcome is None:
                rec.reason = why
        if outcome is None and not rec.reason:
            rec.reason = why
        # the independent re-check of everything that was executed, in the true world
        for seg in segments:
            hit, count = self._recheck(seg)
            rec.recheck_configurations += count
            if hit is not None:
                rec.collisions.append(f"step {seg.step} {seg.action} {seg.phase}: {hit[2][0]} hits {hit[2][1]}")
        if rec.collisions and rec.success:
            rec.success, rec.reason = False, f"the re-check found {len(rec.collisions)} colliding segment(s)"
        rec.wall_s = time.perf_counter() - t0
        return rec

    # --- pieces of a run -----------------------------------------------------------------------------
    def _believed_resting(self, state, scene) -> dict:
        places = scene.places(self.b)
        out = {}
        for be, (kind, where) in bearing_locations(self.task, state, self.bearings).items():
            if kind == "at":
                out[be] = place_frame(places[where])
        return out

    def _request(self, index, a, state, scene, candidates, q, believed_held) -> StepRequest:
        task, b = self.task, self.b
        schema, args = task.action_schemas[a], task.action_args[a]
        needs = needed_globals(scene, schema, args, b)
        bearing = next((x for x in args if x in self.bearings), None)
        where = bearing_locations(task, state, self.bearings)
        holder = where[bearing][1] if bearing is not None and where[bearing][0] == "held" else None
        robots = tuple(sorted(dict.fromkeys(r for r, _, _ in needs), key=lambda r: r != holder))
        targets = {r: candidates[global_name(r, place, grasp)] for r, place, grasp in needs}
        supports = {support_of(scene, place) for _, place, _ in needs}
        resting_before = self._believed_resting(state, scene)
        held_before = tuple(believed_held.values())
        # the world after the effect, as the plan predicts it
        after = task.successor(state, a)
        resting_after = self._believed_resting(after, scene)
        held_after = dict(believed_held)
        if bearing is not None:
            now = bearing_locations(task, after, self.bearings)[bearing]
            if now[0] == "held" and now[1] != holder:  # picked or handed over: where the grasp puts it
                place = next(p for r, p, _ in needs if r == now[1])
                pose = place_frame(scene.places(b)[place])
                base = scene.robots[now[1]].base
                held_after[bearing] = Attachment(now[1], bearing, tf.invert(base @ targets[now[1]][0]) @ pose)
            elif now[0] != "held":
                held_after.pop(bearing, None)
        return StepRequest(index, task.action_names[a], robots, start={r: np.asarray(v) for r, v in q.items()},
                           targets=targets, held_before=held_before, held_after=tuple(held_after.values()),
                           resting_before=resting_before, resting_after=resting_after, bearing=bearing,
                           support=next(iter(supports)) if len(supports) == 1 else None)

    def _plan_step(self, request: StepRequest, scene) -> StepMotion:
        key = (request.index, request.name, scene.content_hash,
               tuple((r, np.asarray(v).tobytes()) for r, v in sorted(request.start.items())),
               tuple((h.robot, h.bearing, np.asarray(h.offset).tobytes()) for h in request.held_before),
               tuple((n, p.tobytes()) for n, p in sorted(request.resting_before.items())))
        if key not in self._memo:
            if len(self._memo) >= PLAN_MEMO:
                self._memo.clear()
            self._memo[key] = plan_step(self.model, request, self.settings)
        return self._memo[key]

    @staticmethod
    def _grasp_q(motion: StepMotion) -> dict:
        k = motion.phases.index("dwell")
        wp = motion.waypoints[k]
        return {r: wp[6 * i: 6 * i + 6] for i, r in enumerate(motion.robots)}

    def _slip_point(self, motion: StepMotion, transit: list[int], rng) -> tuple[int, float]:
        """(segment, fraction) drawn uniformly along the joint path of the transit segments."""
        wp = motion.waypoints
        lengths = np.array([float(np.max(np.abs(wp[k + 1] - wp[k]))) for k in transit])
        s = rng.random() * float(lengths.sum())
        for k, length in zip(transit, lengths):
            if s <= length or k == transit[-1]:
                return k, min(1.0, s / length) if length > 0 else 0.0
            s -= length
        return transit[-1], 1.0

    def _landing_spot(self, task, state, xyz, true_rest, rng):
        """(spot, true pose) where a bearing that slipped at ``xyz`` comes to rest (see the module docstring)."""
        scene, b = self.nominal_scene, self.b
        where = bearing_locations(task, state, self.bearings)
        taken = {p for kind, p in where.values() if kind == "at"}

        def table_distance(t):
            off = np.maximum(np.abs(np.asarray(xyz[:2]) - t.center[:2]) - np.asarray(t.size[:2]) / 2, 0.0)
            return float(np.linalg.norm(off))

        lift = np.array([0.0, 0.0, scene.bearing.width / 2])
        for table in sorted(scene.tables.values(), key=table_distance):
            spots = [(table.spot_name(k), table.spot_surface(k) + lift) for k in range(1, b + 1)
                     if table.spot_name(k) not in taken]
            for name, centre in sorted(spots, key=lambda s: float(np.linalg.norm(s[1][:2] - xyz[:2]))):
                for _ in range(100):
                    angle, radius = rng.uniform(0.0, 2 * math.pi), SLIP_JITTER_M * math.sqrt(rng.uniform())
                    p = centre + radius * np.array([math.cos(angle), math.sin(angle), 0.0])
                    if all(np.linalg.norm(p[:2] - pose[:3, 3][:2]) >= scene.bearing.outer_diameter + MIN_GAP_M
                           for pose in true_rest.values()):
                        return name, tf.frame_from_z_and_x(np.array(UP), (1.0, 0.0, 0.0), p)
        return None

    def _relocalize(self, lost: str, scene, state, true_rest, rng, believed_held):
        """``(spot, Place)`` where the cameras find ``lost``, or a reason (a string)."""
        on_tables = {be: pose[:3, 3] for be, pose in true_rest.items()
                     if any(np.all(np.abs(pose[:3, 3][:2] - t.center[:2]) <= np.asarray(t.size[:2]) / 2)
                            for t in scene.tables.values())}
        seen = look(self.nominal_scene, on_tables, seed=int(rng.integers(2**31)))
        places = scene.places(self.b)
        where = bearing_locations(self.task, state, self.bearings)
        expected = {be: places[p].position for be, (kind, p) in where.items()
                    if kind == "at" and p != "hi" and be != lost}
        gate = float(np.linalg.norm(next(iter(self.nominal_scene.tables.values())).spacing)) / 2
        found, missing = match([s.xyz for _, s in seen], expected, gate)
        if missing:
            return f"re-localization: {', '.join(missing)} not seen where believed"
        used = {id(v) for v in found.values()}
        new = [s for _, s in seen if id(s.xyz) not in used]
        if len(new) != 1:
            return f"re-localization: {len(new)} unexplained detections after {lost} slipped (one expected)"
        s = new[0]
        lift = np.array([0.0, 0.0, self.nominal_scene.bearing.width / 2])
        spots = [(t.spot_name(k), t.spot_surface(k) + lift) for t in self.nominal_scene.tables.values()
                 for k in range(1, self.b + 1)]
        spot, centre = min(spots, key=lambda sp: float(np.linalg.norm(sp[1][:2] - s.xyz[:2])))
        if float(np.linalg.norm(centre[:2] - s.xyz[:2])) > gate or any(kind == "at" and p == spot for kind, p in where.values()):
            return f"re-localization: {lost} seen at ({s.xyz[0]:.3f}, {s.xyz[1]:.3f}), on no free spot"
        return spot, Place(spot, np.asarray(s.xyz, dtype=np.float64), np.asarray(s.axis, dtype=np.float64))

    def _observed_slip(self, state, robot, bearing, spot):
        atoms = set(bits.unpack(state))
        for name in (f"(holding-top {robot} {bearing})", f"(holding-side {robot} {bearing})", f"(clear {spot})"):
            atoms.discard(self.atom.get(name, -1))
        atoms |= {self.atom[f"(free {robot})"], self.atom[f"(on {bearing} {spot})"]}
        return bits.pack(sorted(atoms), self.task.num_words)

    def _physical_effect(self, task, before, after, request, grasp_q, scene, true_held, true_rest, believed_held):
        """Move the bearing the step handled as the observed outcome says, in the truth and in the belief."""
        be = request.bearing
        if be is None:
            return
        was = bearing_locations(task, before, self.bearings)[be]
        now = bearing_locations(task, after, self.bearings)[be]
        if was == now:
            return
        if was[0] == "held":  # where the bearing is at the effect: in the old holder's gripper
            world_true = tool0_world(scene, was[1], grasp_q[was[1]]) @ true_held.pop(be).offset
            world_believed = tool0_world(scene, was[1], grasp_q[was[1]]) @ believed_held.pop(be).offset
        else:
            world_true = true_rest.pop(be)
            world_believed = self._believed_resting(before, scene)[be]
        if now[0] == "held":
            inv = tf.invert(tool0_world(scene, now[1], grasp_q[now[1]]))
            true_held[be] = Attachment(now[1], be, inv @ world_true)
            believed_held[be] = Attachment(now[1], be, inv @ world_believed)
        elif now[0] == "at":
            true_rest[be] = world_true
        # gone: on the belt, out of the cell

    def _keep(self, segments, request, waypoints, phases, world_before, world_after, q):
        """Store the executed segments of a step, one per run of one phase, each with the true world it
        ran in: ``world_after`` (held, resting) for the retreat, ``world_before`` for the rest."""
        robots = request.robots
        fixed = {r: np.asarray(v).copy() for r, v in q.items() if r not in robots}
        contacts = tuple(allowed_contacts(request, robots, self.settings))
        start = 0
        for k in range(1, len(phases) + 1):
            if k == len(phases) or phases[k] != phases[start]:
                phase = phases[start]
                held, resting = world_after if phase == "retreat" else world_before
                segments.append(ExecutedSegment(request.index + 1, request.name, phase, robots,
                                                np.asarray(waypoints[start:k + 1]).copy(), fixed, held, resting,
                                                () if phase.startswith("transit") else contacts))
                start = k

    def _recheck(self, seg: ExecutedSegment):
        checker = self.recheck_model.checker(list(seg.robots), fixed_q=seg.fixed_q, held=seg.held,
                                             resting=seg.resting, allowed=seg.allowed)
        return recheck_path(checker, seg.path, RECHECK_DEG)

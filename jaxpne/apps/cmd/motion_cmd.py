"""``jaxpne motion``: a found plan as collision-free, timed joint trajectories per step (traj.json).

The plan is validated and turned into the playback's timeline (:func:`jaxpne.apps.playback.replay.prepare`:
per step the moving robots' start, approach and grasp configurations and where every bearing is);
each step then goes to :func:`kinematics.motion.step_motion.plan_step` (OMPL + coal + ruckig). The file written:

    {"format": "jaxpne-trajectory-1", "num_bearings": B, "scene": ..., "seed": S, "planner": ...,
     "joint_names": [...], "limits": {"max_velocity": [...], "max_acceleration": [...]},
     "steps": [{"step": 1, "action": "(pick-top r1 be1 t1-s1)", "robots": ["r1"],
                "waypoints": [[q...], ...], "times": [...], "phases": [...], "effect_time": t,
                "plan_time_s": ..., "checks": ...}, ...]}

``waypoints[k]`` holds the moving robots' joints (6 per robot, in ``robots`` order); the path is the
polyline through them, each segment timed rest to rest (so it is followed exactly).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from jaxpne.core.errors import PlanningInputError
from kinematics.model import transforms as tf

FORMAT = "jaxpne-trajectory-1"


@dataclass(frozen=True, eq=False)
class MotionResult:
    names: tuple[str, ...]
    num_bearings: int
    steps: tuple  # kinematics.motion.step_motion.StepMotion per plan step
    settings: object
    total_s: float  # wall time of the whole planning
    failures: tuple = ()  # MotionPlanningError per step that failed (only with keep_going)

    def to_json(self) -> dict:
        from kinematics.model import ur3e
        from kinematics.motion.timing import MAX_ACCELERATION, MAX_VELOCITY

        return {
            "format": FORMAT, "num_bearings": self.num_bearings, "seed": self.settings.seed,
            "planner": self.settings.planner, "resolution_deg": self.settings.resolution_deg,
            "joint_names": list(ur3e.JOINT_NAMES),
            "limits": {"max_velocity": MAX_VELOCITY.tolist(), "max_acceleration": MAX_ACCELERATION.tolist()},
            "plan_time_s": self.total_s,
            "steps": [{"step": s.index + 1, "action": s.name, "robots": list(s.robots),
                       "waypoints": s.waypoints.tolist(), "times": s.times.tolist(), "phases": list(s.phases),
                       "effect_time": s.effect_time, "plan_time_s": s.plan_time_s, "checks": s.checks}
                      for s in self.steps],
        }


def _bearings_at(timeline, t: float):
    """``(held attachments, resting poses)`` of every bearing at time ``t`` of the timeline."""
    from kinematics.motion.collision import Attachment

    held, resting = [], {}
    for bearing in timeline.bearings:
        holder = timeline.holder_at(bearing, t)
        pose = timeline.bearing_pose(bearing, t)
        if holder is None:
            resting[bearing] = pose
        else:
            held.append(Attachment(holder, bearing, tf.invert(timeline.tool0_world(holder, t)) @ pose))
    return tuple(held), resting


def step_requests(playback) -> list:
    """One :class:`kinematics.motion.step_motion.StepRequest` per plan step, from the playback's timeline."""
    from jaxpne.apps.playback.keyframes import AT_TARGET, parse_action
    from kinematics.motion.ar_levels import feasible_candidates, support_of
    from kinematics.cell.global_actions import global_actions, global_name, needed_globals
    from kinematics.ik.batched_ik import solve_feasibility
    from kinematics.motion.step_motion import StepRequest

    tl, scene = playback.timeline, playback.scene
    gas = global_actions(scene, playback.num_bearings)
    table = solve_feasibility(scene, gas)
    # the table's choice first, then the other IK-feasible spins in order (all differ only by a spin
    # about the bearing axis, so the bearing sits the same in the gripper)
    candidates = {ga.name: feasible_candidates(ga, table, i) for i, ga in enumerate(gas)}
    out = []
    for step in tl.steps:
        dt = step.end - step.start
        t_grasp = step.start + AT_TARGET * dt
        schema, args = parse_action(step.name)
        needs = needed_globals(scene, schema, args, playback.num_bearings)
        supports = {support_of(scene, place) for _, place, _ in needs}
        before = _bearings_at(tl, t_grasp)
        after = _bearings_at(tl, step.end - 1e-9)
        # the giver of a handover (the robot holding the bearing) moves first
        robots = tuple(sorted(step.robots, key=lambda r: tl.holder_at(step.bearing, step.start) != r))
        out.append(StepRequest(
            step.index, step.name, robots,
            start={r: tl.q_at(r, step.start) for r in tl.robots},
            targets={r: candidates[global_name(r, place, grasp)] for r, place, grasp in needs},
            held_before=before[0], held_after=after[0], resting_before=before[1], resting_after=after[1],
            bearing=step.bearing, support=next(iter(supports)) if len(supports) == 1 else None))
    return out


def plan_motion(plan_names, num_bearings: int, scene=None, settings=None, steps=None, model=None,
                keep_going: bool = False, progress=None, parallel: bool = False) -> MotionResult:
    """Plan every step of a (validated) plan; raises :class:`kinematics.motion.step_motion.MotionPlanningError`.

    ``steps``: only these 0-based step indices (default all); ``model``: a ready collision model;
    ``keep_going``: record a failing step in ``failures`` and go on (its robots stay where they
    were) instead of raising; ``progress(done, total)``: called after each step; ``parallel``: find
    the next step's grasp choice in a child process while a step's transits are planned
    (:mod:`kinematics.motion.choice_prefetch`; the same result, on two cores).
    """
    from jaxpne.apps.playback.replay import prepare
    from kinematics.motion.choice_prefetch import ChoicePrefetch, first_choice, start_after
    from kinematics.motion.collision import CollisionModel
    from kinematics.motion.step_motion import MotionPlanningError, MotionSettings, plan_step

    t0 = time.perf_counter()
    settings = settings or MotionSettings()
    playback = prepare(plan_names, num_bearings, scene)
    model = model or CollisionModel(playback.scene)
    requests = step_requests(playback)
    planned = [r for r in requests if steps is None or r.index in steps]
    following = dict(zip((r.index for r in planned), planned[1:]))  # step -> the next step to plan
    prefetch = ChoicePrefetch(playback.scene, settings) if parallel and len(planned) > 1 else None
    current = dict(requests[0].start) if requests else {}
    motions, failures = [], []
    try:
        for r in requests:
            r = replace(r, start=dict(current))  # where the previous planned step left the robots
            motion = None
            if steps is None or r.index in steps:
                first = None
                if prefetch is not None:  # the next step's choice, from where this one's first choice ends
                    first = prefetch.take(r) or first_choice(model, r, settings)
                    if first is not None and r.index in following:
                        prefetch.ask(following[r.index], start_after(r, first))
                try:
                    motion = plan_step(model, r, settings, first=first)
                except MotionPlanningError as err:
                    if not keep_going:
                        raise
                    failures.append(err)
            if motion is not None:
                motions.append(motion)
                end = motion.waypoints[-1]
                for k, robot in enumerate(r.robots):
                    current[robot] = end[6 * k: 6 * k + 6]
            elif steps is not None and r.index not in steps:
                for robot in r.robots:  # a step left out: its robots go where the timeline puts them
                    current[robot] = playback.timeline.q_at(robot, playback.timeline.steps[r.index].end)
            # a failed step (keep_going): its robots stay where they were
            if progress is not None:
                progress(r.index + 1, len(requests))
    finally:
        if prefetch is not None:
            prefetch.close()
    motions = tuple(motions)
    return MotionResult(playback.names, num_bearings, motions, settings, time.perf_counter() - t0, tuple(failures))


def load_trajectory(path, num_steps: int | None = None) -> dict:
    """Read a traj.json (bad JSON, wrong format or shapes: :class:`PlanningInputError` naming the file)."""
    path = Path(path)
    if not path.is_file():
        raise PlanningInputError("no such trajectory file", str(path))
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise PlanningInputError(f"invalid JSON trajectory: {e}", str(path)) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("steps"), list):
        raise PlanningInputError(f'not a trajectory file (needs "format": "{FORMAT}" and "steps")', str(path))
    for k, s in enumerate(data["steps"], start=1):
        try:
            q = np.asarray(s["waypoints"], dtype=np.float64)
            t = np.asarray(s["times"], dtype=np.float64)
            ok = (q.ndim == 2 and q.shape[1] == 6 * len(s["robots"]) and t.shape == (len(q),)
                  and np.all(np.isfinite(q)) and np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0)
                  and len(s["phases"]) == len(q) - 1)
        except (KeyError, TypeError, ValueError):
            ok = False
        if not ok:
            raise PlanningInputError(f"step {k}: waypoints, times, phases or robots malformed", str(path))
    if num_steps is not None and len(data["steps"]) != num_steps:
        raise PlanningInputError(f"{len(data['steps'])} steps, the plan has {num_steps}", str(path))
    return data


def motion_main(args) -> int:
    """``jaxpne motion PLAN [--bearings B] [--scene F] [--detections F] [--out traj.json] [--seed S] [--planner P]``."""
    from jaxpne.apps.cmd import arg_types
    from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK
    from jaxpne.core.inputs import check_output_file, write_output_text
    from jaxpne.apps.playback.plan_input import load_plan
    from kinematics.motion.step_motion import MotionPlanningError, MotionSettings
    from kinematics.cell.scene import max_bearings

    scene = arg_types.load_scene_checked(args.scene)
    arg_types.check_bearings(args.bearings, scene)
    if args.out is not None:
        check_output_file(args.out, "--out")  # before the work
    plan = load_plan(args.plan, args.bearings, max_bearings=max_bearings(scene))
    if getattr(args, "detections", None) is not None:  # the bearings where the cameras saw them
        from jaxpne.problems.bearing import default_placement
        from jaxpne.apps.cmd.localize_cmd import detected_scene

        scene = detected_scene(args.detections, scene, default_placement(plan.num_bearings), plan.num_bearings)
    settings = MotionSettings(seed=args.seed, planner=args.planner, resolution_deg=args.resolution_deg)
    try:
        result = plan_motion(plan.names, plan.num_bearings, scene, settings)
    except MotionPlanningError as err:
        print(f"jaxpne: motion planning failed: {err}")
        return EXIT_NO_PLAN
    except PlanningInputError as err:  # the library names the plan "<plan>": name the file instead
        if err.file in (None, "<plan>"):
            raise PlanningInputError(err.detail, plan.source, err.line, err.column) from None
        raise
    except ValueError as err:
        raise PlanningInputError(str(err), plan.source) from None
    times = np.array([s.plan_time_s for s in result.steps])
    print(f"{len(result.steps)} steps planned collision-free in {result.total_s:.1f} s "
          f"(per step: median {np.median(times):.2f} s, worst {times.max():.2f} s); "
          f"{sum(s.duration for s in result.steps):.1f} s of motion")
    if args.out:
        out = write_output_text(args.out, json.dumps(result.to_json()), "--out")
        print(f"wrote {out}")
    return EXIT_OK

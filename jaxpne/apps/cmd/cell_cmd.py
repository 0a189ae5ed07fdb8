"""``jaxpne cell --bearings B --out DIR``: the whole cell in one command.

Stages, each writing its output into ``DIR`` (atomically) and each reading back the previous stage's
file, so that every intermediate file is what the stand-alone commands read (``jaxpne localize`` ->
``plan --detections`` -> ``motion`` -> ``replay --traj``):

1. ``localize``: the simulated depth cameras over the tables -> ``detections.json``;
2. ``plan``: the scene with the detected poses, AR at the ``collision`` level, the consistent reading
   of the task (``--reading``), the search -> ``plan.json`` (``jaxpne plan --json``'s content);
3. ``motion``: every step motion-planned and time-parameterized (ruckig) -> ``traj.json``;
4. ``playback``: the self-contained HTML playback on the trajectories -> ``playback.html``;
5. ``report.json``: per-stage wall times, D, L, steps motion-planned, checked configurations.

A plan found under the collision level must be executable: a step that cannot be motion-planned is a
fault of the conditions the planner was given, not of the user's input, so it exits 70 naming the
step, the robot, the colliding bodies and the precondition the planner should have had (the atom that
put the obstacle there), with ``report.json`` written all the same.
"""

from __future__ import annotations

import io
import json
import sys
import time
from pathlib import Path

from jaxpne.apps.cmd import arg_types
from jaxpne.core.errors import EXIT_INTERNAL, EXIT_NO_PLAN, EXIT_OK

FILES = {"detections": "detections.json", "plan": "plan.json", "traj": "traj.json",
         "playback": "playback.html", "report": "report.json"}
STAGES = ("localize", "plan", "motion", "playback")


class StageClock:
    """One progress line per stage on stderr (``[k/n] stage: what``), and each stage's wall time."""

    def __init__(self, quiet: bool = False):
        self.quiet, self.times, self.start = quiet, {}, time.perf_counter()
        self._stage, self._t0 = None, 0.0

    def begin(self, stage: str, what: str) -> None:
        self._stage, self._t0 = stage, time.perf_counter()
        self.say(f"[{STAGES.index(stage) + 1}/{len(STAGES)}] {stage}: {what}")

    def end(self, summary: str) -> None:
        self.times[self._stage] = round(time.perf_counter() - self._t0, 3)
        self.say(f"[{STAGES.index(self._stage) + 1}/{len(STAGES)}] {self._stage}: {summary} "
                 f"({self.times[self._stage]:.1f} s)")

    def say(self, message: str) -> None:
        if not self.quiet:
            print(f"jaxpne: cell: {message}", file=sys.stderr, flush=True)

    def bar(self, total: int):
        """A progress callback ``(done, total)`` for the motion stage (a tqdm bar on stderr)."""
        if self.quiet:
            return None
        from tqdm import tqdm

        bar = tqdm(total=total, desc="jaxpne: cell: motion", unit="step", file=sys.stderr, leave=False)

        def update(done: int, _total: int) -> None:
            bar.update(done - bar.n)
            if done >= _total:
                bar.close()
        return update


def spare_core() -> bool:
    """Whether a core is free for the motion stage's child processes (the labels, the next step's grasp
    choice): the other work on the machine (the one-minute load average, which this process has added
    little to yet) leaves a core idle besides this process's. Where it does not, the children only take
    CPU from this process (b = 9 on 2 cores: the motion stage 21 s wall with them at load 1.6, 13 s
    without at load 2.1); the results are the same either way."""
    import os

    cores = os.cpu_count() or 1
    try:
        load = os.getloadavg()[0]
    except OSError:  # no load average to be had
        load = 0.0
    return cores > 1 and load < cores - 1


def missing_precondition(task, plan_indices, step: int, pairs, scene, num_bearings: int) -> list[str]:
    """The atoms true before 0-based ``step`` that put a colliding body of ``pairs`` (colliding pairs;
    a body that is a resting bearing) where it is: the planner should have had ``(not atom)`` as a precondition of that step. Empty when
    no colliding body is a bearing lying somewhere (then the global action itself should have been
    found infeasible)."""
    from jaxpne.core import bits
    from jaxpne.planning.kinematic_reduction import bearing_atoms

    state = task.init.copy()
    for a in plan_indices[:step]:
        state = task.successor(state, a)
    true = set(bits.unpack(state))
    bodies = {str(body) for pair in pairs for body in pair}
    atoms = bearing_atoms(task, scene, num_bearings, scene.places(num_bearings))
    out = set()
    for xs in atoms.values():
        for x in xs:
            if x in true and bodies & set(task.atoms[x].strip("()").split()[1:]):
                out.add(task.atoms[x])
    return sorted(out)


def cell_main(args) -> int:
    from jaxpne.apps.cmd.localize_cmd import detected_scene
    from jaxpne.apps.cmd.motion_cmd import plan_motion
    from jaxpne.apps.cmd.plan_cmd import search_config
    from jaxpne.apps.playback.label_prefetch import LabelPrefetch
    from jaxpne.apps.playback.scene_graph import LabelText
    from jaxpne.apps.playback.plan_input import initial_spots, load_plan
    from jaxpne.core.inputs import check_output_dir, write_output_text
    from jaxpne.core.limits import check_search_memory
    from jaxpne.planning.planner import plan_task
    from jaxpne.problems.bearing import bearing_task, default_placement, reading_capacity_one
    from kinematics.cell.detections import detections_text
    from kinematics.cell.localization import localize
    from kinematics.motion.step_motion import MotionPlanningError, MotionSettings

    scene = arg_types.load_scene_checked(args.scene)
    arg_types.check_bearings(args.bearings, scene)
    out = check_output_dir(args.out, "--out")
    out.mkdir(parents=True, exist_ok=True)
    paths = {k: out / name for k, name in FILES.items()}
    for path in paths.values():  # a file of an earlier run must not pass for this run's (after a failure)
        path.unlink(missing_ok=True)
    b = args.bearings
    clock = StageClock(args.quiet)
    report = {"format": "jaxpne-cell-report-1", "bearings": b, "reading": args.reading, "mode": args.mode,
              "ar_level": "collision", "camera_seed": args.camera_seed, "motion_seed": args.motion_seed,
              "files": {k: p.name for k, p in paths.items()}}

    labels = None  # the step labels' LabelPrefetch, once the plan is known

    def finish(status: str, code: int) -> int:
        if labels is not None:
            labels.close()
        report.update(status=status, stage_s=clock.times, total_s=round(time.perf_counter() - clock.start, 3))
        write_output_text(paths["report"], json.dumps(report, indent=1) + "\n", "--out")
        clock.say(f"{status}; wrote {paths['report']}")
        return code

    # 1. localize
    placement = default_placement(b)
    clock.begin("localize", f"{b} bearing(s), camera seed {args.camera_seed}")
    loc = localize(scene, placement, seed=args.camera_seed, jitter_m=args.jitter_mm / 1e3)
    meta = {"simulated": True, "seed": args.camera_seed, "jitter_m": args.jitter_mm / 1e3}
    write_output_text(paths["detections"], detections_text(loc.detections, scene.name, meta), "--out")
    report["detected"] = len(loc.detections)
    clock.end(f"{len(loc.detections)} of {b} detected")
    if loc.not_found or loc.unmatched:
        report["not_detected"] = list(loc.not_found)
        return finish(f"not detected: {', '.join(loc.not_found) or 'a bearing near no spot'}", EXIT_NO_PLAN)

    # 2. plan, on the scene read back from the detections file
    clock.begin("plan", f"AR at the collision level on the detected poses, --mode {args.mode}")
    task = bearing_task(b, hi_capacity_one=reading_capacity_one(args.reading))
    config = search_config(args)
    check_search_memory(task, config.max_nodes)
    det_scene = detected_scene(paths["detections"], scene, initial_spots(task), b)
    outcome = plan_task(task, config, engine=args.engine, bearings=b, scene=det_scene, ar_level="collision")
    r = outcome.result
    report.update(D=r.D, solved=bool(r.solved), N=task.num_subgoals, I=r.I, A=r.A,
                  conditioned=outcome.reduction.num_conditioned if outcome.reduction is not None else 0)
    if not r.solved:
        clock.end(f"no plan ({r.reason}, {r.D} nodes)")
        return finish(f"no plan: {r.reason} after {r.D} nodes", EXIT_NO_PLAN)
    write_output_text(paths["plan"], json.dumps(outcome.to_dict(), indent=2) + "\n", "--out")
    report["L"] = len(outcome.plan)
    clock.end(f"D = {r.D}, L = {len(outcome.plan)}")

    # 3. motion and timing, on the plan read back from plan.json
    plan = load_plan(paths["plan"], b)
    parallel = spare_core()
    if parallel and not args.no_html:  # the step-label panels, rendered on the other core meanwhile
        labels = LabelPrefetch([LabelText(name) for name in plan.names])
    clock.begin("motion", f"{len(plan.names)} steps (OMPL, coal, ruckig)")
    settings = MotionSettings(seed=args.motion_seed)
    try:
        motion = plan_motion(plan.names, b, det_scene, settings, progress=clock.bar(len(plan.names)),
                             parallel=parallel)
    except MotionPlanningError as err:
        clock.end(f"step {err.step + 1} failed")
        conditioned = outcome.task  # the task the search saw, with the level's conditions
        atoms = missing_precondition(conditioned, outcome.plan, err.step, err.pairs, det_scene, b)
        report["motion_failure"] = {
            "step": err.step + 1, "action": plan.names[err.step], "robot": err.robot, "phase": err.phase,
            "colliding": [[str(x) for x in pair] for pair in err.pairs], "message": str(err),
            "missing_preconditions": [f"(not {a})" for a in atoms]}
        need = (f"; the planner should have had {', '.join(f'(not {a})' for a in atoms)} as a precondition of "
                f"step {err.step + 1}" if atoms else "; no bearing explains it: the global action should have "
                "been infeasible at the collision level")
        print(f"jaxpne: internal error (a bug in jaxpne: a plan found under the collision level is not "
              f"executable): motion planning failed: {err}{need}", file=sys.stderr)
        return finish(f"step {err.step + 1} not executable", EXIT_INTERNAL)
    write_output_text(paths["traj"], json.dumps(motion.to_json()), "--out")
    report.update(steps=len(plan.names), steps_motion_planned=len(motion.steps),
                  checked_configurations=int(sum(s.checks for s in motion.steps)),
                  motion_s=round(float(sum(s.duration for s in motion.steps)), 3))
    clock.end(f"{len(motion.steps)} of {len(plan.names)} steps, {report['checked_configurations']} "
              f"configurations checked, {report['motion_s']:.1f} s of motion")

    # 4. playback on the trajectories, read back from traj.json
    if args.no_html:
        report["files"].pop("playback")
    else:
        from jaxpne.apps.cmd.motion_cmd import load_trajectory
        from jaxpne.apps.playback.replay import replay

        clock.begin("playback", "HTML on the planned trajectories")
        trajectory = load_trajectory(paths["traj"], len(plan.names))
        # replay's own lines are kept out of stdout: the stage line says what it wrote
        replay(plan.names, b, html=paths["playback"], scene=det_scene, trajectory=trajectory, out=io.StringIO(),
               label_pngs=labels.result() if labels is not None else None)
        report["html_bytes"] = paths["playback"].stat().st_size
        clock.end(f"wrote {paths['playback']} ({report['html_bytes'] / 1e6:.1f} MB)")
    print(f"cell b = {b}: D = {r.D}, L = {report['L']}, {report['steps_motion_planned']} of {report['steps']} "
          f"steps motion-planned, {report['motion_s']:.1f} s of motion; wrote {out}")
    return finish("ok", EXIT_OK)


def add_parser(sub) -> None:
    """The ``cell`` sub-command on ``sub``."""
    from jaxpne.apps.cmd.task_args import add_reading_arg
    from jaxpne.search.presets import DEFAULT_ENGINE, DEFAULT_MODE, ENGINES, MODES, USER_SETTINGS

    p = sub.add_parser("cell", help="the whole cell: localize -> AR (collision) -> plan -> motion -> HTML -> report")
    p.add_argument("--bearings", type=arg_types.bearings, required=True, metavar="B")
    p.add_argument("--out", required=True, help="folder for detections.json, plan.json, traj.json, playback.html, "
                                                "report.json")
    p.add_argument("--scene", default=None)
    add_reading_arg(p)
    p.add_argument("--mode", choices=MODES, default=DEFAULT_MODE,
                   help=f"search mode (default {DEFAULT_MODE}, as jaxpne plan)")
    p.add_argument("--beta", type=arg_types.beta, default=None, help="bridging factor (default: the mode's)")
    p.add_argument("--max-nodes", type=arg_types.max_nodes, default=None, help="node limit (default: the mode's)")
    p.add_argument("--engine", choices=ENGINES, default=DEFAULT_ENGINE)
    p.add_argument("--camera-seed", type=arg_types.seed, default=0, help="seed of the simulated cameras (default 0)")
    p.add_argument("--jitter-mm", type=arg_types.real(0.0, 20.0), default=3.0,
                   help="each bearing lies up to this far from its spot, 0 to 20 (default 3)")
    p.add_argument("--motion-seed", type=arg_types.seed, default=0, help="OMPL seed (default 0)")
    p.add_argument("--no-html", action="store_true", help="no playback stage")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    # the search settings of jaxpne plan this command does not expose: the mode's (None: the preset's)
    p.set_defaults(func=cell_main, **{name: None for name in USER_SETTINGS if name not in ("beta", "max_nodes")})

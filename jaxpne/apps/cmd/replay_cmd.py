"""``jaxpne replay PLAN [--bearings B] [--html OUT.html] [--live] [--scene FILE] [--fps N] [--traj T.json]
[--detections F]``."""

from __future__ import annotations

import sys
import time

from jaxpne.core.errors import EXIT_OK, PlanningInputError

LONG_PLAN_STEPS = 200  # plans longer than this get a progress bar on stderr


def _stage(message: str, start: float) -> None:
    print(f"jaxpne: replay ({time.monotonic() - start:.0f} s): {message}", file=sys.stderr, flush=True)


def replay_main(args) -> int:
    from jaxpne.apps.cmd import arg_types
    from jaxpne.core.inputs import check_output_file
    from jaxpne.apps.playback.plan_input import load_plan
    from jaxpne.apps.playback.replay import replay
    from kinematics.cell.scene import max_bearings

    start = time.monotonic()
    scene = arg_types.load_scene_checked(args.scene)
    arg_types.check_bearings(args.bearings, scene)
    if args.html is not None:
        check_output_file(args.html, "--html")
    plan = load_plan(args.plan, args.bearings, max_bearings=max_bearings(scene))
    if getattr(args, "detections", None) is not None:  # the bearings where the cameras saw them
        from jaxpne.problems.bearing import default_placement
        from jaxpne.apps.cmd.localize_cmd import detected_scene

        scene = detected_scene(args.detections, scene, default_placement(plan.num_bearings), plan.num_bearings)
    trajectory = None
    if getattr(args, "traj", None):
        from jaxpne.apps.cmd.motion_cmd import load_trajectory

        trajectory = load_trajectory(args.traj, len(plan.names))
    long_plan = len(plan.names) > LONG_PLAN_STEPS
    try:
        result = replay(plan.names, plan.num_bearings, html=args.html, live=args.live, scene=scene, fps=args.fps,
                        trajectory=trajectory, progress=long_plan)
    except PlanningInputError as err:  # the library names the plan "<plan>": name the file instead
        if err.file in (None, "<plan>"):
            raise PlanningInputError(err.detail, plan.source, err.line, err.column) from None
        raise
    except ValueError as err:  # motion problems name the step
        raise PlanningInputError(str(err), plan.source) from None
    tl = result.playback.timeline
    if long_plan:
        _stage(f"done: {len(tl.steps)} steps, {tl.duration:.1f} s of animation", start)
    if args.html is None and not args.live:  # said once the plan checked out, never before a failure
        print("note: neither --html nor --live given: checked the plan and built its motion only")
        print(f"{len(tl.steps)} steps, {tl.duration:.1f} s of animation")
    return EXIT_OK

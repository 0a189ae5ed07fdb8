"""``jaxpne replay PLAN [--bearings B] [--html OUT.html] [--live] [--scene FILE] [--fps N] [--traj T.json]``."""

from __future__ import annotations

from jaxpne.errors import EXIT_OK, PlanningInputError


def replay_main(args) -> int:
    from jaxpne.playback.plan_input import load_plan
    from jaxpne.playback.replay import replay

    if args.fps is not None and args.fps < 1:
        raise PlanningInputError(f"--fps must be >= 1, got {args.fps}")
    plan = load_plan(args.plan, args.bearings)
    trajectory = None
    if getattr(args, "traj", None):
        from jaxpne.motion_plan import load_trajectory

        trajectory = load_trajectory(args.traj, len(plan.names))
    if args.html is None and not args.live:
        print("note: neither --html nor --live given: checked the plan and built its motion only")
    try:
        result = replay(plan.names, plan.num_bearings, html=args.html, live=args.live, scene=args.scene,
                        fps=args.fps or 30, trajectory=trajectory)
    except ValueError as err:  # scene file or motion problems name the culprit
        raise PlanningInputError(str(err), plan.source) from None
    tl = result.playback.timeline
    if args.html is None and not args.live:
        print(f"{len(tl.steps)} steps, {tl.duration:.1f} s of animation")
    return EXIT_OK

"""``jaxpne execute --motion``: the closed loop on the motion level, runs and totals (JSON and a summary).

Checks every option before the work (exit 2 naming it), sets up the cell once (:class:`jaxpne.planning.motion_loop.MotionLoop`:
the cameras' first look, AR at the collision level, the first plan), runs the first plan with no
deviation (the baseline the extra actions and the extra time are counted against), then ``--runs``
runs, each with its own stream of deviations; writes ``--out`` atomically and prints one line per run
and the totals.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from jaxpne.apps.cmd import arg_types
from jaxpne.core.errors import EXIT_NO_PLAN, EXIT_OK, PlanningInputError

FORMAT = "jaxpne-execute-motion-1"


def check_motion_args(args) -> None:
    """The options ``--motion`` cannot run with (exit 2)."""
    if args.bearings is None or args.domain is not None or args.problem is not None:
        raise PlanningInputError("--motion runs the cell's bearing task: give --bearings B (no DOMAIN PROBLEM)", "--motion")
    if args.reading != "cell":
        raise PlanningInputError(f"--motion needs the cell's reading (--reading cell), got --reading {args.reading}: "
                                 "the paper's reading puts two bearings into each other on the inspection place",
                                 "--reading")
    if args.no_ar or args.ar not in (None, "collision"):
        raise PlanningInputError("--motion plans at the collision level of AR (its plans are the ones the arms can "
                                 f"move); got {'--no-ar' if args.no_ar else '--ar ' + args.ar}", "--ar")


def summarize_motion(records, baseline) -> dict:
    """Totals over the runs: success rate, mean extra actions and time against the baseline, replans,
    re-localizations, the re-check's configurations and collisions."""
    n = len(records)
    ok = [r for r in records if r.success]

    def mean(values):
        values = list(values)
        return round(float(np.mean(values)), 3) if values else None

    return {
        "runs": n, "successes": len(ok), "success_rate": len(ok) / max(n, 1),
        "mean_extra_actions": mean(r.actions - baseline.actions for r in records),
        "mean_extra_motion_s": mean(r.motion_s - baseline.motion_s for r in records),
        "mean_extra_actions_successful": mean(r.actions - baseline.actions for r in ok),
        "mean_extra_motion_s_successful": mean(r.motion_s - baseline.motion_s for r in ok),
        "mean_replans": mean(r.replans for r in records), "replans": sum(r.replans for r in records),
        "mean_relocalizations": mean(r.relocalizations for r in records),
        "relocalizations": sum(r.relocalizations for r in records),
        "slips": sum(r.slips for r in records), "shutter_failures": sum(r.shutter_failures for r in records),
        "recheck_configurations": sum(r.recheck_configurations for r in records),
        "collisions": sum(len(r.collisions) for r in records),
        "runs_with_collisions": sum(1 for r in records if r.collisions),
        "mean_wall_s": mean(r.wall_s for r in records),
        "failure_reasons": sorted({r.reason for r in records if not r.success}),
    }


def execute_motion_main(args, task_from_args, failure_model_from_args) -> int:
    """The command; ``failure_model_from_args(args, task)``: the ``--shutter-failure`` / ``--failure-model``
    options' model (:mod:`jaxpne.apps.cmd.stochastic_cmd`, which calls this)."""
    from jaxpne.core.inputs import check_output_file, write_output_text
    from jaxpne.planning.motion_loop import RECHECK_DEG, MotionLoop
    from jaxpne.search import SearchConfig
    from jaxpne.search.presets import DEFAULT_MODE
    from kinematics.motion.step_motion import MotionSettings

    check_motion_args(args)
    if args.out is not None:
        check_output_file(args.out, "--out")
    scene = arg_types.load_scene_checked(None)
    task = task_from_args(args, scene)  # --bearings within the scene's tables
    model = failure_model_from_args(args, task)
    mode = args.mode or DEFAULT_MODE
    given = {name: getattr(args, name) for name in ("beta", "max_nodes", "seed") if getattr(args, name) is not None}
    config = SearchConfig.for_mode(mode, **given, failure=model if args.plan_model == "stochastic" else ())
    policy = "reuse" if args.policy == "both" else args.policy
    slip = args.slip or 0.0
    say = (lambda m: None) if (args.quiet or args.json) else (lambda m: print(f"jaxpne: execute: {m}", file=sys.stderr, flush=True))
    t0 = time.perf_counter()
    say(f"setting up the cell of {args.bearings} bearing(s): cameras, AR at the collision level")
    loop = MotionLoop(args.bearings, scene, config, model, slip, MotionSettings(seed=args.seed or 0),
                      camera_seed=args.camera_seed, jitter_m=args.jitter_mm / 1e3, world_seed=args.world_seed,
                      engine=args.engine or "auto", policy=policy)
    first, why = loop.first_plan()
    if first is None:
        print(f"jaxpne: execute: no first plan: {why}", file=sys.stderr)
        return EXIT_NO_PLAN
    setup_s = time.perf_counter() - t0
    say(f"first plan {len(first.plan)} steps ({setup_s:.1f} s); the run without deviations")
    baseline = loop.baseline()
    say(f"without deviations: {baseline.actions} actions, {baseline.motion_s:.1f} s of motion, "
        f"{len(baseline.collisions)} collision(s), {baseline.wall_s:.1f} s")
    header = {
        "format": FORMAT, "bearings": args.bearings, "reading": "cell", "ar_level": "collision",
        "failure_model": [list(x) for x in model], "slip": slip, "mode": mode, "plan_model": args.plan_model,
        "policy": policy, "seed": args.seed or 0, "world_seed": args.world_seed, "camera_seed": args.camera_seed,
        "jitter_m": args.jitter_mm / 1e3, "recheck_deg": RECHECK_DEG, "setup_s": round(setup_s, 3),
        "first_plan_length": len(first.plan), "baseline": baseline.to_dict(), "runs_asked": args.runs,
    }

    def report_of(records, complete):
        return {**header, "complete": complete, "total": summarize_motion(records, baseline),
                "runs": [r.to_dict(baseline) for r in records]}

    records = []
    for r in range(args.runs):  # one line per run as it ends (a long measurement shows how it goes)
        records.append(loop.run(r))
        x = records[-1]
        say(f"run {r + 1}/{args.runs}: {'ok' if x.success else 'FAILED: ' + x.reason}, {x.actions} actions "
            f"({x.actions - baseline.actions:+d}), {x.motion_s:.1f} s of motion ({x.motion_s - baseline.motion_s:+.1f}), "
            f"{x.slips} slip(s), {x.shutter_failures} shutter failure(s), {x.replans} replan(s), "
            f"{x.relocalizations} re-localization(s), {len(x.collisions)} collision(s) in "
            f"{x.recheck_configurations} configurations, {x.wall_s:.1f} s; {sum(y.success for y in records)}/"
            f"{len(records)} ok")
        if args.out is not None and r + 1 < args.runs:  # the runs so far, "complete": false (atomic each time)
            write_output_text(args.out, json.dumps(report_of(records, False), indent=1) + "\n", "--out")
    report = report_of(records, True)
    total = report["total"]
    if args.out is not None:
        write_output_text(args.out, json.dumps(report, indent=1) + "\n", "--out")
    if args.json:
        print(json.dumps(report, indent=1))
    else:
        print(f"cell b = {args.bearings}: failure model {dict(model) or 'none'}, slip {slip:g} per transit with a "
              f"bearing, {args.runs} run(s), seed {args.seed or 0}, world seed {args.world_seed}, mode {mode}")
        print(f"  without deviations: {baseline.actions} actions, {baseline.motion_s:.1f} s of motion, "
              f"{baseline.recheck_configurations} configurations re-checked, "
              f"{len(baseline.collisions)} collision(s); {'ok' if baseline.success else baseline.reason}")
        for r in records:
            print(f"  run {r.run}: {'ok' if r.success else 'FAILED: ' + r.reason}; {r.actions} actions "
                  f"({r.actions - baseline.actions:+d}), {r.motion_s:.1f} s of motion ({r.motion_s - baseline.motion_s:+.1f}), "
                  f"{r.shutter_failures} shutter failure(s), {r.slips} slip(s), {r.replans} replan(s), "
                  f"{r.relocalizations} re-localization(s), {len(r.collisions)} collision(s) in "
                  f"{r.recheck_configurations} re-checked configurations, {r.wall_s:.1f} s")
            for c in r.collisions[:3]:
                print(f"    collision: {c}")
        t = total
        print(f"  total: success {t['successes']}/{t['runs']} ({100 * t['success_rate']:.1f} %), extra actions "
              f"{t['mean_extra_actions']}, extra motion {t['mean_extra_motion_s']} s per run, replans "
              f"{t['mean_replans']}, re-localizations {t['mean_relocalizations']} per run, collisions "
              f"{t['collisions']} in {t['recheck_configurations']} configurations re-checked at {RECHECK_DEG:g} deg, "
              f"{t['mean_wall_s']} s per run")
        for reason in t["failure_reasons"]:
            print(f"    failed runs: {reason}")
        if args.out is not None:
            print(f"wrote {args.out}")
    ok = total["successes"] == total["runs"] and baseline.success
    return EXIT_OK if ok else EXIT_NO_PLAN


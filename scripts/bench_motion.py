"""Motion-planning targets: every step of the found plans for b = 1..9, the time of the whole b = 9
plan (median and worst per step), checks per second of the batched collision check, and the
localization error over 100 random layouts.

    python scripts/bench_motion.py [--bearings 1 2 ... 9] [--ar grasp|approach|collision]
        [--mode robust|paper] [--hi-capacity-many] [--seed 0] [--plans DIR] [--max-checks N] [--profile FILE]

Plans each task on the capacity-one domain (``bearing-domain-hi1.pddl``: the cell's inspection table
has room for one bearing, docs/motion.md) with the robust search (``jaxpne plan --mode robust``; the
paper's mode does not solve hi1 beyond b = 2, data/compare_rows.csv) at the given AR level, then every
step with :func:`jaxpne.apps.cmd.motion_cmd.plan_motion` (a failing step is counted and skipped, its robots
stay where they were; the first failure is the meaningful one, later ones may follow from it).
``--hi-capacity-many``: the paper's reading instead (several bearings on the inspection table).
``--profile FILE``: cProfile of the motion planning of the last b, written to FILE (pstats).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

HOME = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])


def checks_per_second(n: int = 2000, seed: int = 0) -> dict:
    """Batched check of ``n`` configurations (both arms moving, 12-D) vs one configuration per call."""
    from kinematics.motion.collision import CollisionModel
    from kinematics.cell.scene import load_scene

    model = CollisionModel(load_scene())
    checker = model.checker(["r1", "r2"])
    q = np.concatenate([HOME, HOME]) + np.random.default_rng(seed).normal(0.0, 0.6, (n, 12))
    t0 = time.perf_counter()
    free = checker.free(q)
    batched = n / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for k in range(min(n, 500)):
        checker.free(q[k:k + 1])
    single = min(n, 500) / (time.perf_counter() - t0)
    return {"batched": batched, "one_by_one": single, "free_fraction": float(free.mean())}


def uptime() -> str:
    """The load average now (timings on a shared machine are reported beside it)."""
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def read_plan(folder, b: int, task, ar_level: str) -> list[str] | None:
    """The plan in ``folder/b<b>.json`` (a JSON list of ground actions), validated against ``task``
    with the place conditions of ``ar_level`` (:func:`jaxpne.planning.kinematic_reduction.conditioned_task`);
    ``None`` when there is no such file."""
    import json

    from jaxpne.planning.kinematic_reduction import bearing_reduction, conditioned_task
    from jaxpne.apps.playback.plan_input import valid_plan_indices

    path = Path(folder) / f"b{b}.json" if folder else None
    if path is None or not path.is_file():
        return None
    names = json.loads(path.read_text())
    reduction, _ = bearing_reduction(task, b, ar_level=ar_level)
    conditioned = conditioned_task(task, reduction, None, b)
    indices = valid_plan_indices(conditioned, names, str(path))
    bad = [task.action_names[a] for a in indices if not reduction.feasible_actions[a]]
    if bad:
        raise SystemExit(f"{path}: {bad[0]} is infeasible at AR level {ar_level}")
    print(f"b = {b}: plan read from {path} ({len(names)} steps, a valid plan of {task.name} at AR level "
          f"{ar_level}, {reduction.num_conditioned} conditioned global actions)", flush=True)
    return names


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bearings", type=int, nargs="*", default=list(range(1, 10)))
    parser.add_argument("--ar", default="grasp", choices=("grasp", "approach", "collision"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mode", default="robust", choices=("robust", "paper"))
    parser.add_argument("--hi-capacity-many", action="store_true",
                        help="plan on the default domain (several bearings on the inspection table at once)")
    parser.add_argument("--no-localization", action="store_true", help="skip the localization line")
    parser.add_argument("--plans", default=None, metavar="DIR",
                        help="read the plan of b from DIR/b<b>.json (a JSON list of actions, validated against the "
                             "task at the AR level) instead of planning; b without a file is planned and its plan "
                             "written there")
    parser.add_argument("--max-checks", type=int, default=None,
                        help="checked configurations per OMPL query (default: MotionSettings' budget)")
    parser.add_argument("--profile", default=None, help="cProfile the motion planning of the last b into FILE")
    args = parser.parse_args(argv)
    if args.max_checks is not None and args.max_checks < 1:
        parser.error(f"--max-checks must be a positive number of checked configurations, got {args.max_checks}")

    from jaxpne.problems.bearing import bearing_task
    from jaxpne.core.errors import UnsolvableError
    from jaxpne.apps.cmd.motion_cmd import plan_motion
    from jaxpne.planning.planner import plan_task
    from jaxpne.cli import build_parser
    from jaxpne.apps.cmd.plan_cmd import search_config
    from kinematics.motion.step_motion import MotionSettings

    from kinematics.cell.localization import layout_accuracy
    from kinematics.cell.scene import load_scene

    t0 = time.perf_counter()
    errors, missed = (None, None) if args.no_localization else layout_accuracy(load_scene(), layouts=100, seed=args.seed)
    if errors is not None:
        print(f"localization, 100 random layouts (4 bearings on a table, 1 mm depth noise, 2 % missing pixels): "
              f"{len(errors)} found, {missed} missed, error p95 {np.percentile(errors, 95) * 1e3:.2f} mm, "
              f"max {errors.max() * 1e3:.2f} mm ({time.perf_counter() - t0:.1f} s)")
    rates = checks_per_second()
    print(f"collision checks/s (both arms, 12-D, {rates['free_fraction']:.0%} free): batched "
          f"{rates['batched']:.0f}, one configuration per call {rates['one_by_one']:.0f}")
    domain = "default domain" if args.hi_capacity_many else "hi1 domain"
    print(f"plans: jaxpne plan --mode {args.mode} --ar {args.ar}, {domain}; motion seed {args.seed}, "
          f"{args.max_checks or MotionSettings().max_checks} checked configurations per OMPL query")
    print("| b | steps | planned | failed | first failure | total [s] | median / worst per step [s] | checks | checks/s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for b in args.bearings:
        task = bearing_task(b, hi_capacity_one=not args.hi_capacity_many)
        names = read_plan(args.plans, b, task, args.ar)
        if names is None:
            try:
                cli = build_parser().parse_args(["plan", "--bearings", str(b), "--mode", args.mode])  # the CLI's defaults
                outcome = plan_task(task, search_config(cli), bearings=b, ar_level=args.ar)
            except UnsolvableError as err:
                print(f"| {b} | no plan ({err}) | | | | | | |")
                continue
            if not outcome.result.solved:
                print(f"| {b} | no plan ({outcome.result.reason}) | | | | | | |", flush=True)
                continue
            names = outcome.plan_names
            print(f"b = {b}: plan found ({uptime()}): {outcome.figures_line()}", flush=True)
            if args.plans:  # kept, so the motion can be rerun on the same plan
                import json

                Path(args.plans).mkdir(parents=True, exist_ok=True)
                (Path(args.plans) / f"b{b}.json").write_text(json.dumps(names, indent=0) + "\n")
        profiler = None
        if args.profile and b == args.bearings[-1]:
            import cProfile

            profiler = cProfile.Profile()
            profiler.enable()
        budget = {} if args.max_checks is None else {"max_checks": args.max_checks}
        result = plan_motion(names, b, settings=MotionSettings(seed=args.seed, **budget), keep_going=True)
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(args.profile)
        times = np.array([s.plan_time_s for s in result.steps]) if result.steps else np.zeros(1)
        first = str(result.failures[0]) if result.failures else "none"
        checks = sum(s.checks for s in result.steps)
        print(f"motion b = {b} ({uptime()}):", flush=True)
        print(f"| {b} | {len(names)} | {len(result.steps)} | {len(result.failures)} | {first} | {result.total_s:.1f} | "
              f"{np.median(times):.2f} / {times.max():.2f} | {checks} | {checks / max(times.sum(), 1e-9):.0f} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

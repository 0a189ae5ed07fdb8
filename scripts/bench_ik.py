"""Benchmark of the batched IK feasibility (T_A) and the I/A facts of the bearing cell.

Usage: python scripts/bench_ik.py [--scene FILE] [--repeats 5] [--retries 32]

Prints markdown: T_A for all global actions of b = 9, i.e. one batched solve of all their candidate
targets (first solve in this process, warm solves without cache, cache loads; the one-time solver
build, which includes importing pytorch-kinematics, separately), targets per second for random
targets, and per b = 1..9 the number of global actions, candidate targets, infeasible ones,
out-of-reach spots and the side-grasp spins chosen at t2. Uses a private temporary cache directory (removed at the
end), so no cache entry of the user's is read or written.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kinematics.model import ur3e  # noqa: E402
from kinematics.cell.global_actions import global_actions, make_global_action  # noqa: E402
from kinematics.ik.batched_ik import BatchedIK, SolverSettings, get_solver, solve_feasibility  # noqa: E402
from kinematics.cell.scene import load_scene  # noqa: E402


def random_targets(n: int, seed: int) -> np.ndarray:
    """``[n, 4, 4]`` poses of random configurations, half of them pushed 0-10 % further out."""
    rng = np.random.default_rng(seed)
    targets = ur3e.dh_forward_kinematics(rng.uniform(-math.pi, math.pi, size=(n, 6)))
    shoulder = np.array([0.0, 0.0, ur3e.D1])
    scale = np.where(np.arange(n) % 2 == 0, 1.0, rng.uniform(1.0, 1.1, size=n))
    targets[:, :3, 3] = shoulder + (targets[:, :3, 3] - shoulder) * scale[:, None]
    return targets


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=None)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--retries", type=int, default=SolverSettings().num_retries)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="jaxpne-bench-") as cache:
        os.environ["JAXPNE_CACHE_DIR"] = cache
        return run(args)


def run(args) -> int:
    settings = SolverSettings(num_retries=args.retries)
    scene = load_scene(args.scene)

    actions = global_actions(scene, 9)
    start = time.perf_counter()
    get_solver(settings)
    build_s = time.perf_counter() - start
    first = solve_feasibility(scene, actions, settings=settings, use_cache=True)  # first solve, writes cache
    warm = [solve_feasibility(scene, actions, settings=settings, use_cache=False).time_s for _ in range(args.repeats)]
    cached = [solve_feasibility(scene, actions, settings=settings, use_cache=True) for _ in range(args.repeats)]
    assert all(c.from_cache for c in cached)
    # for comparison, on the same machine and moment: every candidate through IK (no reach pruning), and
    # the nominal spin only (one candidate per global action, the rule before the spin search)
    unpruned = replace(settings, prune_beyond_reach=False)
    get_solver(unpruned)
    full = [solve_feasibility(scene, actions, settings=unpruned, use_cache=False).time_s for _ in range(args.repeats)]
    places = scene.places(9)
    nominal_actions = [make_global_action(scene.robots[g.robot], places[g.place], g.grasp) for g in actions]
    nominal = [solve_feasibility(scene, nominal_actions, settings=settings, use_cache=False) for _ in range(args.repeats)]
    print(f"settings: {settings}")
    print(f"\n## T_A, b = 9: {len(actions)} global actions ({first.num_candidates} candidate targets), "
          f"{first.num_infeasible} infeasible\n")
    print("| case | T_A [s] |")
    print("|---|---|")
    print(f"| solver build (once per process: import pytorch-kinematics, URDF parse, seeds; not in T_A) | {build_s:.3f} |")
    print(f"| first solve in process, no cache | {first.time_s:.3f} |")
    print(f"| cold cache, solver built (median of {args.repeats}) | {statistics.median(warm):.3f} |")
    print(f"| cached (median of {args.repeats}) | {statistics.median(c.time_s for c in cached):.4f} |")
    print(f"| (comparison) all {first.num_candidates} candidates through IK, no reach pruning (median) "
          f"| {statistics.median(full):.3f} |")
    print(f"| (comparison) nominal spin only, {len(actions)} targets, {nominal[0].num_infeasible} infeasible "
          f"(median) | {statistics.median(t.time_s for t in nominal):.3f} |")
    print(f"\n{first.num_solved} of {first.num_candidates} candidate targets went through IK "
          f"(the rest lie beyond the reach bound)")

    print("\n## Throughput on random targets (median of runs)\n")
    print("| targets | time [s] | targets/s |")
    print("|---|---|---|")
    solver = BatchedIK(settings)
    solver.solve(random_targets(16, 0))
    for n in (64, 128, 256, 512, 1024):
        targets = random_targets(n, n)
        times = []
        for _ in range(3):
            start = time.perf_counter()
            solver.solve(targets)
            times.append(time.perf_counter() - start)
        t = statistics.median(times)
        print(f"| {n} | {t:.3f} | {n / t:.0f} |")

    print("\n## Global actions per b (I/A-relevant)\n")
    print("| b | global actions | candidate targets | infeasible | out-of-reach spots (top grasp) "
          "| no side grasp (r2) | r2 side spin at t2-s1..sb [deg] |")
    print("|---|---|---|---|---|---|---|")
    for b in range(1, 10):
        table = solve_feasibility(scene, global_actions(scene, b), settings=settings)
        v = table.by_name()
        robot_of = {"t1": "r1", "t2": "r2"}
        far = [f"{t}-s{k}" for t in scene.tables for k in range(1, b + 1) if not v[f"{robot_of.get(t, 'r1')}@{t}-s{k}/top"]]
        no_side = [f"t2-s{k}" for k in range(1, b + 1) if not v[f"r2@t2-s{k}/side"]]
        yaw = dict(zip(table.names, table.yaw_deg))
        spins = " ".join(f"{yaw[f'r2@t2-s{k}/side']:+.0f}" if v[f"r2@t2-s{k}/side"] else "x" for k in range(1, b + 1))
        print(f"| {b} | {len(table.names)} | {table.num_candidates} | {table.num_infeasible} | {', '.join(far) or '-'} "
              f"| {', '.join(no_side) or '-'} | {spins} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

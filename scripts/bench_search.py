#!/usr/bin/env python
"""Benchmark of the tree search: the NumPy engine vs JAX, one seed vs a batch, compile time, Fast Downward.

    python scripts/bench_search.py                  # everything (several minutes on 2 cores)
    python scripts/bench_search.py --quick          # b = 1..5 only, fewer repeats
    python scripts/bench_search.py --sections table # only the D / L table (also: speed, batch,
                                                    # compile, fd, options, largest, scaling,
                                                    # process, sharding)
    python scripts/bench_search.py --sections scaling   # per-node cost at 1e4 / 1e5 / 1e6 nodes

Prints markdown tables (copied into docs/performance.md). The bearing task uses action reduction
from IK (``jaxpne.planning.kinematic_reduction.action_reduction``) when the kinematics module is importable, else
it says so and runs without. Timings: JAX "warm" = best of ``--repeats`` calls of an already compiled
search; compile time is reported apart.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import jax
import numpy as np

from jaxpne.problems.bearing import bearing_task, write_bearing_task
from jaxpne.planning.kinematic_reduction import action_reduction
from jaxpne.search import SearchConfig, check_plan, first_solved, numpy_engine, run_search_batch
from jaxpne.search.jax import compile_cache, host as jax_search

SECTIONS = ("speed", "table", "batch", "compile", "fd", "options", "largest", "scaling", "process", "sharding")


def reduction_for(b, use_ar=True):
    return action_reduction(bearing_task(b), num_bearings=b)[0] if use_ar else None


def jax_warm(task, configs, reduction, repeats, **kw):
    """(results of the last call, best wall seconds, compile seconds of the first call)."""
    results = jax_search.run_jax(task, configs, reduction, **kw)
    compile_s = results[0].compile_time_s
    best = float("inf")
    for _ in range(repeats):
        results = jax_search.run_jax(task, configs, reduction, **kw)
        best = min(best, results[0].search_time_s)
    for r in results:
        check_plan(task, r, reduction)
    return results, best, compile_s


def fmt_result(r):
    return f"{r.D}", (f"{r.L}" if r.solved else "-")


def section_speed(bs, repeats, use_ar):
    print(f"\n### Reference vs JAX, bearing task, beta = 5, AR {'on' if use_ar else 'off'}\n")
    print("| b | N | D | L | I / A | expansions | NumPy T_L (s) | JAX warm T_L (s) | JAX / NumPy speed-up | compile (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for b in bs:
        task, red = bearing_task(b), reduction_for(b, use_ar)
        cfg = SearchConfig.for_mode("paper")
        start = time.perf_counter()
        ref = numpy_engine.search(task, cfg, red)
        ref_s = time.perf_counter() - start
        (jx,), warm, comp = jax_warm(task, [cfg], red, repeats)
        assert (ref.plan, ref.D, ref.A, ref.I) == (jx.plan, jx.D, jx.A, jx.I), "engines disagree"
        d, l_ = fmt_result(jx)
        print(f"| {b} | {task.num_subgoals} | {d} | {l_} | {jx.I} / {jx.A} | {jx.num_expansions} | {ref_s:.3f} | "
              f"{warm:.4f} | {ref_s / warm:.1f}x | {comp:.1f} |", flush=True)


def section_table(bs, repeats):
    print("\n### D / L per b, beta = 0 / 2 / 5, with and without AR (JAX engine; the NumPy engine agrees)\n")
    print("| b | N | AR | beta=0 D / L | beta=2 D / L | beta=5 D / L | beta=5 JAX T_L (s) |")
    print("|---|---|---|---|---|---|---|")
    for b in bs:
        task = bearing_task(b)
        for use_ar in (True, False):
            red = reduction_for(b, use_ar)
            cfgs = [SearchConfig(beta=beta) for beta in (0, 2, 5)]
            res, wall, _ = jax_warm(task, cfgs, red, 1)
            cells = [" / ".join(fmt_result(r)) for r in res]
            (r5,) = jax_search.run_jax(task, [cfgs[2]], red)
            print(f"| {b} | {task.num_subgoals} | {'yes' if red is not None else 'no'} | {cells[0]} | {cells[1]} | "
                  f"{cells[2]} | {r5.search_time_s:.4f} |", flush=True)


def section_batch(b, repeats, use_ar):
    print(f"\n### One seed vs a batch of 64 seeds, bearing b = {b}, beta = 5\n")
    task, red = bearing_task(b), reduction_for(b, use_ar)
    base = SearchConfig.for_mode("paper")
    (det,), det_s, _ = jax_warm(task, [base], red, repeats)
    (one,), one_s, _ = jax_warm(task, [base.replace(seed=1)], red, repeats)
    seeds = [base.replace(seed=s) for s in range(1, 65)]
    singles = []
    for cfg in seeds:
        (r,) = jax_search.run_jax(task, [cfg], red)
        singles.append(r.search_time_s)
    mean_one = float(np.mean(singles))
    print("| run | wall (s) | / one seeded run (seed 1) | / mean single run of the 64 seeds | solved | best D | mean expansions |")
    print("|---|---|---|---|---|---|---|")
    print(f"| 1 search, deterministic tie-break | {det_s:.4f} | {det_s / one_s:.2f} | | {int(det.solved)} | "
          f"{det.D} | {det.num_expansions} |")
    print(f"| 1 search, seed 1 | {one_s:.4f} | 1.00 | | {int(one.solved)} | {one.D} | {one.num_expansions} |")
    print(f"| 64 single calls, one after another | {sum(singles):.4f} | {sum(singles) / one_s:.2f} | 64.00 | | | |")
    res, wall, comp = jax_warm(task, seeds, red, 1, batch_mode="map")
    best = first_solved(res)
    print(f"| 64 seeds, one call, `lax.map` | {wall:.4f} | {wall / one_s:.2f} | {wall / mean_one:.2f} | "
          f"{sum(r.solved for r in res)} | {best.D if best else '-'} | {np.mean([r.num_expansions for r in res]):.0f} |",
          flush=True)
    # vmap vs lax.map: vmapped while-loops step every lane until the last one stops and select the
    # whole carried tree each step; bounded here (8 lanes, 5000 nodes) so that the run stays short.
    small = [base.replace(seed=s, max_nodes=5000) for s in range(1, 9)]
    print(f"\nvmap vs lax.map, 8 seeds, node limit 5000, b = {b}:\n")
    print("| batch mode | wall (s) | compile (s) |")
    print("|---|---|---|")
    for mode in ("map", "vmap"):
        res, wall, comp = jax_warm(task, small, red, 1, batch_mode=mode)
        print(f"| `{'lax.map' if mode == 'map' else 'vmap'}` | {wall:.4f} | {comp:.1f} |", flush=True)


COMPILE_SNIPPET = """
import sys, time
from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig
from jaxpne.search.jax import host as jax_search
b = int(sys.argv[1])
red = None
if sys.argv[2] == "ar":
    from jaxpne.planning.kinematic_reduction import action_reduction
    red = action_reduction(bearing_task(b), num_bearings=b)[0]
start = time.perf_counter()
(r,) = jax_search.run_jax(bearing_task(b), [SearchConfig.for_mode("paper")], red)
print(f"{r.compile_time_s:.3f} {time.perf_counter() - start:.3f}")
"""


def section_compile(bs, use_ar):
    print("\n### Compile time: cold vs persistent cache (fresh process each, beta = 5)\n")
    print("| b | A (padded) | cold compile (s) | cached compile (s) | cold first call total (s) | cached first call total (s) |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "JAXPNE_CACHE_DIR": cache}
        for b in bs:
            rows = []
            for _ in range(2):
                out = subprocess.run([sys.executable, "-c", COMPILE_SNIPPET, str(b), "ar" if use_ar else "no"],
                                     env=env, capture_output=True, text=True, check=True).stdout.split()
                rows.append([float(x) for x in out[-2:]])
            a_pad = jax_search.shape_buckets(bearing_task(b).num_actions, 1, 1, 1, 1)[0]
            print(f"| {b} | {a_pad} | {rows[0][0]:.2f} | {rows[1][0]:.2f} | {rows[0][1]:.2f} | {rows[1][1]:.2f} |", flush=True)


def section_fd(bs, use_ar):
    from jaxpne.apps.eval.peers import fast_downward_script, run_fast_downward
    from jaxpne.core.validate import validate_plan

    fd = fast_downward_script()
    print("\n### Fast Downward (`--alias lama-first`) on the same PDDL vs JAX PNE (beta = 5)\n")
    if fd is None:
        print("up-fast-downward is not installed: skipped.")
        return
    print("Fast Downward through `jaxpne.apps.eval.peers.run_fast_downward` (the `fast-downward.py` driver of "
          "up-fast-downward; wall time of the whole driver: translate + preprocess + search).\n")
    print("| b | FD wall (s) | FD L | FD plan kinematically feasible (AR) | JAX PNE T_L (s) | JAX PNE L |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for b in bs:
            domain, problem = write_bearing_task(b, tmp)
            peer = run_fast_downward(domain, problem)
            task = bearing_task(b)
            red = reduction_for(b, use_ar)
            if not peer.solved:
                fd_len, feasible = "-", "-"
            else:
                plan = [task.action_index(step) for step in peer.plan]
                assert validate_plan(task, plan).ok
                fd_len = str(len(plan))
                feasible = ("n/a" if red is None else
                            ("yes" if validate_plan(task, plan, red.feasible_actions).ok else "no"))
            wall = peer.wall_s
            (jx,) = jax_search.run_jax(task, [SearchConfig.for_mode("paper")], red)
            (jx,) = jax_search.run_jax(task, [SearchConfig.for_mode("paper")], red)
            print(f"| {b} | {wall:.2f} | {fd_len} | {feasible} | {jx.search_time_s:.4f} | "
                  f"{jx.L if jx.solved else '-'} |", flush=True)


def section_options(bs, use_ar):
    print("\n### Beyond the paper (beta = 5 unless said; D / L, '-' = unsolved within 3e4 nodes)\n")
    variants = {
        "paper (ground-action sigma)": [SearchConfig.for_mode("paper")],
        "sigma per schema": [SearchConfig.for_mode("paper", sigma_per_schema=True)],
        "prune repeated states": [SearchConfig.for_mode("paper", prune_repeated_states=True)],
        "portfolio: 16 seeds in one batch, fewest D": [SearchConfig.for_mode("paper", seed=s) for s in range(1, 17)],
        "auto beta: beta in 1..8 in one batch, fewest D": [SearchConfig(beta=x) for x in range(1, 9)],
        "anytime (shortest plan within 3e4 nodes)": [SearchConfig.for_mode("paper", anytime=True)],
    }
    print("| b | " + " | ".join(variants) + " |")
    print("|---|" + "---|" * len(variants))
    solved_max = {k: 0 for k in variants}
    for b in bs:
        task, red = bearing_task(b), reduction_for(b, use_ar)
        cells = []
        for name, cfgs in variants.items():
            res = run_search_batch(task, cfgs, red)
            best = res[0] if len(res) == 1 else (first_solved(res) or res[0])
            if best.solved:
                solved_max[name] = max(solved_max[name], b)
                extra = f" (beta={best.config.beta})" if name.startswith("auto") else ""
                extra += f" (seed={best.config.seed})" if name.startswith("portfolio") else ""
                cells.append(f"{best.D} / {best.L}{extra}")
            else:
                cells.append(f"{best.D} / -")
        print(f"| {b} | " + " | ".join(cells) + " |", flush=True)
    print("| largest b solved | " + " | ".join(str(v) for v in solved_max.values()) + " |")


def section_largest(start_b, stop_b, use_ar):
    print(f"\n### Largest b solved within 3e4 nodes, beta = 5 (b = {start_b}..{stop_b}, stops at the first failure)\n")
    print("| b | N | A (ground) | D | L | JAX T_L (s) | compile (s) |")
    print("|---|---|---|---|---|---|---|")
    largest = None
    for b in range(start_b, stop_b + 1):
        task, red = bearing_task(b), reduction_for(b, use_ar)
        (r,) = jax_search.run_jax(task, [SearchConfig.for_mode("paper")], red)
        comp = r.compile_time_s
        (r,) = jax_search.run_jax(task, [SearchConfig.for_mode("paper")], red)
        check_plan(task, r, red)
        print(f"| {b} | {task.num_subgoals} | {task.num_actions} | {r.D} | {r.L if r.solved else '-'} | "
              f"{r.search_time_s:.4f} | {comp:.1f} |", flush=True)
        if not r.solved:
            break
        largest = b
    print(f"\nLargest b solved (consecutively from b = 1): {largest}")


def section_scaling(b, node_limits, ref_max):
    """Per-node cost against tree size, both engines, one run: selection walks one path, not the buffer."""
    print(f"\n### Per-node cost against tree size, bearing b = {b} without AR, beta = 5\n")
    print("| node limit | D | expansions | NumPy T_L (s) | NumPy us / node | JAX warm T_L (s) | "
          "JAX us / node | JAX / NumPy speed-up | compile (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    task = bearing_task(b)
    per_node = {"numpy": {}, "jax": {}}
    for limit in node_limits:
        cfg = SearchConfig.for_mode("paper", max_nodes=limit)
        (jx,), warm, comp = jax_warm(task, [cfg], None, 1)
        per_node["jax"][limit] = 1e6 * warm / jx.D
        ref_cells = ["-", "-", "-"]
        if limit <= ref_max:
            start = time.perf_counter()
            ref = numpy_engine.search(task, cfg, scan_max_nodes=0)  # the path update at every size
            ref_s = time.perf_counter() - start
            assert (ref.plan, ref.D, ref.num_expansions) == (jx.plan, jx.D, jx.num_expansions), "engines disagree"
            per_node["numpy"][limit] = 1e6 * ref_s / ref.D
            ref_cells = [f"{ref_s:.2f}", f"{per_node['numpy'][limit]:.1f}", f"{ref_s / warm:.0f}x"]
        print(f"| {limit} | {jx.D} | {jx.num_expansions} | {ref_cells[0]} | {ref_cells[1]} | {warm:.3f} | "
              f"{per_node['jax'][limit]:.2f} | {ref_cells[2]} | {comp:.1f} |", flush=True)
    for engine, costs in per_node.items():
        if len(costs) >= 2:
            small, large = min(costs), max(costs)
            print(f"\n{engine}: us / node at {large} nodes / at {small} nodes = "
                  f"{costs[large] / costs[small]:.2f} (target <= 2)")


def section_process(b, rounds, baseline_src):
    """Whole-process wall time of ``jaxpne plan`` beside Fast Downward on the same PDDL files:
    alternating rounds, cold and warm ground-task cache, ``--help`` and an error exit
    (``scripts/bench_process.py``, which also runs on its own)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import bench_process

    bench_process.print_table(bench_process.run_rounds(b, rounds, baseline_src))


SHARDING_SNIPPET = """
import json, sys, time
import jax
from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig, run_search_batch
b, repeats, use_ar = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3] == "ar"
task, red = bearing_task(b), None
if use_ar:
    from jaxpne.planning.kinematic_reduction import action_reduction
    red = action_reduction(task, num_bearings=b)[0]
seeds = [SearchConfig.for_mode("paper", seed=s) for s in range(1, 65)]
key = lambda rs: [(r.solved, r.plan, r.D, r.num_expansions) for r in rs]
walls, first = {1: [], 2: []}, {}
for d in (1, 2):  # compile both first
    first[d] = run_search_batch(task, seeds, red, devices=d)
assert key(first[1]) == key(first[2]), "sharded lanes differ from one device"
cpus = {1: [], 2: []}
for _ in range(repeats):  # alternate, so that the machine's load hits both alike
    for d in (1, 2):
        cpu = time.process_time()
        walls[d].append(run_search_batch(task, seeds, red, devices=d)[0].search_time_s)
        cpus[d].append(time.process_time() - cpu)
print("RESULT " + json.dumps({"devices": jax.device_count(), "walls": walls, "cpus": cpus,
                              "solved": sum(r.solved for r in first[1]),
                              "expansions": sum(r.num_expansions for r in first[1])}))
"""


def section_sharding(b, repeats, use_ar):
    """64 seeds on 1 vs 2 host devices, in a child process (host devices exist only if requested
    before JAX starts)."""
    print(f"\n### 64 seeds sharded over host devices, bearing b = {b}, beta = 5 (lax.map per device)\n")
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    proc = subprocess.run([sys.executable, "-c", SHARDING_SNIPPET, str(b), str(repeats), "ar" if use_ar else "no"],
                          env=env, capture_output=True, text=True)
    lines = [x for x in proc.stdout.splitlines() if x.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        print(f"(child failed: {proc.stderr.strip().splitlines()[-1:]})")
        return
    out = json.loads(lines[0][len("RESULT "):])
    one, two = min(out["walls"]["1"]), min(out["walls"]["2"])
    print(f"{out['solved']} of 64 lanes solve, {out['expansions']} expansions in all; results identical on "
          f"1 and 2 devices; best of {repeats} alternating calls; load average before: {os.getloadavg()[0]:.1f}\n")
    # CPU seconds of the process per call: about equal on 1 and 2 devices (the same work), and
    # CPU / wall shows how many cores a call really got on this shared machine.
    print("| devices | best wall (s) | all calls: wall (s) | all calls: process CPU (s) | CPU / wall |")
    print("|---|---|---|---|---|")
    for d, w in ((1, one), (2, two)):
        walls, cpus = out["walls"][str(d)], out["cpus"][str(d)]
        print(f"| {d} | {w:.3f} | {', '.join(f'{x:.3f}' for x in walls)} | {', '.join(f'{x:.2f}' for x in cpus)} "
              f"| {np.median(cpus) / np.median(walls):.2f} |")
    print(f"\nspeed-up 2 devices / 1 device: **{one / two:.2f}x** (median of calls: "
          f"{np.median(out['walls']['1']) / np.median(out['walls']['2']):.2f}x)", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="b = 1..5, fewer repeats")
    parser.add_argument("--max-b", type=int, default=9)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batch-b", type=int, default=8)
    parser.add_argument("--sections", nargs="*", default=list(SECTIONS), choices=SECTIONS)
    parser.add_argument("--largest-max", type=int, default=16, help="largest b tried by the 'largest' section")
    parser.add_argument("--no-ar", action="store_true", help="run the bearing task without action reduction")
    parser.add_argument("--process-b", type=int, default=8, help="bearing task of the 'process' section")
    parser.add_argument("--process-rounds", type=int, default=10, help="alternating rounds of the 'process' section")
    parser.add_argument("--baseline-src", default=None,
                        help="'process' section: also time the CLI of this checkout (PYTHONPATH)")
    parser.add_argument("--scaling-b", type=int, default=8, help="bearing task of the 'scaling' section")
    parser.add_argument("--scaling-nodes", type=int, nargs="+", default=[10_000, 100_000, 1_000_000],
                        help="node limits of the 'scaling' section")
    parser.add_argument("--scaling-ref-max", type=int, default=1_000_000,
                        help="largest node limit the NumPy engine runs in the 'scaling' section")
    args = parser.parse_args(argv)
    max_b = min(args.max_b, 5) if args.quick else args.max_b
    repeats = 1 if args.quick else args.repeats
    bs = list(range(1, max_b + 1))
    use_ar = not args.no_ar
    cache = compile_cache.default_cache_dir()  # used where the user opted in (JAXPNE_COMPILE_CACHE)
    whole_loop = compile_cache.whole_loop_kernels_requested()  # the engine's choice on import
    print("## bench_search\n")
    print(f"- command: `python scripts/bench_search.py {' '.join(argv if argv is not None else sys.argv[1:])}`")
    print(f"- machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"jax {jax.__version__} ({jax.default_backend()}), batch mode default `{jax_search.default_batch_mode()}`")
    print(f"- action reduction: {'IK (jaxpne.planning.kinematic_reduction)' if use_ar else 'OFF (kinematics module not available or --no-ar)'}")
    print(f"- persistent compilation cache: {cache}")
    print(f"- XLA_FLAGS: {os.environ.get('XLA_FLAGS', '')!r} (search loops as one kernel: {whole_loop})")
    if "speed" in args.sections:
        section_speed(bs, repeats, use_ar)
    if "table" in args.sections:
        section_table(bs, repeats)
    if "batch" in args.sections:
        section_batch(min(args.batch_b, max_b), repeats, use_ar)
    if "compile" in args.sections:
        section_compile([1, 5, max_b] if max_b > 5 else [1, max_b], use_ar)
    if "fd" in args.sections:
        section_fd(bs, use_ar)
    if "options" in args.sections:
        section_options(bs, use_ar)
    if "largest" in args.sections:
        section_largest(max_b + 1, args.largest_max, use_ar)
    if "scaling" in args.sections:
        section_scaling(args.scaling_b, args.scaling_nodes, args.scaling_ref_max)
    if "process" in args.sections:
        section_process(args.process_b, args.process_rounds, args.baseline_src)
    if "sharding" in args.sections:
        section_sharding(min(args.batch_b, max_b), max(repeats, 3), use_ar)


if __name__ == "__main__":
    main()

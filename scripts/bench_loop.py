#!/usr/bin/env python
"""Cost per expansion of the JAX search loop against its buffer size, for one and the same search.

    python scripts/bench_loop.py                         # bearing b = 8, beta = 5, 10^4 nodes
    python scripts/bench_loop.py --buffers 12288 102400 1003520 --nodes 30000

Runs ``kernel.search_batch`` with the walk from the root (``walk_from = 0``) in one buffer of each
size, so every row builds the same tree (the same expansions) and only the buffer differs: what
grows with the buffer is a per-iteration cost that touches the buffer (docs/performance.md, "Cost
per expansion"). Also counts the fusions of the compiled while-loop bodies that XLA splits over
threads (``outer_dimension_partitions``), the cause found there, and whether XLA:CPU compiled the
search loop as one kernel (only with ``compile_cache.WHOLE_LOOP_FLAG`` in ``XLA_FLAGS``, which
``--whole-loop`` sets). Prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import re
import time

import jax

from jaxpne.problems.bearing import bearing_task
from jaxpne.search import SearchConfig
from jaxpne.search.jax import compile_cache, host as jax_search
from jaxpne.search.jax.kernel import search_batch


def split_in_loop(hlo: str) -> list[str]:
    """Ops of the search loop's body that XLA splits over threads (``lax.map`` over lanes is the outer
    while loop, the search loop the one inside it; a conditional's branch is named by its path)."""
    found = []
    for line in hlo.splitlines():
        name = re.search(r'op_name="([^"]+)"', line)
        if "outer_dimension_partitions" in line and name and name.group(1).count("while/body") >= 2:
            found.append(name.group(1).split("while/body/", 2)[-1])
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bearings", type=int, default=8)
    parser.add_argument("--nodes", type=int, default=10_000)
    parser.add_argument("--buffers", type=int, nargs="+", default=[12288, 102400, 1003520])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--whole-loop", action="store_true", help="compile each loop as one kernel (as the CLI does)")
    args = parser.parse_args()
    if args.whole_loop and not compile_cache.enable_whole_loop_kernels():
        raise SystemExit("--whole-loop: XLA_FLAGS already pass backend options, or an accelerator is installed")
    task = bearing_task(args.bearings)
    cfg = SearchConfig.for_mode("paper", max_nodes=args.nodes)
    print(f"\nbearing b = {args.bearings} without AR, beta = 5, {args.nodes} nodes; load {os.getloadavg()[0]:.1f}\n")
    print(f"XLA_FLAGS: {os.environ.get('XLA_FLAGS', '')!r}\n")
    print("| buffer (slots) | D | expansions | best wall (s) | CPU (s) | us / expansion (wall) | "
          "split fusions in the loop | loop as one kernel | compile (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for size in args.buffers:
        if size < args.nodes + task.num_actions:
            raise SystemExit(f"--buffers: {size} slots cannot hold {args.nodes} nodes plus one expansion")
        buckets = jax_search.shape_buckets(task.num_actions, task.num_words, size, 0, 1)
        task_arrays = jax_search.pack_task(task, None, buckets)
        lanes = jax_search.pack_lanes(task, [cfg], buckets)
        static = dict(capacities=(buckets[2],), prune_repeated=False, use_priority=False, batch_mode="map",
                      walk_from=0, novelty_width=0, num_partitions=2, num_pairs=1)
        start = time.perf_counter()
        fn = jax.jit(search_batch, static_argnames=tuple(static)).lower(task_arrays, lanes, **static).compile()
        compile_s = time.perf_counter() - start
        out = jax.block_until_ready(fn(task_arrays, lanes))
        wall = cpu = float("inf")
        for _ in range(args.repeats):
            start, cpu_start = time.perf_counter(), time.process_time()
            out = jax.block_until_ready(fn(task_arrays, lanes))
            wall, cpu = min(wall, time.perf_counter() - start), min(cpu, time.process_time() - cpu_start)
        expansions = int(out.expansions[0])
        split = split_in_loop(fn.as_text())
        loops, whole = compile_cache.search_loops_as_one_kernel(fn.as_text())
        print(f"| {buckets[2]} | {int(out.size[0])} | {expansions} | {wall:.4f} | {cpu:.4f} | "
              f"{1e6 * wall / expansions:.0f} | {len(split)} {sorted(set(split)) or ''} | {whole} of {loops} | "
              f"{compile_s:.1f} |", flush=True)
    print(f"\nload after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()

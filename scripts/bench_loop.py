#!/usr/bin/env python
"""Cost per expansion of the JAX search loop against its buffer size, for one and the same search.

    python scripts/bench_loop.py                         # bearing b = 8, beta = 5, 10^4 nodes
    python scripts/bench_loop.py --buffers 12288 102400 1003520 --nodes 30000

Runs ``kernel.search_batch`` with the walk from the root (``walk_from = 0``) in one buffer of each
size, so every row builds the same tree (the same expansions) and only the buffer differs: what
grows with the buffer is a per-iteration cost that touches the buffer (docs/performance.md, "Cost
per expansion"). Also counts the fusions of the compiled while-loop bodies that XLA splits over
threads (``outer_dimension_partitions``), the cause found there, and whether XLA:CPU compiled the
search loop as one kernel (the engine's choice on import, ``compile_cache.WHOLE_LOOP_FLAG``;
``--op-by-op`` passes XLA a threshold of 0 instead, so that no loop is one kernel). Prints a markdown table.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time

# before the engine is imported (it chooses whole-loop kernels where XLA_FLAGS pass no backend options)
OP_BY_OP_FLAG = "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=0"
if "--op-by-op" in sys.argv:
    os.environ["XLA_FLAGS"] = f"{os.environ.get('XLA_FLAGS', '')} {OP_BY_OP_FLAG}".strip()

import jax  # noqa: E402

from jaxpne.problems.bearing import bearing_task  # noqa: E402
from jaxpne.search import SearchConfig  # noqa: E402
from jaxpne.search.jax import compile_cache, host as jax_search  # noqa: E402
from jaxpne.search.jax.kernel import search_batch  # noqa: E402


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
    parser.add_argument("--op-by-op", action="store_true",
                        help="run the loops op by op (the engine's default compiles each as one kernel on CPU)")
    args = parser.parse_args()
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
        task_arrays, lanes, spec = jax_search.kernel_inputs(task, [cfg], batch_mode="map", ladder=False, walk_from=0,
                                                      capacity=size)
        start = time.perf_counter()
        fn = jax.jit(search_batch, static_argnames="spec").lower(task_arrays, lanes, spec=spec).compile()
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

#!/usr/bin/env python
"""Compile time of the JAX search against the capacity ladder, and what each ladder costs the search.

    python scripts/bench_compile.py                       # hi1 reading b = 12 (robust), bearing b = 8 (paper)
    python scripts/bench_compile.py --cases hi1-robust --no-search

Each row compiles ``kernel.search_batch`` ahead of time for one ladder of buffer sizes, in this
process, without the persistent compilation cache (so every row is a cold compile), then (unless
``--no-search``) runs it once and checks that every ladder built the same tree (D, expansions, plan).
Ladders: ``doubling`` = 4096 * 2^k up to the capacity (before this change), ``scan-then-full`` =
doubling only while selection scans (below ``WALK_FROM`` slots), then the full capacity (the JAX
engine's default now), ``full`` = one loop over the full buffer, walking from the root
(``walk_from = 0``; what ``engine="auto"`` runs). Prints a markdown table (docs/performance.md).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import jax

from jaxpne.problems.bearing import bearing_task
from jaxpne.problems.domains.readings import write_reading
from jaxpne.pddl.grounding import ground
from jaxpne.planning.kinematic_reduction import bearing_reduction
from jaxpne.pddl.frontend import load_lifted
from jaxpne.search import SearchConfig, common
from jaxpne.search.jax import host as jax_search, kernel

CASES = ("hi1-robust", "b8-paper")


def case_task(name: str):
    """(task, reduction, config, what it is) of a case."""
    if name == "hi1-robust":  # a row of the held-out comparison that needs the JAX engine
        domain, problem = write_reading("hi1", 12, tempfile.mkdtemp())
        task = ground(load_lifted(str(domain), str(problem)))
        return task, bearing_reduction(task, 12)[0], SearchConfig.robust(), "hi1 reading b = 12, --mode robust, AR"
    return bearing_task(8), None, SearchConfig.for_mode("paper", max_nodes=1_000_000), "bearing b = 8, beta = 5, no AR, 10^6 nodes"


def ladders(capacity: int, first: int) -> dict[str, tuple[tuple[int, ...], int]]:
    """name -> (buffer sizes, walk_from)."""
    return {"doubling": (jax_search.capacity_ladder(capacity, first), kernel.WALK_FROM),
            "scan-then-full": (jax_search.capacity_ladder(capacity, first, until=kernel.WALK_FROM), kernel.WALK_FROM),
            "full": ((capacity,), 0)}


def load() -> str:
    return open("/proc/loadavg").read().split()[0] if os.path.exists("/proc/loadavg") else "?"


def run_case(name: str, search: bool, only: list[str] | None = None) -> None:
    task, reduction, cfg, what = case_task(name)
    bound = common.children_bound(task, reduction)
    task_arrays, lanes, spec = jax_search.kernel_inputs(task, [cfg], reduction, ladder=False)
    capacity = spec.capacities[-1]
    first = jax_search._round_up(max(4096, 4 * bound), 4096)
    print(f"\n### {what} (A = {task_arrays.enabled.shape[0]}, W = {task_arrays.init.shape[0]}, capacity {capacity})\n")
    print("| ladder | buffer sizes | loops | trace + lower (s) | compile (s) | search (s) | search CPU (s) | "
          "us / node | D | load |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    seen = None
    for label, (sizes, walk_from) in ladders(capacity, first).items():
        if only and label not in only:
            continue
        row_spec = spec.replace(capacities=sizes, walk_from=walk_from)
        start = time.perf_counter()
        lowered = jax.jit(kernel.search_batch, static_argnames="spec").lower(task_arrays, lanes, spec=row_spec)
        traced = time.perf_counter() - start
        fn = lowered.compile()
        compiled = time.perf_counter() - start - traced
        cells = ["-", "-", "-", "-"]
        if search:
            start, cpu = time.perf_counter(), time.process_time()  # CPU seconds: less inflated by the load
            out = jax.device_get(jax.block_until_ready(fn(task_arrays, lanes)))
            wall, cpu = time.perf_counter() - start, time.process_time() - cpu
            size, expansions = int(out.size[0]), int(out.expansions[0])
            outcome = (size, expansions, int(out.goal_node[0]))
            assert seen is None or outcome == seen, f"ladder {label} built another tree: {outcome} vs {seen}"
            seen = outcome
            cells = [f"{wall:.2f}", f"{cpu:.2f}", f"{1e6 * wall / size:.1f}", f"{size}"]
        print(f"| {label} | {', '.join(map(str, sizes))} | {len(sizes)} | {traced:.2f} | {compiled:.2f} | "
              f"{' | '.join(cells)} | {load()} |", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    parser.add_argument("--no-search", action="store_true", help="compile only")
    parser.add_argument("--ladders", nargs="+", choices=("doubling", "scan-then-full", "full"), default=None,
                        help="only these ladders (default: all three)")
    args = parser.parse_args(argv)
    print(f"jax {jax.__version__} ({jax.default_backend()}), {os.cpu_count()} cores, load {load()}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    for name in args.cases:
        run_case(name, not args.no_search, args.ladders)


if __name__ == "__main__":
    main()

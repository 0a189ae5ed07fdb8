"""Time ``jaxpne replay PLAN --html`` on long valid plans of the bearing task.

    python scripts/bench_replay.py [--steps 1000 10000] [--bearings 2] [--src DIR] [--timeout 300]

A plan of N steps: cycles of one pick and the place that puts the bearing back (the state after a
cycle is the state before it), then the plan ``jaxpne plan`` finds for the task; every cycle's actions
are kinematically feasible, so no IK warning is printed. The plan is validated by the replay itself
(``jaxpne validate`` accepts it too). Each size runs ``jaxpne replay`` as its own process with
``PYTHONPATH=--src`` (default: this checkout), so the same script times another checkout (e.g. the
main branch) on the same plans: the before/after pair of one run. Prints one markdown row per size:
steps, wall seconds, HTML size, exit code.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CYCLE = ("(pick-top r1 be1 t1-s1)", "(place-top r1 be1 t1-s1)")  # back to the state before it


def long_plan(num_bearings: int, steps: int) -> list[str]:
    """A valid plan of ``steps`` steps or one more (whole cycles first, then the found plan)."""
    import numpy as np

    from jaxpne.problems.bearing import bearing_task
    from jaxpne.planning.planner import plan_task
    from jaxpne.search import SearchConfig
    from jaxpne.core.validate import validate_plan

    task = bearing_task(num_bearings)
    a, b = (task.action_index(n) for n in CYCLE)
    assert np.array_equal(task.successor(task.successor(task.init, a), b), task.init), "the cycle is no cycle"
    found = plan_task(task, SearchConfig.robust(), engine="numpy", bearings=num_bearings).plan
    if found is None:
        raise SystemExit(f"no plan found for b = {num_bearings}")
    cycles = max(0, -(-(steps - len(found)) // 2))
    plan = [a, b] * cycles + list(found)
    result = validate_plan(task, plan)
    assert result.ok, result.message
    return [task.action_names[i] for i in plan]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, nargs="+", default=[1000, 10_000])
    parser.add_argument("--bearings", type=int, default=2)
    parser.add_argument("--src", default=str(ROOT), help="checkout whose jaxpne runs the replay")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per replay")
    args = parser.parse_args(argv)
    print(f"src {args.src}\n\n| steps | wall s | HTML MB | exit |\n|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="jaxpne-bench-replay-") as tmp:
        for steps in args.steps:
            names = long_plan(args.bearings, steps)
            plan = Path(tmp) / f"plan-{len(names)}.txt"
            plan.write_text("\n".join(names) + "\n")
            html = Path(tmp) / f"replay-{len(names)}.html"
            env = {**os.environ, "PYTHONPATH": args.src}
            start = time.perf_counter()
            try:
                proc = subprocess.run([sys.executable, "-m", "jaxpne.cli", "replay", str(plan), "--bearings",
                                       str(args.bearings), "--html", str(html)], env=env, cwd=args.src,
                                      capture_output=True, text=True, timeout=args.timeout)
                code = str(proc.returncode)
                if proc.returncode:
                    print(proc.stderr[-2000:], file=sys.stderr)
            except subprocess.TimeoutExpired:
                code = f"killed at {args.timeout:.0f} s"
            wall = time.perf_counter() - start
            size = f"{html.stat().st_size / 1e6:.1f}" if html.exists() else "-"
            print(f"| {len(names)} | {wall:.1f} | {size} | {code} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python
"""Whole-process wall time of ``jaxpne plan`` beside Fast Downward (lama-first) on the same PDDL files.

    python scripts/bench_process.py                          # bearing b = 8, 10 rounds
    python scripts/bench_process.py --rounds 20 --baseline-src /path/to/older/checkout
    python scripts/bench_search.py --sections process        # the same, as a section of the benchmark

Every round runs each command once, in turn (alternating, so that a change of the machine's load
hits every command alike); the table gives the median, the quartiles and the extremes over the
rounds, the ratio of medians to Fast Downward, the CPU seconds (user + system, the process and the
children it waits for: on a loaded machine the steadier figure) and the load average before and
after. Commands:

- ``jaxpne plan`` with the ground task not cached (its entry deleted before each run, so the run
  parses, grounds and stores it: a first run on these files) and cached (the entry from the run
  before: a repeated run on unchanged files). Both read the IK table from its cache, as every run
  after the first on a machine does.
- ``--baseline-src DIR``: ``jaxpne plan`` of another checkout (e.g. the code before a change).
- ``fast-downward.py --alias lama-first`` (``up-fast-downward``, as :mod:`jaxpne.peers` runs it).
- ``jaxpne plan --help`` and ``jaxpne plan`` on a missing file (exit 2): start-up alone.

All children run without ``PYTHONDONTWRITEBYTECODE`` (a warm-up round writes the bytecode caches,
as an installed package has them; Fast Downward's translator ships its own).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def quartiles(values):
    q = statistics.quantiles(values, n=4, method="inclusive") if len(values) > 1 else [values[0]] * 3
    return q[0], q[1], q[2]


def commands_for(domain: str, problem: str, tmp: str, baseline_src: str | None):
    """name -> (argv, PYTHONPATH, expected exit code, entry to delete first or None)."""
    from jaxpne import task_cache
    from jaxpne.peers import fast_downward_script

    cli = [sys.executable, "-m", "jaxpne.cli", "plan"]
    entry = task_cache.cache_dir() / (task_cache.task_key(
        domain, Path(domain).read_bytes(), problem, Path(problem).read_bytes()) + ".pkl")
    out = {
        "jaxpne plan (ground task not cached)": (cli + [domain, problem], str(REPO), 0, entry),
        "jaxpne plan (ground task cached)": (cli + [domain, problem], str(REPO), 0, None),
    }
    if baseline_src:
        out[f"jaxpne plan, checkout {baseline_src}"] = (cli + [domain, problem], baseline_src, 0, None)
    script = fast_downward_script()
    if script is not None:
        out["fast-downward --alias lama-first"] = ([sys.executable, str(script), "--alias", "lama-first",
                                                    domain, problem], str(REPO), 0, None)
    out["jaxpne plan --help"] = (cli + ["--help"], str(REPO), 0, None)
    out["jaxpne plan (missing file, exit 2)"] = (cli + [str(Path(tmp) / "missing.pddl"), problem], str(REPO), 2, None)
    return out


def run_rounds(b: int, rounds: int, baseline_src: str | None = None) -> dict:
    from jaxpne.bearing import write_bearing_task

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory(prefix="jaxpne-process-") as tmp:
        domain, problem = (str(p) for p in write_bearing_task(b, tmp))
        commands = commands_for(domain, problem, tmp, baseline_src)
        walls = {name: [] for name in commands}
        cpus = {name: [] for name in commands}
        load_before = os.getloadavg()
        for r in range(rounds + 1):  # round 0: warm-up (bytecode, IK table, page cache), not counted
            for name, (argv, src, want, entry) in commands.items():
                if entry is not None:
                    entry.unlink(missing_ok=True)
                usage = resource.getrusage(resource.RUSAGE_CHILDREN)
                start = time.perf_counter()
                proc = subprocess.run(argv, cwd=tmp, env={**env, "PYTHONPATH": src}, capture_output=True)
                wall = time.perf_counter() - start
                after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the process and the children it waited for
                cpu = (after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime)
                if proc.returncode != want:
                    raise RuntimeError(f"{name}: exit {proc.returncode}: {proc.stderr.decode()[-400:]}")
                if r:
                    walls[name].append(wall)
                    cpus[name].append(cpu)
        load_after = os.getloadavg()
    return {"b": b, "rounds": rounds, "walls": walls, "cpus": cpus, "load_before": load_before, "load_after": load_after}


def print_table(out: dict) -> None:
    walls = out["walls"]
    fd_name = "fast-downward --alias lama-first"
    fd = statistics.median(walls[fd_name]) if fd_name in walls else None
    lb, la = out["load_before"], out["load_after"]
    print(f"\n### Whole process, bearing b = {out['b']} from PDDL files ({out['rounds']} alternating rounds; "
          f"load average before {lb[0]:.1f} / {lb[1]:.1f} / {lb[2]:.1f}, after {la[0]:.1f} / {la[1]:.1f} / {la[2]:.1f})\n")
    cpus = out["cpus"]
    fd_cpu = statistics.median(cpus[fd_name]) if fd_name in cpus else None
    print("| command | median wall (s) | quartiles (s) | min - max (s) | median / Fast Downward's | "
          "median CPU (s) | CPU / Fast Downward's |")
    print("|---|---|---|---|---|---|---|")
    for name, w in walls.items():
        med, cpu = statistics.median(w), statistics.median(cpus[name])
        q1, _, q3 = quartiles(w)
        ratio, cpu_ratio = (f"{med / fd:.2f}", f"{cpu / fd_cpu:.2f}") if fd else ("", "")
        print(f"| `{name}` | {med:.3f} | {q1:.3f} - {q3:.3f} | {min(w):.3f} - {max(w):.3f} | {ratio} | "
              f"{cpu:.3f} | {cpu_ratio} |")
    if fd:
        for name in ("jaxpne plan (ground task not cached)", "jaxpne plan (ground task cached)"):
            paired = [a / f for a, f in zip(walls[name], walls[fd_name])]
            print(f"\n{name}: median of the per-round ratios to Fast Downward {statistics.median(paired):.2f} "
                  f"(rounds: {', '.join(f'{x:.2f}' for x in paired)}; target <= 1)")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--b", type=int, default=8, help="bearings of the task (default 8)")
    parser.add_argument("--rounds", type=int, default=10, help="alternating rounds counted (default 10)")
    parser.add_argument("--baseline-src", default=None, help="also time `jaxpne plan` of this checkout")
    args = parser.parse_args(argv)
    print_table(run_rounds(args.b, args.rounds, args.baseline_src))


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    main()

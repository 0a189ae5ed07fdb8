#!/usr/bin/env python
"""jaxpne beside Fast Downward and pyperplan, timed like with like, on the AR-reduced bearing task.

    python scripts/like_with_like.py [--bearings 1 4 8 12] [--timeout 60]

Two comparisons, both on the same exported grounded PDDL files (``jaxpne.pddl.ground_writer``, one parameterless
action per feasible ground action) and all as subprocesses:

* **whole process**: wall time from the command line to the plan: interpreter start, imports, parsing,
  grounding (FD: translate + search; jaxpne: also the JAX compilation). jaxpne runs twice, with an empty
  cache folder (``$JAXPNE_CACHE_DIR``: JAX compilation cache and IK cache) and again with it filled;
  ``jaxpne plan --bearings B`` (the user's command, IK included) runs with an empty cache.
* **search only**: each planner's own report of its search: jaxpne's ``T_L`` (``--json``), Fast Downward's
  ``Search time``, pyperplan's ``Search time`` log line.

Prints a markdown table; writes nothing. Numbers are what this machine gives at its current load.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from jaxpne.problems.bearing import bearing_task
from jaxpne.pddl.ground_writer import write_grounded_pddl
from jaxpne.planning.kinematic_reduction import bearing_reduction
from jaxpne.apps.eval.peers import fast_downward_script


FAILURES: list[str] = []  # why a cell is '-': printed under the table


def timed(cmd: list[str], cwd: Path, timeout: float, env: dict | None = None) -> tuple[float | None, str]:
    """(wall seconds or None on timeout / failure, stdout + stderr)."""
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                              env={**os.environ, **(env or {})})
    except subprocess.TimeoutExpired:
        FAILURES.append(f"{' '.join(cmd[1:3])}: timeout after {timeout:.0f} s")
        return None, "timeout"
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-1:] or [""]
        FAILURES.append(f"{' '.join(cmd[1:3])}: exit {proc.returncode}: {tail[0][:160]}")
    return (wall if proc.returncode == 0 else None), proc.stdout + proc.stderr


def last_float(pattern: str, text: str) -> float | None:
    found = re.findall(pattern, text)
    return float(found[-1]) if found else None


def measure(b: int, timeout: float) -> dict:
    task = bearing_task(b)
    reduction, _ = bearing_reduction(task, b)
    row = {"b": b}
    with tempfile.TemporaryDirectory(prefix="jaxpne-like-") as tmp:
        work = Path(tmp)
        domain, problem = (str(p) for p in write_grounded_pddl(task, work, keep=reduction.feasible_actions))
        jaxpne = [sys.executable, "-m", "jaxpne.cli", "plan", "--mode", "paper"]  # the paper's settings, as measured
        cache = {"JAXPNE_CACHE_DIR": str(work / "cache")}
        row["jaxpne_cold"], out = timed(jaxpne + [domain, problem, "--json"], work, timeout, cache)
        row["jaxpne_T_L"] = json.loads(out[out.index("{"):])["T_L"] if row["jaxpne_cold"] else None
        row["jaxpne_warm"], _ = timed(jaxpne + [domain, problem, "--json"], work, timeout, cache)
        # the paper's reading, the one exported above (the default of --bearings is the cell's)
        row["jaxpne_bearings"], _ = timed(jaxpne + ["--bearings", str(b), "--reading", "paper", "--json"], work, timeout,
                                          {"JAXPNE_CACHE_DIR": str(work / "cache-bearings")})
        fd = [sys.executable, str(fast_downward_script()), "--alias", "lama-first", domain, problem]
        row["fd_wall"], out = timed(fd, work, timeout)
        row["fd_search"] = last_float(r"Search time: ([0-9.]+(?:e[+-]?[0-9]+)?)s", out) if row["fd_wall"] else None
        pp = [sys.executable, "-m", "pyperplan", "-s", "gbf", "-H", "hff", domain, problem]
        row["pyperplan_wall"], out = timed(pp, work, timeout)
        row["pyperplan_search"] = last_float(r"Search time: ([0-9.]+(?:e[+-]?[0-9]+)?)", out) if row["pyperplan_wall"] else None
    return row


def cell(v, digits=2):
    return "-" if v is None else f"{v:.{digits}f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bearings", type=int, nargs="+", default=[1, 4, 8, 12])
    ap.add_argument("--timeout", type=float, default=60.0)
    args = ap.parse_args(argv)
    print("| b | jaxpne whole, empty cache s | jaxpne whole, warm cache s | `jaxpne plan --bearings B` whole, "
          "empty cache s | FD lama-first whole s | pyperplan whole s | jaxpne search T_L s | FD search s "
          "| pyperplan search s |")
    print("|" + "---|" * 9)
    for b in args.bearings:
        r = measure(b, args.timeout)
        print(f"| {b} | {cell(r['jaxpne_cold'])} | {cell(r['jaxpne_warm'])} | {cell(r['jaxpne_bearings'])} | "
              f"{cell(r['fd_wall'])} | {cell(r['pyperplan_wall'])} | {cell(r['jaxpne_T_L'], 3)} | "
              f"{cell(r['fd_search'], 3)} | {cell(r['pyperplan_search'], 3)} |", flush=True)
    for line in FAILURES:
        print(f"- {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

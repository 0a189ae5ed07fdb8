#!/usr/bin/env python
"""Front-end time and peak memory per phase against the problem size, beside Fast Downward's translator.

    python scripts/bench_grounding_scale.py                          # 10^3, 10^4, 10^5, 10^6 objects
    python scripts/bench_grounding_scale.py --sizes 1000 3000 10000 --no-fd
    python scripts/bench_grounding_scale.py --baseline-src /path/to/older/checkout --sizes 1000 3000

The generated task has ``n`` objects of one type, one predicate pair ``(raw ?x)`` / ``(done ?x)`` and
one one-parameter action ``finish ?x`` (``raw`` -> ``done``): ``2 n`` atoms, ``n`` ground actions,
``n`` initial facts and ``n`` goal atoms, one object, fact and goal atom per line (the problem file
is about 44 bytes per object). At ``n = 10^6`` that is 10^6 ground actions.

Each size runs in a fresh process per checkout (``JAXPNE_TASK_CACHE=0``), with the address space
capped at ``--mem-limit`` so that a blow-up stops there and not in the machine. Phases, from the
front end's own progress calls:

- read: reading both files and the text rewrites for the parser (timed on their own, before the rest);
- parse: the ``pddl`` parser (Lark) on both files, less the read time;
- check: the checks of :func:`jaxpne.pddl.frontend.load_lifted` after the parse;
- ground: relaxed reachability and the ground actions' index sets;
- pack: the :class:`~jaxpne.core.task.Task` (atom and action names, index sets, init and goal words).

Times are CPU seconds (user + system; the wall time is in the JSON lines): on the shared 2-core
machine the wall clock of one process mostly measures the other jobs. Peak memory is the process's peak resident set (``ru_maxrss``) at the end of each phase, so it only
grows. Fast Downward's translator (``fast-downward.py --translate``, ``up-fast-downward``, as
:mod:`jaxpne.apps.eval.peers` finds it) runs on the same files in the same run, as a whole process (its wall time
and peak resident set; it parses, grounds, and also computes invariants and writes its SAS+ file).
The table ends with a least-squares fit ``t = a + b n`` of the front end's total and the time per
object at every size, relative to the smallest size.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from jaxpne.core.stats import linear_fit

ROOT = Path(__file__).resolve().parent.parent
PHASES = ("read", "parse", "check", "ground", "pack")

DOMAIN = """(define (domain scale) (:requirements :strips :typing) (:types item)
  (:predicates (raw ?x - item) (done ?x - item))
  (:action finish :parameters (?x - item) :precondition (raw ?x) :effect (and (done ?x) (not (raw ?x)))))
"""


def write_problem(n: int, folder: Path) -> tuple[Path, Path]:
    domain, problem = folder / "scale-domain.pddl", folder / f"scale-{n}.pddl"
    domain.write_text(DOMAIN)
    with open(problem, "w") as f:
        f.write(f"(define (problem scale-{n}) (:domain scale)\n  (:objects\n")
        f.writelines(f"    o{i} - item\n" for i in range(n))
        f.write("  )\n  (:init\n")
        f.writelines(f"    (raw o{i})\n" for i in range(n))
        f.write("  )\n  (:goal (and\n")
        f.writelines(f"    (done o{i})\n" for i in range(n))
        f.write("  )))\n")
    return domain, problem


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def worker(domain: str, problem: str) -> None:
    """In the checkout on ``PYTHONPATH``: one JSON line of phase times and peaks."""
    from jaxpne.pddl import compat
    from jaxpne.pddl.grounding import ground
    from jaxpne.core.inputs import read_input_text
    from jaxpne.pddl.frontend import load_lifted

    clock = time.process_time  # CPU seconds: on a shared machine the wall clock mostly measures the others
    out: dict = {"imports_peak_mb": peak_mb()}
    t0, w0 = clock(), time.perf_counter()
    for path in (domain, problem):
        compat.rewrite_for_parser(read_input_text(path, "PDDL file")[0])
    out["read_s"], out["read_peak_mb"] = clock() - t0, peak_mb()

    marks: list[tuple[str, float, float]] = []

    def progress(message: str) -> None:
        marks.append((message, clock(), peak_mb()))

    t1 = clock()
    try:
        lifted = load_lifted(domain, problem, progress=progress)
    except TypeError:  # a checkout before the front end's progress calls: its checks count as parsing
        lifted = load_lifted(domain, problem)
        marks.append(("checking", clock(), peak_mb()))
    t2 = clock()
    check_start = next((t for m, t, _ in marks if m.startswith("checking")), t1)
    out["parse_s"] = max(0.0, check_start - t1 - out["read_s"])
    out["parse_peak_mb"] = next((p for m, _, p in marks if m.startswith("checking")), peak_mb())
    out["check_s"], out["check_peak_mb"] = t2 - check_start, peak_mb()
    marks.clear()
    try:
        task = ground(lifted, progress=progress, max_ground_actions=None)
    except TypeError:  # a checkout before the limit moved into grounding
        task = ground(lifted, progress=progress)
    t3 = clock()
    pack = next(((t, p) for m, t, p in marks if m.startswith("packing")), None)
    if pack is None:  # a checkout without the packing mark: all of it counts as grounding
        pack = (t3, peak_mb())
    out["ground_s"], out["ground_peak_mb"] = pack[0] - t2, pack[1]
    out["pack_s"], out["pack_peak_mb"] = t3 - pack[0], peak_mb()
    out["front_end_wall_s"] = time.perf_counter() - w0
    out["atoms"], out["actions"] = task.num_atoms, task.num_actions
    print(json.dumps(out), flush=True)


def limit_memory(limit_bytes: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
    return apply


def run_front_end(src: str, domain: Path, problem: Path, timeout_s: float, mem_limit: int) -> dict:
    env = dict(os.environ, PYTHONPATH=src, JAXPNE_TASK_CACHE="0", PYTHONHASHSEED="0")
    try:
        run, usage = timed([sys.executable, str(Path(__file__).resolve()), "--worker", str(domain), str(problem)],
                           None, env, timeout_s, mem_limit)
    except subprocess.TimeoutExpired:
        return {"failed": f"timeout after {timeout_s:g} s"}
    if run.returncode != 0:
        tail = (run.stderr.strip().splitlines() or ["?"])[-1]
        return {"failed": f"exit {run.returncode}: {tail[:160]}"}
    return {**json.loads(run.stdout.strip().splitlines()[-1]), "process_wall_s": usage["wall_s"],
            "process_cpu_s": usage["cpu_s"], "process_peak_mb": usage["peak_mb"]}


def run_fd_translator(domain: Path, problem: Path, timeout_s: float, mem_limit: int) -> dict:
    sys.path.insert(0, str(ROOT))
    from jaxpne.apps.eval.peers import fast_downward_script

    script = fast_downward_script()
    if script is None:
        return {"failed": "up-fast-downward not installed"}
    with tempfile.TemporaryDirectory(prefix="jaxpne-fd-translate-") as tmp:
        try:
            run, usage = timed([sys.executable, str(script), "--translate", str(domain.resolve()),
                                str(problem.resolve())], tmp, None, timeout_s, mem_limit)
        except subprocess.TimeoutExpired:
            return {"failed": f"timeout after {timeout_s:g} s"}
        ok = run.returncode == 0 and (Path(tmp) / "output.sas").is_file()
    if not ok:
        return {"failed": f"exit {run.returncode}"}
    return usage


def timed(cmd: list[str], cwd, env, timeout_s: float, mem_limit: int):
    """Run ``cmd`` under ``/usr/bin/time``: ``(run, {wall_s, cpu_s, peak_mb})`` of it and the children it
    waits for (the Fast Downward driver starts the translator as its child)."""
    with tempfile.NamedTemporaryFile("r", suffix=".time") as report:
        run = subprocess.run(["/usr/bin/time", "-f", "%e %U %S %M", "-o", report.name, *cmd], cwd=cwd, env=env,
                             capture_output=True, text=True, timeout=timeout_s, preexec_fn=limit_memory(mem_limit))
        wall, user, system, kb = report.read().strip().splitlines()[-1].split()
    return run, {"wall_s": float(wall), "cpu_s": float(user) + float(system), "peak_mb": int(kb) / 1024}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--src", default=str(ROOT), help="checkout under test (default: this one)")
    ap.add_argument("--baseline-src", help="another checkout, run on the same files after this one")
    ap.add_argument("--no-fd", action="store_true", help="leave out Fast Downward's translator")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per process (default 1800)")
    ap.add_argument("--mem-limit-gb", type=float, default=6.0, help="address space per process (default 6)")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(*args.worker)
        return 0
    mem_limit = int(args.mem_limit_gb * 2**30)
    checkouts = {"jaxpne": args.src} | ({"baseline": args.baseline_src} if args.baseline_src else {})
    rows = []
    print(f"load average at start: {os.getloadavg()[0]:.1f}", flush=True)
    with tempfile.TemporaryDirectory(prefix="jaxpne-scale-") as tmp:
        for n in sorted(args.sizes):
            domain, problem = write_problem(n, Path(tmp))
            row = {"objects": n, "problem_bytes": problem.stat().st_size, "load": os.getloadavg()[0]}
            for name, src in checkouts.items():
                row[name] = run_front_end(src, domain, problem, args.timeout, mem_limit)
            if not args.no_fd:
                row["fd"] = run_fd_translator(domain, problem, args.timeout, mem_limit)
            rows.append(row)
            print(json.dumps(row), flush=True)
            problem.unlink()

    print()
    for name in checkouts:
        print(f"### {name} ({checkouts[name]})\n")
        print("| objects | file MB | " + " | ".join(f"{p} s (peak MB)" for p in PHASES)
              + " | front end s | s per 10^6 objects | process CPU s (peak MB) | FD translator CPU s (peak MB) | / FD |")
        print("|" + "---|" * (len(PHASES) + 7))
        good = []
        for row in rows:
            r, fd = row[name], row.get("fd", {})
            fd_cell = f"{fd['cpu_s']:.2f} ({fd['peak_mb']:.0f})" if "cpu_s" in fd else fd.get("failed", "-")
            if "failed" in r:
                print(f"| {row['objects']:,} | {row['problem_bytes'] / 1e6:.2f} | {r['failed']} |"
                      + " |" * (len(PHASES) + 3) + f" {fd_cell} | |")
                continue
            total = sum(r[f"{p}_s"] for p in PHASES)
            good.append((row["objects"], total))
            ratio = f"{r['process_cpu_s'] / fd['cpu_s']:.2f}" if "cpu_s" in fd else "-"
            print(f"| {row['objects']:,} | {row['problem_bytes'] / 1e6:.2f} | "
                  + " | ".join(f"{r[p + '_s']:.2f} ({r[p + '_peak_mb']:.0f})" for p in PHASES)
                  + f" | {total:.2f} | {total / row['objects'] * 1e6:.1f} | {r['process_cpu_s']:.2f} "
                  f"({r['process_peak_mb']:.0f}) | {fd_cell} | {ratio} |")
        if len(good) >= 2:
            b, a, r2 = linear_fit([x for x, _ in good], [y for _, y in good])
            base = good[0][1] / good[0][0]
            print(f"\nfit: t = {a:.3f} s + {b * 1e6:.2f} us x objects (R^2 = {r2:.4f}); time per object "
                  "relative to the smallest size: " + ", ".join(f"{x:,}: {y / x / base:.2f}" for x, y in good))
        print("(times are CPU seconds, user + system; / FD: this whole process, imports included, over the "
              "translator's whole process)\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

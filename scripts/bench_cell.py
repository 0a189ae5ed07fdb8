"""The whole cell per b and camera seed: ``jaxpne cell`` as a fresh process each run (a cold start:
imports, the IK solve of the detected scene, the collision level, the search, every step's motion,
the HTML), its report and its wall time, as a markdown table.

    python scripts/bench_cell.py [--bearings 1 2 ... 9] [--seeds 0 1 2] [--mode MODE] [--timeout 900]
        [--out DIR] [--jsonl FILE]

CPU [s] is the run's own CPU time (user + system of the process): on a shared machine the wall time
grows with the load, the CPU time much less. A run succeeds when ``jaxpne cell`` exits 0: a plan found, every step motion-planned, the playback
written. Each row is appended to ``--jsonl`` as soon as it is done (a long sweep keeps what it has).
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from jaxpne.search.presets import DEFAULT_MODE  # noqa: E402


def run(b: int, seed: int, mode: str, out: Path, timeout: float) -> dict:
    cmd = [sys.executable, "-m", "jaxpne.cli", "cell", "--bearings", str(b), "--camera-seed", str(seed),
           "--mode", mode, "--out", str(out), "--quiet"]
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    load = os.getloadavg()[0]
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
        code, tail = proc.returncode, (proc.stdout + proc.stderr).strip().splitlines()[-1:]
    except subprocess.TimeoutExpired:
        code, tail = None, [f"timeout after {timeout:.0f} s"]
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)  # the run's CPU, whatever the load
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() else {}
    return {"b": b, "seed": seed, "mode": mode, "exit": code, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1), "load": round(load, 1),
            "report": report, "last_line": tail[0] if tail else ""}


def row(r: dict) -> str:
    rep, st = r["report"], r["report"].get("stage_s", {})
    ok = "yes" if r["exit"] == 0 else f"no (exit {r['exit']}: {rep.get('status', r['last_line'])})"
    cells = [r["b"], r["seed"], ok, rep.get("D", "-"), rep.get("L", "-"),
             f"{rep.get('steps_motion_planned', '-')} / {rep.get('steps', rep.get('L', '-'))}",
             rep.get("checked_configurations", "-")]
    cells += [f"{st[s]:.1f}" if s in st else "-" for s in ("localize", "plan", "motion", "playback")]
    cells += [f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}" if "cpu_s" in r else "-", r["load"]]
    return "| " + " | ".join(str(c) for c in cells) + " |"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bearings", type=int, nargs="+", default=list(range(1, 10)))
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--mode", default=DEFAULT_MODE, help=f"search mode (default: the command line's, {DEFAULT_MODE})")
    p.add_argument("--timeout", type=float, default=900.0)
    p.add_argument("--out", default=None, help="keep each run's folder here (default: a temporary folder)")
    p.add_argument("--jsonl", default=None, help="append each run's row here as JSON")
    args = p.parse_args()
    print("| b | camera seed | success | D | L | steps motion-planned | checked configurations | localize [s] "
          "| plan [s] | motion [s] | playback [s] | wall [s] | CPU [s] | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bench-cell-") as tmp:
        base = Path(args.out or tmp)
        for b in args.bearings:
            for seed in args.seeds:
                r = run(b, seed, args.mode, base / f"b{b}-s{seed}", args.timeout)
                print(row(r), flush=True)
                if args.jsonl:
                    with open(args.jsonl, "a") as f:
                        f.write(json.dumps(r) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

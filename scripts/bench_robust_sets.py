#!/usr/bin/env python
"""A jaxpne mode against LAPKT's BFWS on the IPC sets, problem by problem, in one run.

    python scripts/bench_robust_sets.py --out rows.jsonl                      # the CLI, --mode robust, + BFWS
    python scripts/bench_robust_sets.py --sets wide --jaxpne "--mode paper" --no-bfws --out paper.jsonl
    python scripts/bench_robust_sets.py --variant '{"tie_break": "newest"}' --max-nodes 200000 --out v.jsonl
    python scripts/bench_robust_sets.py --summary rows.jsonl [more.jsonl ...]  # the tables of docs/search.md

Sets: ``dev`` = the 30 problems of ``../shared/benchmarks``, ``wide`` = the 48 of
``../shared/benchmarks-wide``, ``adl`` = the 31 of ``../shared/benchmarks-adl`` (every ``*.pddl``
beside a ``domain.pddl``). Each problem runs, one
after the other and paired (the same machine load), as:

* **jaxpne** as a user runs it (default): ``python -m jaxpne.cli plan DOMAIN PROBLEM --json`` plus the
  ``--jaxpne`` flags (default ``--mode robust``), a whole process killed after ``--timeout`` s;
  the row records D, expansions, the search's L, the reported (shortened) L, the engine, the search
  time and the whole-process time. The CLI validates every plan it returns.
* **a variant** of the robust preset (``--variant JSON``: ``SearchConfig.robust(**JSON)``) on the
  NumPy engine in a child process with ``--max-nodes`` as its node limit, so that D and the
  expansions do not depend on the load; the plan is validated (``check_plan``).
* **LAPKT's BFWS** (its default dual configuration, ``jaxpne.apps.eval.peers.run_lapkt``) as a whole process
  with the same timeout, unless ``--no-bfws``;
* with ``--fd``, **Fast Downward lama-first** too (``jaxpne.apps.eval.peers.run_fast_downward``),
  whole process, the same timeout.

``--readings hi1,reach --bearings 1-16`` adds bearing readings (``jaxpne.problems.domains.readings``, written to a
scratch folder; the CLI runs them with ``--no-ar``, as the comparison with the peers does);
``--dir FOLDER`` adds every problem beside a ``FOLDER/*/domain.pddl`` (also with ``--no-ar``).

Rows are JSON lines, appended as each problem ends (a run that is stopped keeps what it did).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" if (ROOT.parent / "shared").is_dir() else Path("/work/shared")
SETS = {"dev": "benchmarks", "wide": "benchmarks-wide", "adl": "benchmarks-adl"}
SUMMARY_SETS = (*SETS, "readings", "dir")


def problems(set_name: str) -> list[Path]:
    base = SHARED / SETS[set_name]
    found = []
    for domain in sorted(base.glob("*/domain.pddl")):
        found += sorted(p for p in domain.parent.glob("*.pddl") if p.name != "domain.pddl")
    return found


def reading_problems(readings: str, bearings: str, folder: Path) -> list[tuple[str, Path]]:
    from jaxpne.problems.domains.readings import write_reading

    first, _, last = bearings.partition("-")
    out = []
    for reading in readings.split(","):
        for b in range(int(first), int(last or first) + 1):
            domain, problem = write_reading(reading, b, folder / f"{reading}-{b}")
            if domain.name != "domain.pddl":
                domain.rename(domain.parent / "domain.pddl")
            out.append((f"{reading}/b{b}", problem))
    return out


def run_cli(problem: Path, flags: list[str], timeout_s: float) -> dict:
    from jaxpne.apps.eval.peers import run_process

    cmd = [sys.executable, "-m", "jaxpne.cli", "plan", str(problem.parent / "domain.pddl"), str(problem),
           "--json", *flags]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    run = run_process(cmd, ROOT, timeout_s, env)
    row = dict(wall_s=round(run.wall_s, 2))
    if run.timed_out:
        return {**row, "solved": False, "reason": "timeout"}
    try:
        out = json.loads(run.stdout)
    except json.JSONDecodeError:
        tail = (run.stdout + run.stderr).strip().splitlines()[-1:] or [""]
        return {**row, "solved": False, "reason": f"exit {run.returncode}: {tail[0][:100]}"}
    short = out.get("shortening") or {}
    return {**row, "solved": out["solved"], "reason": out["reason"], "D": out["D"],
            "expansions": out["num_expansions"], "L_search": len(short.get("search_plan_names", out["plan"])),
            "L": out["L"], "engine": out["engine"], "search_s": round(out["T_L"], 2),
            "compile_s": round(out.get("compile_time_s", 0.0), 2)}


def _variant_child(problem: str, variant: str, max_nodes: int) -> None:
    """In the child process: the NumPy engine on one problem, one JSON line on stdout."""
    from jaxpne.pddl.grounding import load_task
    from jaxpne.search import SearchConfig, check_plan, numpy_engine

    task = load_task(Path(problem).parent / "domain.pddl", problem)
    result = numpy_engine.search(task, SearchConfig.robust(**json.loads(variant), max_nodes=max_nodes))
    if result.solved:
        check_plan(task, result)  # raises on an invalid plan
    print(json.dumps(dict(solved=result.solved, reason=result.reason, D=result.D,
                          expansions=result.num_expansions, L_search=result.L, engine=result.engine,
                          first_pass_nodes=result.first_pass_nodes, N=task.num_subgoals,
                          search_s=round(result.T_L, 2))))


def run_variant(problem: Path, variant: str, max_nodes: int, timeout_s: float) -> dict:
    from jaxpne.apps.eval.peers import run_process

    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(problem), "--variant", variant,
           "--max-nodes", str(max_nodes)]
    run = run_process(cmd, ROOT, timeout_s, dict(os.environ, PYTHONPATH=str(ROOT)))
    row = dict(wall_s=round(run.wall_s, 2))
    if run.timed_out:
        return {**row, "solved": False, "reason": "timeout"}
    lines = run.stdout.strip().splitlines()
    if run.returncode != 0 or not lines:
        tail = (run.stdout + run.stderr).strip().splitlines()[-1:] or [""]
        return {**row, "solved": False, "reason": f"exit {run.returncode}: {tail[0][:100]}"}
    return {**row, **json.loads(lines[-1])}


def run_bfws(problem: Path, timeout_s: float) -> dict:
    from jaxpne.apps.eval.peers import run_lapkt

    peer = run_lapkt(problem.parent / "domain.pddl", problem, "bfws", timeout_s=timeout_s)
    return dict(bfws_solved=peer.solved, bfws_L=peer.length, bfws_wall_s=round(peer.wall_s, 2),
                bfws_note=peer.note)


def run_fd(problem: Path, timeout_s: float) -> dict:
    from jaxpne.apps.eval.peers import run_fast_downward

    peer = run_fast_downward(problem.parent / "domain.pddl", problem, timeout_s=timeout_s)
    return dict(fd_solved=peer.solved, fd_L=peer.length, fd_wall_s=round(peer.wall_s, 2), fd_note=peer.note)


def _median(values):
    values = sorted(values)
    if not values:
        return None
    mid = len(values) // 2
    return values[mid] if len(values) % 2 else (values[mid - 1] + values[mid]) / 2


def summary(paths: list[str]) -> str:
    out = []
    for path in paths:
        rows = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
        if not rows:
            continue
        label = rows[0].get("label", path)
        out.append(f"#### {label} ({path})\n")
        out.append("| set | problem | solved | D | expansions | L search | L | wall s | BFWS | BFWS L | BFWS s |")
        out.append("|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            solved = "yes" if r["solved"] else f"no: {r['reason']}"
            bfws = "-" if "bfws_solved" not in r else ("yes" if r["bfws_solved"] else "no")
            out.append(f"| {r['set']} | {r['problem']} | {solved} | {r.get('D', '-')} | {r.get('expansions', '-')} "
                       f"| {r.get('L_search', '-') if r['solved'] else '-'} | {r.get('L', '-') if r['solved'] else '-'} "
                       f"| {r['wall_s']} | {bfws} | {r.get('bfws_L') or '-'} | {r.get('bfws_wall_s', '-')} |")
        out.append("")
        for set_name in SUMMARY_SETS:
            part = [r for r in rows if r["set"] == set_name]
            if not part:
                continue
            solved = sum(r["solved"] for r in part)
            line = f"- {set_name}: {label} {solved}/{len(part)}"
            if any("bfws_solved" in r for r in part):
                line += f", BFWS {sum(bool(r.get('bfws_solved')) for r in part)}/{len(part)}"
                line += (f"; median wall s (every row, timeouts included) {_median([r['wall_s'] for r in part]):.2f} "
                         f"against BFWS {_median([r['bfws_wall_s'] for r in part if 'bfws_wall_s' in r]):.2f}")
            if any("fd_solved" in r for r in part):
                line += (f", FD lama-first {sum(bool(r.get('fd_solved')) for r in part)}/{len(part)} "
                         f"(median wall s {_median([r['fd_wall_s'] for r in part if 'fd_wall_s' in r]):.2f})")
                with_fd = [r for r in part if r["solved"] and r.get("fd_solved") and r.get("L") and r.get("fd_L")]
                if with_fd:
                    line += f"; median L / FD L {_median([r['L'] / r['fd_L'] for r in with_fd]):.2f}"
            both = [r for r in part if r["solved"] and r.get("bfws_solved") and r.get("L")]
            if both:
                line += f"; median L / BFWS L {_median([r['L'] / r['bfws_L'] for r in both]):.2f}"
            steps = [r["expansions"] / r["L_search"] for r in part if r["solved"] and r.get("L_search")]
            if steps:
                line += f"; median expansions per search-plan step {_median(steps):.1f}"
            out.append(line)
        out.append("")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sets", default="wide,dev", help="comma list of: " + ", ".join(SETS))
    ap.add_argument("--readings", default=None, help="comma list of bearing readings to run too")
    ap.add_argument("--bearings", default="1-16", help="b of the readings: N or FIRST-LAST (default 1-16)")
    ap.add_argument("--dir", default=None, help="also every problem of FOLDER/*/domain.pddl (set 'dir'); "
                    "the CLI runs them with --no-ar")
    ap.add_argument("--only", default=None, help="comma list of substrings; run only problems whose path has one")
    ap.add_argument("--jaxpne", default="--mode robust", help="flags for `jaxpne plan` (default: --mode robust)")
    ap.add_argument("--variant", default=None, help="JSON overrides of SearchConfig.robust, NumPy engine")
    ap.add_argument("--max-nodes", type=int, default=1_000_000, help="node limit of a --variant run")
    ap.add_argument("--timeout", type=float, default=30.0, help="seconds per run, whole process")
    ap.add_argument("--no-bfws", action="store_true", help="do not run LAPKT's BFWS")
    ap.add_argument("--fd", action="store_true", help="also run Fast Downward lama-first")
    ap.add_argument("--label", default=None, help="name of this run in the summary")
    ap.add_argument("--out", default=None, help="JSON-lines file the rows are appended to")
    ap.add_argument("--summary", nargs="+", default=None, help="print the tables of these row files")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.summary:
        print(summary(args.summary))
        return 0
    if args.child:
        _variant_child(args.child, args.variant, args.max_nodes)
        return 0
    label = args.label or (f"variant {args.variant} @ {args.max_nodes}" if args.variant else f"jaxpne plan {args.jaxpne}")
    import tempfile

    scratch = Path(tempfile.mkdtemp(prefix="bench-robust-"))
    work = [(set_name, f"{p.parent.name}/{p.stem}", p) for set_name in filter(None, args.sets.split(","))
            for p in problems(set_name)]
    if args.dir:
        work += [("dir", f"{p.parent.name}/{p.stem}", p) for d in sorted(Path(args.dir).glob("*/domain.pddl"))
                 for p in sorted(d.parent.glob("*.pddl")) if p.name != "domain.pddl"]
    if args.readings:
        work += [("readings", name, p) for name, p in reading_problems(args.readings, args.bearings, scratch)]
    for set_name, name, problem in work:
        if args.only and not any(s in name for s in args.only.split(",")):
            continue
        if args.variant is not None:
            row = run_variant(problem, args.variant, args.max_nodes, args.timeout)
        else:
            flags = args.jaxpne.split() + (["--no-ar"] if set_name in ("readings", "dir") else [])
            row = run_cli(problem, flags, args.timeout)
        if not args.no_bfws:
            row.update(run_bfws(problem, args.timeout))
        if args.fd:
            row.update(run_fd(problem, args.timeout))
        row = {"label": label, "set": set_name, "problem": name, **row, "time": time.strftime("%H:%M:%S")}
        print(json.dumps(row), flush=True)
        if args.out:
            with open(args.out, "a") as fh:
                fh.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

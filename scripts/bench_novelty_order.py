#!/usr/bin/env python
"""The robust mode's selection orders side by side (``SearchConfig.novelty_order`` and ``tie_break``),
NumPy engine. A variant is ``ORDER/TIE_BREAK``, e.g. ``novelty/index`` (the preset before
2026-12-17) or ``count/newest``.

    python scripts/bench_novelty_order.py --out rows.jsonl                 # readings b = 1..16 and IPC
    python scripts/bench_novelty_order.py --sets hi1,reach --bearings 1,8,16 --out rows.jsonl
    python scripts/bench_novelty_order.py --summary rows.jsonl              # the tables of docs/search.md
    python scripts/bench_novelty_order.py --off-plan hi1:16 --variants novelty/index  # why nodes off the plan are expanded

Each problem runs once per variant, one after the other (paired: the same load), each in a
child process killed after ``--timeout`` seconds of wall time; a row records D, expansions, L,
the NumPy engine's search time and the plan's validity (``check_plan``). The bearing readings
(``jaxpne.problems.domains.readings``) run without action reduction; IPC = the problems of
``../shared/benchmarks``. The summary fits ``D = a N + c`` per reading and order (R^2), sets L beside
Fast Downward lama-first's (``data/compare_rows.csv``) and counts IPC problems solved within 10^6
nodes and ``--limit-s`` seconds of search.
"""

from __future__ import annotations

import argparse
import csv
import json
import multiprocessing as mp
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
READING_SETS = ("hi1", "reach", "one-camera", "return")
VARIANTS = ("novelty/index", "count/index", "novelty/newest", "count/newest")


def variant_config(variant: str):
    from jaxpne.search import SearchConfig

    order, tie_break = variant.split("/")
    return SearchConfig.robust(novelty_order=order, tie_break=tie_break)


def _task(item: dict):
    from jaxpne.pddl.grounding import load_task

    if item["set"] == "ipc":
        problem = Path(item["problem"])
        return load_task(problem.parent / "domain.pddl", problem)
    from jaxpne.problems.domains.readings import write_reading

    return load_task(*write_reading(item["set"], item["b"], tempfile.mkdtemp()))


def _run(item: dict, variant: str, queue) -> None:
    from jaxpne.search import check_plan, numpy_engine

    task = _task(item)
    result = numpy_engine.search(task, variant_config(variant))
    if result.solved:
        check_plan(task, result)
    queue.put(dict(solved=result.solved, reason=result.reason, N=task.num_subgoals, D=result.D,
                   expansions=result.num_expansions, L=result.L if result.solved else None,
                   search_s=round(result.search_time_s, 2)))


def run_one(item: dict, variant: str, timeout: float) -> dict:
    queue = mp.get_context("fork").Queue()
    child = mp.get_context("fork").Process(target=_run, args=(item, variant, queue))
    child.start()
    child.join(timeout)
    if child.is_alive():
        child.kill()
        child.join()
        return dict(item, variant=variant, solved=False, reason="timeout", timeout_s=timeout)
    if child.exitcode != 0:
        return dict(item, variant=variant, solved=False, reason=f"exit {child.exitcode}")
    return dict(item, variant=variant, **queue.get())


def items(sets: list[str], bearings: list[int], benchmarks: Path) -> list[dict]:
    out = [dict(set=s, b=b) for s in sets if s in READING_SETS for b in bearings]
    if "ipc" in sets:
        for problem in sorted(benchmarks.glob("*/*.pddl")):
            if problem.name != "domain.pddl":
                out.append(dict(set="ipc", problem=str(problem), name=f"{problem.parent.name}/{problem.stem}"))
    return out


def linear_r2(xs, ys) -> float | None:
    import numpy as np

    if len(xs) < 3:
        return None
    x, y = np.asarray(xs, float), np.asarray(ys, float)
    a, c = np.polyfit(x, y, 1)
    rest = ((y - (a * x + c)) ** 2).sum()
    total = ((y - y.mean()) ** 2).sum()
    return 1.0 - rest / total if total > 0 else None


def fd_lengths(path: Path) -> dict:
    with open(path, newline="") as f:
        return {(r["set"], r["problem"]): int(r["L"]) for r in csv.DictReader(f)
                if r["planner"] == "fd-lama-first" and r["status"] == "solved" and r["L"]}


def summary(rows: list[dict], limit_s: float, compare: Path) -> str:
    fd = fd_lengths(compare) if compare.exists() else {}
    variants = list(dict.fromkeys(r["variant"] for r in rows))
    lines = ["| set | b / problem | N | " + " | ".join(f"D {o} | exp | L" for o in variants) + " | L of FD |",
             "|---" * (3 + 3 * len(variants) + 1) + "|"]
    by = {}
    for r in rows:
        by.setdefault((r["set"], r.get("b") or r.get("name")), {})[r["variant"]] = r
    fmt = lambda r, k: (str(r.get(k)) if r.get("solved") else r.get("reason", "-")) if r else "-"  # noqa: E731
    for (s, what), per in by.items():
        key = (s, f"b{what:02d}" if s != "ipc" else what)
        n = next((r.get("N") for r in per.values() if r.get("N")), "")
        cells = [f"{fmt(per.get(o), 'D')} | {fmt(per.get(o), 'expansions')} | {fmt(per.get(o), 'L')}" for o in variants]
        lines.append(f"| {s} | {what} | {n} | " + " | ".join(cells) + f" | {fd.get(key, '-')} |")
    lines.append("")
    for s in READING_SETS:
        for o in variants:
            got = [r for r in rows if r["set"] == s and r["variant"] == o]
            solved = [r for r in got if r.get("solved")]
            if not got:
                continue
            r2 = linear_r2([r["N"] for r in solved], [r["D"] for r in solved])
            ratios = sorted(r["L"] / fd[(s, f"b{r['b']:02d}")] for r in solved if (s, f"b{r['b']:02d}") in fd)
            med = ratios[len(ratios) // 2] if ratios else None
            lines.append(f"- {s}, {o}: solved {len(solved)}/{len(got)}; R2 of D = a N + c: "
                         f"{'-' if r2 is None else f'{r2:.3f}'}; L / FD median "
                         f"{'-' if med is None else f'{med:.2f}'}, max {'-' if not ratios else f'{ratios[-1]:.2f}'}")
    for o in variants:
        got = [r for r in rows if r["set"] == "ipc" and r["variant"] == o]
        if got:
            ok = [r for r in got if r.get("solved") and r["search_s"] <= limit_s]
            sets = sorted({r["name"].split("/")[0] for r in got})
            per_set = ", ".join(f"{d} {sum(r['name'].startswith(d + '/') for r in ok)}" for d in sets)
            lines.append(f"- IPC, {o}: solved {len(ok)}/{len(got)} within 10^6 nodes and {limit_s:g} s ({per_set})")
    return "\n".join(lines)


def key_parts(key: int, tables, count_cap: int) -> tuple[int, int, int, int]:
    """``(novelty rank, #g, #r, new atoms)`` of a selection key (:func:`novelty.selection_key` undone)."""
    n = tables.num_subgoals
    rest = key // (n + 2)
    count, rest = rest % (count_cap + 1), rest // (count_cap + 1)
    relaxed, rest = rest % (tables.num_relaxed + 1), rest // (tables.num_relaxed + 1)
    return int(rest // (n + 1)), int(rest % (n + 1)), int(relaxed), int(count)


def off_plan(reading: str, b: int, variant: str) -> str:
    """Every expanded node that is not on the plan, set against the plan's node that was open at that
    moment (the next one after the last expanded plan node): which part of the key made it first."""
    import numpy as np

    from jaxpne.search import novelty, numpy_engine

    task = _task(dict(set=reading, b=b))
    config = variant_config(variant)
    result, tree = numpy_engine.search(task, config, return_tree=True)
    tables, cap = novelty.NoveltyTables(task, config), novelty.count_cap_of(config.novelty_order)
    expanded = np.flatnonzero(~tree.open)
    in_order = expanded[np.argsort(tree.first_child[expanded], kind="stable")]  # children follow their expansion
    place = {int(n): i for i, n in enumerate(result.plan_nodes)}
    names = ("novelty", "goal atoms", "#r", "new atoms")
    why, below, pending = {}, {}, result.plan_nodes[0]
    for node in in_order.tolist():
        if node in place:
            pending = result.plan_nodes[min(place[node] + 1, len(result.plan_nodes) - 1)]
            continue
        mine, theirs = key_parts(int(tree.key[node]), tables, cap), key_parts(int(tree.key[pending]), tables, cap)
        part = next((i for i in range(4) if mine[i] != theirs[i]), None)
        label = ("same key (then UCT and the tie-break)" if part is None else
                 f"{'more' if mine[part] > theirs[part] else 'less'} {names[part]}")
        why[label] = why.get(label, 0) + 1
        up = node  # steps below the plan: 1 = a child of a plan node (a sibling of the plan's next node)
        while up not in place:
            up = int(tree.parent[up])
        below[int(tree.depth[node] - tree.depth[up])] = below.get(int(tree.depth[node] - tree.depth[up]), 0) + 1
    return (f"{reading} b = {b}, {variant}: D {result.D}, expansions {result.num_expansions}, "
            f"L {result.L}; expanded off the plan {sum(why.values())}: "
            + ", ".join(f"{k} {v}" for k, v in sorted(why.items()))
            + "; steps below the plan path: " + ", ".join(f"{k}: {v}" for k, v in sorted(below.items())))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sets", default="hi1,reach,one-camera,return,ipc")
    parser.add_argument("--bearings", default=",".join(str(b) for b in range(1, 17)))
    parser.add_argument("--variants", default=",".join(VARIANTS), help="ORDER/TIE_BREAK, comma-separated")
    parser.add_argument("--timeout", type=float, default=120.0, help="wall seconds per run (child process)")
    parser.add_argument("--limit-s", type=float, default=30.0, help="IPC coverage: the most seconds of search")
    parser.add_argument("--benchmarks", default=str(ROOT.parent / "shared" / "benchmarks"))
    parser.add_argument("--compare", default=str(ROOT / "data" / "compare_rows.csv"))
    parser.add_argument("--out", help="append one JSON row per run to this file")
    parser.add_argument("--summary", help="print the tables of a rows file and stop")
    parser.add_argument("--off-plan", help="READING:B: explain the expansions off the plan of that search and stop")
    args = parser.parse_args(argv)
    if args.off_plan:
        reading, _, b = args.off_plan.partition(":")
        variants = args.variants.split(",")
        if reading not in READING_SETS or not b.isdigit() or int(b) < 1 or any(v not in VARIANTS for v in variants):
            print(f"error: --off-plan {args.off_plan!r} --variants {args.variants!r}: want READING:B with READING "
                  f"in {READING_SETS}, B >= 1, variants among {VARIANTS}", file=sys.stderr)
            return 2
        for variant in variants:
            print(off_plan(reading, int(b), variant))
        return 0
    if args.summary:
        path = Path(args.summary)
        if not path.is_file():
            print(f"error: --summary {path}: no such file", file=sys.stderr)
            return 2
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        print(summary(rows, args.limit_s, Path(args.compare)))
        return 0
    sets, variants = args.sets.split(","), args.variants.split(",")
    bad = [s for s in sets if s not in READING_SETS + ("ipc",)] + [v for v in variants if v not in VARIANTS]
    if bad:
        print(f"error: unknown set or variant {bad} (sets: {READING_SETS + ('ipc',)}, variants: {VARIANTS})",
              file=sys.stderr)
        return 2
    try:
        bearings = [int(b) for b in args.bearings.split(",")]
    except ValueError:
        bearings = []
    if not bearings or min(bearings) < 1 or not args.timeout > 0:
        print("error: --bearings must be integers >= 1 and --timeout positive", file=sys.stderr)
        return 2
    if "ipc" in sets and not Path(args.benchmarks).is_dir():
        print(f"error: --benchmarks {args.benchmarks}: no such folder", file=sys.stderr)
        return 2
    out = open(args.out, "a") if args.out else None
    for item in items(sets, bearings, Path(args.benchmarks)):
        for variant in variants:
            row = run_one(item, variant, args.timeout)
            print(json.dumps(row), flush=True)
            if out:
                out.write(json.dumps(row) + "\n")
                out.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())

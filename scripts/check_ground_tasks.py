"""Compare the ground tasks and grounding times of two checkouts on the problem sets.

    python scripts/check_ground_tasks.py --baseline-src /tmp/jaxpne-main [--rounds 3] [--sets ipc wide readings]

For every problem of ``../shared/benchmarks`` (30), ``../shared/benchmarks-wide`` (48), ``../shared/benchmarks-adl`` (31) and the
bearing readings (four further readings at b = 1, 3, 8, 16, the free-placement ones, free and turn,
at b = 1, 8, 16, 32, and the default one at b = 1, 8, 12)
each checkout parses and grounds the task in its own process, and prints, per problem, the SHA-256
of the whole ground task (atoms, action names, schemas, arguments, the four matrices, init, goal,
notes) or the message it refused it with, and the CPU seconds of parsing and of grounding (CPU, not
wall: on the shared machine the wall clock mostly measures the other jobs). The rounds
alternate between the checkouts, so the machine's load falls on both alike; the script fails (exit
1) if a problem's task or message differs between them, and prints the summed times per set.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
READING_SIZES = {"default": (1, 8, 12), "hi1": (1, 3, 8, 16), "reach": (1, 3, 8, 16),
                 "one-camera": (1, 3, 8, 16), "return": (1, 3, 8, 16),
                 "free": (1, 8, 16, 32), "turn": (1, 8, 16, 32)}


def problems(sets, folder: Path) -> list[tuple[str, str, str, str]]:
    """``(set, label, domain, problem)`` of the chosen sets; readings are written into ``folder``."""
    out = []
    for name, sub in (("ipc", "benchmarks"), ("wide", "benchmarks-wide"), ("adl", "benchmarks-adl")):
        if name not in sets:
            continue
        for d in sorted((SHARED / sub).iterdir()):
            if (d / "domain.pddl").is_file():
                for p in sorted(d.glob("*.pddl")):
                    if p.name != "domain.pddl":
                        out.append((name, f"{d.name}/{p.name}", str(d / "domain.pddl"), str(p)))
    if "readings" in sets:
        sys.path.insert(0, str(ROOT))
        from jaxpne.problems.domains.readings import write_reading

        for reading, sizes in READING_SIZES.items():
            for b in sizes:
                dom, prob = write_reading(reading, b, folder / f"{reading}-{b}")
                out.append(("readings", f"{reading}/b{b}", str(dom), str(prob)))
    return out


def task_digest(task) -> str:
    h = hashlib.sha256()
    for part in (task.name, task.atoms, task.action_names, task.action_schemas, task.action_args, task.notes):
        h.update(json.dumps(part).encode() + b"\0")
    for name in ("pre_pos", "pre_neg", "add", "delete", "init", "goal", "cond_action", "cond_pos", "cond_neg",
                 "cond_add", "cond_del", "axiom_head", "axiom_pos", "axiom_neg", "axiom_layer", "derived",
                 "action_costs"):
        arr = getattr(task, name)
        if arr is None:
            h.update(name.encode() + b"none")
            continue
        arr = np.asarray(arr)
        h.update(name.encode() + str(arr.dtype).encode() + str(arr.shape).encode() + arr.tobytes())
    return h.hexdigest()


def worker(listing: str) -> None:
    """In the checkout on ``PYTHONPATH``: one JSON line per problem of ``listing``."""
    from jaxpne.core.errors import PlanningInputError, UnsolvableError
    from jaxpne.pddl.grounding import ground
    from jaxpne.pddl.frontend import load_lifted

    for row in json.loads(Path(listing).read_text()):
        label, dom, prob = row[1], row[2], row[3]
        t0 = time.process_time()
        try:
            lifted = load_lifted(dom, prob)
            t1 = time.process_time()
            task = ground(lifted)
            t2 = time.process_time()
            result = {"digest": task_digest(task), "atoms": task.num_atoms, "actions": task.num_actions}
        except (PlanningInputError, UnsolvableError) as e:
            t1 = t2 = time.process_time()
            result = {"refused": str(e)}
        print(json.dumps({"label": label, "parse_s": t1 - t0, "ground_s": t2 - t1, **result}), flush=True)


def run_checkout(src: str, listing: str) -> dict[str, dict]:
    env = dict(os.environ, PYTHONPATH=src, JAXPNE_TASK_CACHE="0", PYTHONHASHSEED="0")
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", listing], env=env,
                         capture_output=True, text=True, check=True)
    return {r["label"]: r for r in map(json.loads, out.stdout.splitlines())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--baseline-src", required=False, help="checkout to compare against (its repository root)")
    ap.add_argument("--src", default=str(ROOT), help="checkout under test (default: this one)")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--sets", nargs="+", default=["ipc", "wide", "adl", "readings"], choices=["ipc", "wide", "adl", "readings"])
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker)
        return 0
    with tempfile.TemporaryDirectory(prefix="jaxpne-ground-check-") as tmp:
        rows = problems(args.sets, Path(tmp))
        listing = Path(tmp) / "problems.json"
        listing.write_text(json.dumps(rows))
        checkouts = {"this": args.src} | ({"baseline": args.baseline_src} if args.baseline_src else {})
        runs: dict[str, list[dict]] = {k: [] for k in checkouts}
        for r in range(args.rounds):
            for name, src in (checkouts.items() if r % 2 == 0 else reversed(checkouts.items())):
                runs[name].append(run_checkout(src, str(listing)))
    differ = []
    for set_name, label, _, _ in rows:
        first = {k: {x: v[0][label].get(x) for x in ("digest", "refused")} for k, v in runs.items()}
        if len({json.dumps(v, sort_keys=True) for v in first.values()}) > 1:
            differ.append(label)
            print(f"DIFFERS {label}: {first}")
    for set_name in args.sets:
        labels = [label for s, label, _, _ in rows if s == set_name]
        grounded = [lb for lb in labels if "digest" in runs["this"][0][lb]]
        line = [f"{set_name}: {len(labels)} problems, {len(grounded)} ground"]
        for name, per_round in runs.items():
            for phase in ("parse_s", "ground_s"):
                sums = [sum(rr[lb][phase] for lb in labels) for rr in per_round]
                line.append(f"{name} {phase[:-2]} " + "/".join(f"{s:.2f}" for s in sums) + " s")
        print("; ".join(line))
    if len(runs) > 1:
        print(f"{len(rows) - len(differ)} of {len(rows)} identical" + (f"; differ: {', '.join(differ)}" if differ else ""))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python
"""Record the coverage gate's values: plan every item of the fixed sample and write what happened.

    python scripts/record_coverage.py                 # the command line's default mode
    python scripts/record_coverage.py --mode robust   # another mode (the file says which)

The sample is ``tests/data/coverage_sample.toml``; the values go to ``tests/data/coverage_recorded.json``
(written atomically), which ``pytest -m coverage`` (tests/test_coverage_gate.py) holds the algorithm
to: every item solved, with D at most 1.5 times the recorded D. The values are a measurement of the
shipped algorithm: record them again whenever the search changes on purpose, and commit them with
that change. ../shared is found as the IPC tests find it (beside the checkout, or the parent of
$JAXPNE_IPC_BENCHMARKS).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # this checkout's jaxpne, not an installed one

from jaxpne.core.errors import PlanningInputError  # noqa: E402
from jaxpne.search.presets import DEFAULT_MODE, MODES  # noqa: E402
from jaxpne.apps.sweep.coverage import load_sample, plan_item  # noqa: E402

SAMPLE = ROOT / "tests" / "data" / "coverage_sample.toml"
RECORDED = ROOT / "tests" / "data" / "coverage_recorded.json"


def shared_folder() -> Path:
    if os.environ.get("JAXPNE_IPC_BENCHMARKS"):
        return Path(os.environ["JAXPNE_IPC_BENCHMARKS"]).resolve().parent
    beside, inside = ROOT.parent / "shared", ROOT / "shared"
    return inside if not beside.is_dir() and inside.is_dir() else beside


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=MODES, default=DEFAULT_MODE, help=f"jaxpne mode (default: {DEFAULT_MODE})")
    parser.add_argument("--out", default=str(RECORDED), help="recorded file (default tests/data/coverage_recorded.json)")
    args = parser.parse_args(argv)
    try:
        sample = load_sample(SAMPLE)
    except PlanningInputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    shared = shared_folder()
    missing = [f for f in sample.folders if not (shared / f).is_dir()]
    if missing:
        print(f"error: {', '.join(missing)} not found under {shared}", file=sys.stderr)
        return 2
    results = {}
    with tempfile.TemporaryDirectory(prefix="jaxpne-coverage-") as tmp:
        for n, item in enumerate(sample.items, 1):
            start = time.perf_counter()
            work = Path(tmp) / item.key.replace("/", "_")
            results[item.key] = plan_item(item, shared, work, sample.max_nodes,
                                          None if args.mode == DEFAULT_MODE else args.mode)
            r = results[item.key]
            print(f"[{n}/{len(sample.items)}] {item.key}: {'solved' if r['solved'] else r['reason']} D={r['D']} "
                  f"L={r['L']} ({time.perf_counter() - start:.1f} s)", flush=True)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    data = {"mode": args.mode, "max_nodes": sample.max_nodes, "commit": commit or None,
            "recorded_at": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "results": results}
    out = Path(args.out)
    tmp_out = out.with_name(out.name + ".tmp")
    tmp_out.write_text(json.dumps(data, indent=1, sort_keys=False) + "\n")
    os.replace(tmp_out, out)  # atomically: a reader never sees half a file
    solved = sum(r["solved"] for r in results.values())
    print(f"wrote {out}: {solved}/{len(results)} solved with --mode {args.mode}, {sample.max_nodes} nodes")
    return 0


if __name__ == "__main__":
    sys.exit(main())

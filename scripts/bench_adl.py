"""jaxpne beside Fast Downward (lama-first) and LAPKT's BFWS on ../shared/benchmarks-adl (docs/results.md).

Each planner runs as a whole process under the same wall-clock limit (``peers.run_process``: killed
with its process group at the limit). Every plan, whoever found it, is replayed by jaxpne's
validator on jaxpne's ground task and its cost is the sum of the task's action costs (its length
without action costs). The ground task's size is set beside Fast Downward's translator output
(operators, axiom rules). One CSV row per (problem, planner), appended as it finishes.

    python scripts/bench_adl.py --timeout 60 --out adl.csv [--planners jaxpne,fd,bfws] [--only DOMAIN]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
from pathlib import Path

from jaxpne.pddl.grounding import load_task
from jaxpne.apps.eval.peers import fast_downward_script, run_fast_downward, run_lapkt, run_process
from jaxpne.core.validate import validate_plan

ROOT = Path(__file__).resolve().parent.parent
FIELDS = ["domain", "problem", "planner", "solved", "valid", "length", "cost", "wall_s", "note",
          "ground_actions", "conditional_effects", "axiom_rules", "fd_operators", "fd_axiom_rules"]


def problems(folder: Path, only: str | None):
    for domain in sorted(folder.glob("*/domain.pddl")):
        if only and domain.parent.name != only:
            continue
        for p in sorted(domain.parent.glob("*.pddl")):
            if p.name != "domain.pddl":
                yield domain, p


def run_jaxpne(domain: Path, problem: Path, timeout_s: float):
    with tempfile.TemporaryDirectory(prefix="jaxpne-adl-") as tmp:
        plan_file = Path(tmp) / "plan.ipc"
        env = dict(os.environ, JAXPNE_TASK_CACHE="0", PYTHONPATH=str(ROOT))
        cmd = [sys.executable, "-m", "jaxpne.cli", "plan", str(domain), str(problem), "--mode", "robust",
               "--max-nodes", "5000000", "--plan-out", str(plan_file)]
        run = run_process(cmd, tmp, timeout_s, env=env)
        if run.timed_out:
            return False, [], run.wall_s, f"timeout after {timeout_s:g} s"
        if run.returncode != 0 or not plan_file.is_file():
            tail = (run.stdout + run.stderr).strip().splitlines()[-1:] or [""]
            return False, [], run.wall_s, f"no plan (exit {run.returncode}): {tail[0][:120]}"
        steps = [line.strip() for line in plan_file.read_text().splitlines() if line.strip().startswith("(")]
        return True, steps, run.wall_s, ""


def fd_translate_sizes(domain: Path, problem: Path, timeout_s: float) -> tuple[int | None, int | None]:
    script = fast_downward_script()
    if script is None:
        return None, None
    with tempfile.TemporaryDirectory(prefix="jaxpne-fdt-") as tmp:
        run_process([sys.executable, str(script), "--translate", str(domain), str(problem)], tmp, timeout_s)
        sas = Path(tmp) / "output.sas"
        if not sas.is_file():
            return None, None
        text = sas.read_text()
        return text.count("begin_operator"), text.count("begin_rule")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--benchmarks", default=str(ROOT.parent / "shared" / "benchmarks-adl"))
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--planners", default="jaxpne,fd,bfws")
    ap.add_argument("--only", default=None, help="one domain folder")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    new = not out.exists()
    with open(out, "a", newline="") as f:
        writer = csv.DictWriter(f, FIELDS)
        if new:
            writer.writeheader()
        for domain, problem in problems(Path(args.benchmarks), args.only):
            task = load_task(domain, problem)
            fd_ops, fd_rules = fd_translate_sizes(domain, problem, args.timeout)
            sizes = dict(ground_actions=task.num_actions, conditional_effects=len(task.cond_action),
                         axiom_rules=len(task.axiom_head), fd_operators=fd_ops, fd_axiom_rules=fd_rules)
            for planner in args.planners.split(","):
                if planner == "jaxpne":
                    solved, steps, wall, note = run_jaxpne(domain, problem, args.timeout)
                else:
                    r = (run_fast_downward(domain, problem, "lama-first", args.timeout) if planner == "fd"
                         else run_lapkt(domain, problem, "bfws", args.timeout))
                    solved, steps, wall, note = r.solved, r.plan, r.wall_s, r.note
                valid = length = cost = None
                if solved:
                    try:
                        plan = [task.action_index(s) for s in steps]
                        check = validate_plan(task, plan)
                        valid, length, cost = check.ok, len(plan), check.cost if check.ok else None
                        note = note or ("" if check.ok else check.message[:120])
                    except KeyError as e:
                        valid, note = False, f"unknown action {e}"[:120]
                row = dict(domain=domain.parent.name, problem=problem.stem, planner=planner, solved=solved,
                           valid=valid, length=length, cost=cost, wall_s=f"{wall:.2f}", note=note, **sizes)
                writer.writerow(row)
                f.flush()
                print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

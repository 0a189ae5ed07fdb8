"""Batched IK of an arm from its URDF against the UR3e, and the no-false-negative check on FK targets.

    PYTHONPATH=. python scripts/bench_robot_ik.py [--n 2000] [--seed 0] [--urdf example-robot-data:...]

Targets of the arm are FK images of configurations drawn uniformly inside its URDF limits, so every
one is reachable by construction: a target the solver calls infeasible is a false negative. The
UR3e's targets are drawn the same way (its limits), solved in the same process, one torch thread,
after one warm-up call each; times are wall seconds per target (noisy on a shared machine: compare
only the two numbers of one run). Needs the optional extra ``robots`` for example-robot-data URDFs.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kinematics.ik.batched_ik import BatchedIK, SolverSettings  # noqa: E402
from kinematics.model import ur3e  # noqa: E402
from kinematics.model.urdf_loader import load_urdf, urdf_path  # noqa: E402


def measure(model, n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    q = rng.uniform(model.lower, model.upper, size=(n, model.dof))
    targets = model.forward_kinematics(q)
    solver = BatchedIK(SolverSettings(), model)
    solver.solve(targets[:8])  # warm-up (first-call allocations)
    start = time.perf_counter()
    result = solver.solve(targets)
    seconds = time.perf_counter() - start
    return {"robot": model.name, "dof": model.dof, "targets": n, "found": int(result.feasible.sum()),
            "false_negatives": int((~result.feasible).sum()), "ms_per_target": round(1e3 * seconds / n, 3)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--urdf", default="example-robot-data:panda_description/urdf/panda.urdf")
    ap.add_argument("--base-link", default="panda_link0")
    ap.add_argument("--tool-link", default="panda_hand_tcp")
    args = ap.parse_args(argv)
    arm = load_urdf(urdf_path(args.urdf), args.base_link, args.tool_link)
    rows = [measure(ur3e.model(), args.n, args.seed), measure(arm, args.n, args.seed)]
    for row in rows:
        print(json.dumps(row))
    print(f"ratio {rows[1]['ms_per_target'] / rows[0]['ms_per_target']:.2f}x the UR3e per target")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

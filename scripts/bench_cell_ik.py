"""T_A per candidate target of a one-table cell: an arm from its URDF against the UR3e in the same layout.

    PYTHONPATH=. python scripts/bench_cell_ik.py [--urdf example-robot-data:...] [--base-link L] [--tool-link L]

Both cells are the one-table scene of ``tests/data/one-table-scene.toml.in`` (``tests/test_robots_urdf.py``'s) (19 spots, top and side grasps,
the side with six spins); all global actions go through ``solve_feasibility`` (no cache) after one
warm-up solve of the same set; printed: T_A, candidates through IK, ms per candidate. Needs the
optional extra ``robots``. Wall times on a shared machine: compare only the numbers of one run.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kinematics.cell.scene import load_scene  # noqa: E402
from kinematics.ik.reachability import reachability_map  # noqa: E402


ONE_TABLE = (Path(__file__).resolve().parents[1] / "tests" / "data" / "one-table-scene.toml.in").read_text()


def measure(spec: str, base: str, tool: str, label: str) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "cell.toml"
        path.write_text(ONE_TABLE.format(arm=label, path="", base=base, tool=tool)
                        .replace('"example-robot-data:"', f'"{spec}"'))
        scene = load_scene(path)
        reachability_map(scene, "r1", use_cache=False)  # warm-up
        table = reachability_map(scene, "r1", use_cache=False).table
    per = 1e3 * table.time_s / table.num_solved
    print(f"{label}: T_A {table.time_s:.3f} s, {table.num_solved} candidates through IK "
          f"({table.num_candidates} in all), {per:.2f} ms per candidate, {table.num_infeasible} of "
          f"{len(table.names)} global actions infeasible")
    return per


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--urdf", default="example-robot-data:panda_description/urdf/panda.urdf")
    ap.add_argument("--base-link", default="panda_link0")
    ap.add_argument("--tool-link", default="panda_hand_tcp")
    args = ap.parse_args(argv)
    ur = measure("builtin:ur3e", "base_link", "tool0", "ur3e")
    arm = measure(args.urdf, args.base_link, args.tool_link, Path(args.urdf).stem)
    print(f"ratio {arm / ur:.2f}x the UR3e per candidate")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

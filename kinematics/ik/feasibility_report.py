"""Text report of a feasibility table: what ``jaxpne ik`` prints."""

from __future__ import annotations

import numpy as np

from kinematics.cell.global_actions import global_actions
from kinematics.ik.batched_ik import FeasibilityTable, SolverSettings, solve_feasibility
from kinematics.cell.scene import load_scene


def format_feasibility_table(table: FeasibilityTable, show_q: bool = False) -> str:
    """One line per global action: verdict, errors, chosen candidate spin and feasible candidates of all,
    optionally the joint solution; then a summary."""
    width = max([len("global action")] + [len(n) for n in table.names])
    head = f"{'global action':<{width}}  feasible  pos_err[mm]  rot_err[mrad]  yaw[deg]  candidates ok"
    lines = [head + ("  q[rad]" if show_q else ""), "-" * len(head)]
    yaw = table.yaw_deg
    counts = (~np.isnan(table.candidate_yaw_deg)).sum(axis=1)
    ok = table.candidate_feasible.sum(axis=1)
    for i, name in enumerate(table.names):
        line = (
            f"{name:<{width}}  {'yes' if table.feasible[i] else 'NO':<8}  "
            f"{1e3 * table.pos_err[i]:11.3f}  {1e3 * table.rot_err[i]:13.3f}  {yaw[i]:8.0f}  "
            f"{f'{ok[i]}/{counts[i]}':>13}"
        )
        if show_q:
            line += "  " + " ".join(f"{v:+.3f}" for v in table.q[i])
        lines.append(line)
    source = "cache" if table.from_cache else "batched IK solve"
    lines.append("-" * len(head))
    lines.append(
        f"{len(table.names)} global actions, {table.num_infeasible} infeasible; "
        f"T_A = {table.time_s:.3f} s ({source}) for {table.num_candidates} candidate targets "
        f"({table.num_solved} through IK, the rest beyond reach)"
    )
    per_robot = {}
    for robot, ok in zip(table.robots, table.feasible):
        per_robot.setdefault(robot, [0, 0])
        per_robot[robot][0] += 1
        per_robot[robot][1] += int(not ok)
    lines.append("  " + ", ".join(f"{r}: {n} ({bad} infeasible)" for r, (n, bad) in per_robot.items()))
    return "\n".join(lines)


def print_feasibility(num_bearings: int, scene_file=None, use_cache: bool = True, show_q: bool = False,
                      num_retries: int | None = None) -> int:
    """Solve (or load) the feasibility of all global actions of a scene and print the table. Returns 0.

    ``jaxpne ik`` and ``python -m kinematics.__main__`` both end here.
    """
    scene = load_scene(scene_file)
    settings = SolverSettings(num_retries=num_retries) if num_retries else SolverSettings()
    table = solve_feasibility(scene, global_actions(scene, num_bearings), settings=settings, use_cache=use_cache)
    print(f"scene {scene.name} ({scene.source}), b = {num_bearings}")
    print(format_feasibility_table(table, show_q=show_q))
    return 0

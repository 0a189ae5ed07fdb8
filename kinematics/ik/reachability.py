"""Reachability map of one robot over the spots of a scene's tables: which spot it reaches with which grasp.

For every table spot ``k = 1 .. num_spots`` and every grasp of the robot's gripper, the global action
``robot@spot/grasp`` with the scene's candidate spins (``[grasp_search]``) goes through the same one
batched solve as the cell's global actions (:func:`kinematics.ik.batched_ik.solve_feasibility`), so
the map holds for any arm the scene names (``[robots.<r>] urdf = ...``), 6 or 7 joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinematics.cell.global_actions import make_global_action
from kinematics.cell.scene import Scene, max_bearings
from kinematics.ik.batched_ik import FeasibilityTable, SolverSettings, solve_feasibility


@dataclass(frozen=True, eq=False)
class ReachabilityMap:
    """``reach[(table, grasp)]``: ``bool[num_spots]`` spot ``k`` (index ``k - 1``) reached with that grasp."""

    robot: str
    num_spots: int
    reach: dict[tuple[str, str], np.ndarray]
    table: FeasibilityTable

    def format(self) -> str:
        """One line per table and grasp: ``#`` reached, ``.`` not, spot 1 first."""
        lines = [f"{self.robot} ({self.num_spots} spots per table; # reached, . not)"]
        for (table, grasp), row in self.reach.items():
            marks = "".join("#" if ok else "." for ok in row)
            lines.append(f"  {table:<8} {grasp:<6} {marks}  {int(row.sum())}/{len(row)}")
        return "\n".join(lines)


def reachability_map(scene: Scene, robot: str, num_spots: int | None = None,
                     settings: SolverSettings | None = None, use_cache: bool = True) -> ReachabilityMap:
    """The map of ``robot`` over ``num_spots`` spots of every table (default: as many as the tables hold)."""
    if robot not in scene.robots:
        raise ValueError(f"scene {scene.name}: no robot {robot!r} (robots: {', '.join(scene.robots)})")
    num_spots = num_spots or max_bearings(scene)
    if num_spots < 1:
        raise ValueError(f"scene {scene.name}: no spot fits on the tables (num_spots = {num_spots})")
    r = scene.robots[robot]
    places = scene.places(num_spots)
    keys, actions = [], []
    for table in scene.tables.values():
        for grasp in r.gripper.grasps:
            keys.append((table.name, grasp))
            for k in range(1, num_spots + 1):
                place = places[table.spot_name(k)]
                actions.append(make_global_action(r, place, grasp, scene.grasp_search.yaws(grasp)))
    table = solve_feasibility(scene, actions, settings, use_cache)
    rows = table.feasible.reshape(len(keys), num_spots)
    return ReachabilityMap(robot, num_spots, {key: rows[i].copy() for i, key in enumerate(keys)}, table)

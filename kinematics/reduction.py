"""Action reduction for a ground task: ground action -> global actions, and their IK verdicts.

Builds the :class:`jaxpne.reduction.ActionReduction` the search consumes. The global actions are
those of the scene for ``num_bearings`` spots per table (:func:`kinematics.global_actions.global_actions`),
all solved in one batched IK call. A ground action that needs a grasp its robot's gripper lacks
(possible only if a grounder keeps actions whose static preconditions fail) gets an extra global
action of that name, marked infeasible without IK.
"""

from __future__ import annotations

import re

import numpy as np

from jaxpne.reduction import ActionReduction
from kinematics.global_actions import global_actions, global_name, needed_globals
from kinematics.ik import FeasibilityTable, SolverSettings, solve_feasibility
from kinematics.scene import Scene, load_scene


def infer_num_bearings(task, scene: Scene) -> int:
    """Spots per table: the largest spot index among the task's action arguments (at least 1)."""
    pattern = re.compile(r"^(" + "|".join(re.escape(t) for t in scene.tables) + r")-s(\d+)$")
    indices = [int(m.group(2)) for args in task.action_args for a in args if (m := pattern.match(a.lower()))]
    return max(indices, default=1)


def action_global_map(task, scene: Scene, num_bearings: int, known: list[str]) -> tuple[np.ndarray, list[str]]:
    """``int32[A, K]`` global indices per ground action (``-1`` padded) into ``known`` + extras.

    Returns the matrix and the names appended to ``known`` (globals not in the scene's list, i.e.
    grasps the gripper lacks). ``known`` itself is not modified.
    """
    index = {name: i for i, name in enumerate(known)}
    extra: list[str] = []
    rows = []
    for schema, args in zip(task.action_schemas, task.action_args):
        row = []
        for robot, place, grasp in needed_globals(scene, schema, args, num_bearings):
            name = global_name(robot, place, grasp)
            if name not in index:
                if grasp in scene.robots[robot].gripper.grasps:
                    raise AssertionError(f"global action {name} missing from the scene's list")  # a bug here, not user input
                index[name] = len(known) + len(extra)
                extra.append(name)
            if index[name] not in row:
                row.append(index[name])
        rows.append(row)
    width = max([1] + [len(r) for r in rows])
    out = np.full((len(rows), width), -1, dtype=np.int32)
    for i, r in enumerate(rows):
        out[i, : len(r)] = r
    return out, extra


def action_reduction(
    task,
    scene: Scene | None = None,
    num_bearings: int | None = None,
    use_cache: bool = True,
    settings: SolverSettings | None = None,
) -> tuple[ActionReduction, FeasibilityTable]:
    """Action reduction of ``task`` (a :class:`jaxpne.task.Task`) in ``scene`` (default: the bearing cell).

    ``num_bearings`` (spots per table) defaults to the largest spot index the task mentions.
    ``solve_time_s`` of the result is the batched IK time (the cache load time when cached).
    """
    scene = scene or load_scene()
    b = num_bearings or infer_num_bearings(task, scene)
    actions = global_actions(scene, b)
    table = solve_feasibility(scene, actions, settings=settings, use_cache=use_cache)
    known = list(table.names)
    matrix, extra = action_global_map(task, scene, b, known)
    feasible = np.concatenate([table.feasible.astype(bool), np.zeros(len(extra), dtype=bool)])
    reduction = ActionReduction(tuple(known + extra), matrix, feasible, float(table.time_s))
    return reduction, table

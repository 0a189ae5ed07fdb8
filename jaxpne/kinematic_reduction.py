"""Action reduction from inverse kinematics: where the planner meets ``kinematics/``.

This module and :mod:`jaxpne.planner` are the planner layer, the only part of ``jaxpne`` below the
applications that imports ``kinematics`` (``docs/architecture.md``, checked by
``tests/test_architecture.py``). ``kinematics`` returns plain arrays (the ground action -> global
action matrix of :mod:`kinematics.action_map` and the IK :class:`kinematics.ik.FeasibilityTable`);
this module turns them into the search's :class:`jaxpne.reduction.ActionReduction`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from jaxpne.bearing import spots_per_table
from jaxpne.errors import PlanningInputError
from jaxpne.reduction import ActionReduction
from jaxpne.task import Task
from kinematics.action_map import action_global_map
from kinematics.global_actions import global_actions
from kinematics.ik import FeasibilityTable, SolverSettings, solve_feasibility
from kinematics.scene import Scene, load_scene


def infer_num_bearings(task: Task, scene: Scene) -> int:
    """Spots per table: the largest spot index among the task's action arguments (at least 1)."""
    return spots_per_table((a for args in task.action_args for a in args), scene.tables)


def action_reduction(
    task: Task,
    scene: Scene | None = None,
    num_bearings: int | None = None,
    use_cache: bool = True,
    settings: SolverSettings | None = None,
) -> tuple[ActionReduction, FeasibilityTable]:
    """Action reduction of ``task`` in ``scene`` (default: the bearing cell), and the IK table behind it.

    ``num_bearings`` (spots per table) defaults to the largest spot index the task mentions. All the
    scene's global actions are solved in one batched IK call; a global action the scene's grippers
    cannot do (a grasp the gripper lacks) is infeasible without IK. ``solve_time_s`` of the result is
    the batched IK time (the cache load time when cached). Raises ``ValueError`` naming a ground
    action the scene cannot map.
    """
    scene = scene or load_scene()
    b = num_bearings or infer_num_bearings(task, scene)
    table = solve_feasibility(scene, global_actions(scene, b), settings=settings, use_cache=use_cache)
    known = list(table.names)
    matrix, extra = action_global_map(task, scene, b, known)
    feasible = np.concatenate([table.feasible.astype(bool), np.zeros(len(extra), dtype=bool)])
    return ActionReduction(tuple(known + extra), matrix, feasible, float(table.time_s)), table


def _scene(scene: Scene | str | None) -> Scene:
    """A :class:`Scene` as it is (e.g. one with detected bearing poses), else the scene file (``None``: the shipped cell)."""
    return scene if isinstance(scene, Scene) else load_scene(scene)


def bearing_reduction(task: Task, num_bearings: int | None = None, scene: Scene | str | None = None,
                      use_cache: bool = True, ar_level: str = "grasp") -> tuple[ActionReduction, FeasibilityTable]:
    """AR from the batched IK table of ``scene`` (a :class:`Scene` or a scene file; default: the shipped cell).

    ``num_bearings`` (spots per table) defaults to the largest spot the task names. A ground action
    the scene cannot map (unknown robot, place, or a schema without an ``[actions.*]`` entry) is a
    :class:`PlanningInputError` naming it: nothing is dropped silently. ``ar_level`` ``approach`` or
    ``collision`` also asks for approach/retreat IK and a collision-free grasp
    (:func:`kinematics.ar_levels.refine_feasibility`; ``solve_time_s`` then includes that check).
    """
    loaded = _scene(scene)
    try:
        reduction, table = action_reduction(task, scene=loaded, num_bearings=num_bearings, use_cache=use_cache)
    except ValueError as e:
        raise PlanningInputError(f"action reduction in scene {loaded.name}: {e}", task.problem_file) from None
    if ar_level == "grasp":
        return reduction, table
    from kinematics.ar_levels import refine_feasibility

    start = time.perf_counter()
    gas = global_actions(loaded, num_bearings or infer_num_bearings(task, loaded))
    refined = refine_feasibility(loaded, gas, table, ar_level)
    feasible = reduction.global_feasible.copy()
    feasible[:len(refined)] &= refined  # the table's global actions come first, then the gripper-less ones
    return replace(reduction, global_feasible=feasible,
                   solve_time_s=reduction.solve_time_s + time.perf_counter() - start), table


def scene_covers(task: Task, scene: Scene | str | None = None) -> bool:
    """Whether the scene describes every action schema of ``task`` (then AR applies to it)."""
    specs = _scene(scene).action_specs
    return all(schema in specs for schema in task.schema_names)


def kinematic_verdict(task: Task, plan: list[int], reduction: ActionReduction) -> str:
    """Say whether a plan found without AR is kinematically feasible, naming the first bad step."""
    feasible = reduction.feasible_actions
    for step, a in enumerate(plan, start=1):
        if not feasible[a]:
            bad = [reduction.global_names[g] for g in reduction.action_globals[a] if g >= 0
                   and not reduction.global_feasible[g]]
            return (f"kinematically INFEASIBLE: step {step} {task.action_names[a]} needs "
                    f"unreachable global action(s) {', '.join(bad)}")
    return "kinematically feasible: every global action of the plan passed IK"

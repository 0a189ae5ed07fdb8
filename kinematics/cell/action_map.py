"""Ground actions -> the global actions they need, as plain arrays (no planner types).

The global actions are those of the scene for ``num_bearings`` spots per table
(:func:`kinematics.cell.global_actions.global_actions`). A ground action that needs a grasp its robot's
gripper lacks (possible only if a grounder keeps actions whose static preconditions fail) gets an
extra global action of that name, which the caller marks infeasible without IK.

This module knows nothing of the planner: it reads a ground task through the two sequences of
:class:`GroundActions` and returns an ``int32`` matrix. The planner layer
(:mod:`jaxpne.planning.kinematic_reduction`) turns it and the IK verdicts into the search's
:class:`jaxpne.core.reduction.ActionReduction`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from kinematics.cell.global_actions import global_name, needed_globals
from kinematics.cell.scene import Scene


class GroundActions(Protocol):
    """What the map reads of a ground task (a :class:`jaxpne.core.task.Task` has both)."""

    @property
    def action_schemas(self) -> Sequence[str]: ...  # [A] schema name per ground action

    @property
    def action_args(self) -> Sequence[Sequence[str]]: ...  # [A] object names per ground action


def action_global_map(task: GroundActions, scene: Scene, num_bearings: int,
                      known: Sequence[str]) -> tuple[np.ndarray, list[str]]:
    """``int32[A, K]`` global indices per ground action (``-1`` padded) into ``known`` + extras.

    Returns the matrix and the names appended to ``known`` (globals not in the scene's list, i.e.
    grasps the gripper lacks). ``known`` itself is not modified. Raises ``ValueError`` naming the
    ground action the scene cannot map (:func:`kinematics.cell.global_actions.needed_globals`).
    """
    index = {name: i for i, name in enumerate(known)}
    extra: list[str] = []
    rows = []
    places = scene.places(num_bearings)
    for schema, args in zip(task.action_schemas, task.action_args):
        row = []
        for robot, place, grasp in needed_globals(scene, schema, args, num_bearings, places):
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

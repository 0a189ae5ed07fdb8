"""Kinematics for jaxpne: UR3e model, the bearing cell, batched IK feasibility, action reduction.

Public API (imported lazily so ``import kinematics`` stays cheap and torch-free):

* :func:`kinematics.scene.load_scene` -> :class:`kinematics.scene.Scene`
* :func:`kinematics.global_actions.global_actions` (scene, num_bearings) -> list of global actions
* :func:`kinematics.ik.solve_feasibility` (scene, global_actions, ...) -> :class:`kinematics.ik.FeasibilityTable`
* :func:`kinematics.reduction.action_reduction` (task, ...) -> (ActionReduction, FeasibilityTable)
* :func:`kinematics.report.format_feasibility_table`; :func:`cli_ik` for ``jaxpne ik``
"""


def cli_ik(args) -> int:
    """``jaxpne ik --bearings B [--scene FILE]``: print the feasibility table and T_A (see :mod:`kinematics.cli`)."""
    from kinematics.cli import cli_ik as run

    return run(args)

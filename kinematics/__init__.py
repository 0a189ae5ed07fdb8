"""Kinematics for jaxpne: UR3e model, the bearing cell, batched IK feasibility, the action map.

The bottom layer beside the planner: nothing here imports ``jaxpne`` (``docs/architecture.md``,
``tests/test_architecture.py``). Public API (import the modules; this package imports nothing, so
``import kinematics`` stays cheap and torch-free):

* :func:`kinematics.cell.scene.load_scene` -> :class:`kinematics.cell.scene.Scene`
* :func:`kinematics.cell.global_actions.global_actions` (scene, num_bearings) -> list of global actions
* :func:`kinematics.ik.batched_ik.solve_feasibility` (scene, global_actions, ...) -> :class:`kinematics.ik.batched_ik.FeasibilityTable`
* :func:`kinematics.cell.action_map.action_global_map` (ground actions, scene, ...) -> ``int32[A, K]`` + extra names
* :func:`kinematics.ik.feasibility_report.print_feasibility` (``jaxpne ik``), :mod:`kinematics.__main__` (``python -m kinematics.__main__``)
"""

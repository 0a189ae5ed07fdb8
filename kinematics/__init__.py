"""Kinematics for jaxpne: UR3e model, the bearing cell, batched IK feasibility, the action map.

The bottom layer beside the planner: nothing here imports ``jaxpne`` (``docs/architecture.md``,
``tests/test_architecture.py``). Public API (import the modules; this package imports nothing, so
``import kinematics`` stays cheap and torch-free):

* :func:`kinematics.scene.load_scene` -> :class:`kinematics.scene.Scene`
* :func:`kinematics.global_actions.global_actions` (scene, num_bearings) -> list of global actions
* :func:`kinematics.ik.solve_feasibility` (scene, global_actions, ...) -> :class:`kinematics.ik.FeasibilityTable`
* :func:`kinematics.action_map.action_global_map` (ground actions, scene, ...) -> ``int32[A, K]`` + extra names
* :func:`kinematics.report.print_feasibility` (``jaxpne ik``), :mod:`kinematics.cli` (``python -m kinematics.cli``)
"""

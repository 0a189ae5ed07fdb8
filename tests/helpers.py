"""What more than one test file uses: the engine-comparison oracle and small tasks. No tests here
(pytest does not collect this file); a test file imports from it as ``from helpers import ...``
(``tests/`` is on ``sys.path``, as for ``hostile_cases``), never from another test file.

The imports of the JAX engine and the kinematics sit inside the functions that need them, so a test
file that takes only a task from here does not pay for them.
"""

from __future__ import annotations

import numpy as np

from jaxpne.core.task import task_from_sets
from jaxpne.search import check_plan, reference

# --------------------------------------------------------------------------------------------------
# The engine-comparison oracle: the reference and the JAX engine build the same tree, node for node

# The per-node fields both trees hold (jaxpne.search.reference.ReferenceTree, the JAX Tree) and the
# oracle compares row by row; open nodes and their selection keys are compared apart (the JAX tree has
# no ``open``/``key``, it keeps the key of an open node in ``open_level``).
TREE_FIELDS = ("parent", "action", "depth", "reward", "value", "visits", "sigma", "penalty", "level",
               "bridge", "states", "novelty")


def result_summary(result) -> tuple:
    """The fields of a :class:`~jaxpne.search.config.SearchResult` two engines must agree on (times,
    the engine's name and the compile time may differ)."""
    return (result.solved, result.reason, result.plan, result.D, result.L, result.A, result.I,
            result.num_expansions, result.max_subgoals)


def assert_same_search(task, config, reduction=None, walk_from=(None,)):
    """Both engines on ``task`` build the same search: the same result (:func:`result_summary`), every
    field of :data:`TREE_FIELDS` equal row by row, and the same open nodes with the same selection key
    (the level in the paper's mode); both plans pass :func:`~jaxpne.search.check_plan`. The
    reference runs with both of its selections (its default, the scan up to ``SCAN_MAX_NODES`` nodes,
    and ``"incremental"``), which must give the same result. Returns the reference's result.

    ``walk_from``: one JAX run per value, compared each (``None``: ``run_jax``'s default, the command
    line's loop; ``0``: the walk from the root; ``WALK_FROM``: the capacity ladder, scanned buffers
    first); the choice must never change the tree.
    """
    from jaxpne.search.jax import host as jax_search

    ref, ref_tree = reference.search(task, config, reduction, return_tree=True)
    incremental = reference.search(task, config, reduction, selection="incremental")
    assert result_summary(ref) == result_summary(incremental)
    for walk in walk_from:
        (jx,), (jx_tree,) = jax_search.run_jax(task, [config], reduction, return_trees=True, walk_from=walk)
        assert result_summary(ref) == result_summary(jx)
        for name in TREE_FIELDS:
            np.testing.assert_array_equal(getattr(ref_tree, name), jx_tree[name], err_msg=name)
        # open nodes carry the same selection key in both engines (CLOSED = -1 once expanded)
        np.testing.assert_array_equal(np.where(ref_tree.open, ref_tree.key, -1), jx_tree["open_level"])
        check_plan(task, jx, reduction)
    check_plan(task, ref, reduction)
    return ref


def bearing_reduction(b: int):
    """The action reduction of the bearing task ``b`` from the cell's IK (the planner's reduction)."""
    from jaxpne.planning.kinematic_reduction import action_reduction
    from jaxpne.problems.bearing import bearing_task

    reduction, _ = action_reduction(bearing_task(b), num_bearings=b)
    return reduction


def random_task(seed: int, num_atoms: int = 9, num_actions: int = 14, goals: int = 3, unreachable: bool = False):
    """A small random STRIPS task (some solvable, some not); ``unreachable``: the goal is an atom that
    no action adds, so the task has no plan."""
    rng = np.random.default_rng(seed)
    names = [f"p{i}" for i in range(num_atoms)]
    pick = lambda k: [names[i] for i in rng.choice(num_atoms, size=k, replace=False)]  # noqa: E731
    actions = []
    for a in range(num_actions):
        pre, add = pick(int(rng.integers(0, 3))), pick(int(rng.integers(1, 3)))
        delete = [x for x in pick(int(rng.integers(0, 3))) if x not in add]
        actions.append((f"(act{a})", pre, add, delete))
    init, goal = pick(2), pick(goals)
    if unreachable:
        names, goal = names + ["never"], ["never"]
    return task_from_sets(names, actions, init, goal, name=f"random-{seed}")

"""What more than one test file uses: the engine-comparison oracle, small tasks, hand-written plans and
PDDL, IK targets and the motion re-check. No tests here (pytest does not collect this file); a test
file imports from it as ``from helpers import ...`` (``tests/`` is on ``sys.path``, as for
``hostile_cases``), never from another test file.

The imports of the JAX engine, the kinematics and the motion planner sit inside the functions that need
them, so a test file that takes only a plan or a task from here does not pay for them.
"""

from __future__ import annotations

import math

import numpy as np

from jaxpne.core.task import task_from_sets
from jaxpne.search import check_plan, numpy_engine, reference

# --------------------------------------------------------------------------------------------------
# The engine-comparison oracle: the reference, the NumPy engine and the JAX engine build the same
# tree, node for node

# The per-node fields every tree holds (jaxpne.search.reference.ReferenceTree, the JAX Tree) and the
# oracle compares row by row; open nodes and their selection keys are compared apart (the JAX tree has
# no ``open``/``key``, it keeps the key of an open node in ``open_level``). ``best_open`` is not among
# them: the reference does not keep it.
TREE_FIELDS = ("parent", "action", "depth", "reward", "value", "visits", "sigma", "penalty", "level",
               "bridge", "states", "novelty")


def result_summary(result) -> tuple:
    """The fields of a :class:`~jaxpne.search.config.SearchResult` two engines must agree on (times,
    the engine's name and the compile time may differ)."""
    return (result.solved, result.reason, result.plan, result.D, result.L, result.A, result.I,
            result.num_expansions, result.max_subgoals)


def assert_numpy_engine_agrees(task, config, reduction=None):
    """The NumPy engine builds the reference's search: the same result (:func:`result_summary`) and
    every field of :data:`TREE_FIELDS`, ``open`` and ``key`` equal row by row. It runs with
    ``best_open`` kept from the first expansion: its default scans trees of these sizes, which is the
    reference's own selection (the hand-over mid-search has its test in test_search_structure).
    Returns the reference's ``(result, tree)``."""
    ref, ref_tree = reference.search(task, config, reduction, return_tree=True)
    fast, fast_tree = numpy_engine.search(task, config, reduction, return_tree=True, scan_max_nodes=0)
    assert result_summary(ref) == result_summary(fast)
    assert (ref.engine, fast.engine) == ("reference", "numpy")
    for name in TREE_FIELDS + ("open", "key"):
        np.testing.assert_array_equal(getattr(ref_tree, name), getattr(fast_tree, name), err_msg=name)
    return ref, ref_tree


def walk_params():
    """``walk_from`` for a test of the JAX engine against the reference, as two pytest params: the
    command line's loop (a walk from the root) in the default suite, the ladder's four loops (a cold
    compile each) in the slow step (the ladder keeps its default tests in test_search_structure)."""
    import pytest

    from jaxpne.search.jax import host as jax_search

    return [pytest.param((0,), id="walk"), pytest.param((jax_search.WALK_FROM,), marks=pytest.mark.slow, id="ladder")]


def assert_same_search(task, config, reduction=None, walk_from=(None,)):
    """The three engines on ``task`` build the same search: the same result (:func:`result_summary`),
    every field of :data:`TREE_FIELDS` equal row by row, and the same open nodes with the same
    selection key (the level in the paper's mode); the reference's and the JAX engine's plans pass
    :func:`~jaxpne.search.check_plan`. The NumPy engine is compared with the reference by
    :func:`assert_numpy_engine_agrees`. Returns the reference's result.

    ``walk_from``: one JAX run per value, compared each (``None``: ``run_jax``'s default, the command
    line's loop; ``0``: the walk from the root; ``WALK_FROM``: the capacity ladder, scanned buffers
    first); the choice must never change the tree.
    """
    from jaxpne.search.jax import host as jax_search

    ref, ref_tree = assert_numpy_engine_agrees(task, config, reduction)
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


# --------------------------------------------------------------------------------------------------
# The paper's Fig. 3 as a task of the figure's shape; its tree is derived by hand in the docstring of
# test_search_fig3.py (atoms, actions in order, and every node of the tree)

FIG3_ATOMS = ["hA", "hB", "T", "s1", "s2", "s3", "hi", "onhi", "di"]
FIG3_ACTIONS = [  # (name, pre, add, delete)
    ("(place-a)", ["hA"], ["T"], ["hA"]),
    ("(place-b)", ["hB"], ["T"], ["hB"]),
    ("(pick-a)", ["T"], ["hA"], ["T"]),
    ("(pick-b)", ["T"], ["hB"], ["T"]),
    ("(present1)", ["hA"], ["s1"], []),
    ("(present2)", ["hA"], ["s2"], []),
    ("(present3)", ["hB"], ["s3"], []),
    ("(place-hi-b)", ["hB", "s1", "s2", "s3"], ["hi", "onhi"], ["hB"]),
    ("(pick-hi-a)", ["onhi"], ["hA"], ["onhi"]),
    ("(discard-a)", ["hA", "hi"], ["di"], ["hA"]),
]
FIG3_SUBGOAL_NODES = [2, 3, 6, 16, 19, 24]  # the nodes with r = 1 (beta = 3, by hand)
FIG3_PLAN_NODES = [0, 2, 6, 7, 11, 16, 19, 20, 24]  # root to goal node (beta = 3, by hand)


def fig3_task():
    return task_from_sets(FIG3_ATOMS, FIG3_ACTIONS, ["hA"], ["s1", "s2", "s3", "hi", "di"], name="fig3-one-bearing")


# --------------------------------------------------------------------------------------------------
# Hand-written plans and PDDL

# A hand-written plan for one bearing on t1-s1 (checked step by step against the domain; test_plans.py
# validates it and its broken variants): r1 picks from the top, shows bottom and both sides at cam1, hands over to r2 (side
# grasp), r2 shows the top at cam2, places for human inspection, picks it again, hands back, r1 discards.
BEARING1_PLAN = """(pick-top r1 be1 t1-s1)
(present-bottom-top r1 be1 cam1)
(present-side1 r1 be1 cam1)
(present-side2 r1 be1 cam1)
(handover-top-side r1 r2 be1)
(present-top r2 be1 cam2)
(place-hi-side r2 be1)
(pick-hi-side r2 be1)
(handover-side-top r2 r1 be1)
(discard-top r1 be1)
""".splitlines()

# Gripper with two balls in plain STRIPS: the paper's search finds a plan with detours here (test_shorten
# shortens it, test_upf's anytime planner yields ever shorter ones).
GRIPPER_DOMAIN = """(define (domain grip)
  (:requirements :strips)
  (:predicates (room ?r) (ball ?b) (gripper ?g) (at-robby ?r) (at ?b ?r) (free ?g) (carry ?o ?g))
  (:action move :parameters (?from ?to)
    :precondition (and (room ?from) (room ?to) (at-robby ?from))
    :effect (and (at-robby ?to) (not (at-robby ?from))))
  (:action pick :parameters (?obj ?room ?g)
    :precondition (and (ball ?obj) (room ?room) (gripper ?g) (at ?obj ?room) (at-robby ?room) (free ?g))
    :effect (and (carry ?obj ?g) (not (at ?obj ?room)) (not (free ?g))))
  (:action drop :parameters (?obj ?room ?g)
    :precondition (and (ball ?obj) (room ?room) (gripper ?g) (carry ?obj ?g) (at-robby ?room))
    :effect (and (at ?obj ?room) (free ?g) (not (carry ?obj ?g)))))
"""
GRIPPER_2 = """(define (problem grip-2) (:domain grip) (:objects ra rb left right b1 b2)
  (:init (room ra) (room rb) (gripper left) (gripper right) (at-robby ra) (free left) (free right)
         (ball b1) (at b1 ra) (ball b2) (at b2 ra))
  (:goal (and (at b1 rb) (at b2 rb))))
"""


# --------------------------------------------------------------------------------------------------
# Kinematics and motion

def oracle_targets(n: int, seed: int) -> np.ndarray:
    """``[n, 4, 4]`` UR3e targets in base_link: reachable, pushed across the reach boundary, near the
    stretched-elbow band, and clearly out of reach, in roughly equal parts."""
    from kinematics.model import ur3e

    shoulder = np.array([0.0, 0.0, ur3e.D1])
    rng = np.random.default_rng(seed)
    q = rng.uniform(-math.pi, math.pi, size=(n, 6))
    kind = np.arange(n) % 4
    q[kind == 2, 2] = rng.uniform(-0.2, 0.2, size=(kind == 2).sum())  # around the |q3| = 0.1 band
    targets = ur3e.dh_forward_kinematics(q)
    scale = np.ones(n)
    scale[kind == 1] = rng.uniform(0.97, 1.08, size=(kind == 1).sum())  # across the outer boundary
    targets[:, :3, 3] = shoulder + (targets[:, :3, 3] - shoulder) * scale[:, None]
    # far away: 0.8-1.5 m from the shoulder (tool0 reaches at most ~0.61 m from it)
    far = targets[kind == 3, :3, 3] - shoulder
    far *= (rng.uniform(0.8, 1.5, size=len(far)) / np.linalg.norm(far, axis=1))[:, None]
    targets[kind == 3, :3, 3] = shoulder + far
    return targets


def starts(playback, motions):
    """Where each planned step finds the robots: after the planned steps before it (the others as the
    timeline moves them), as :func:`jaxpne.apps.cmd.motion_cmd.plan_motion` does."""
    tl, by_index = playback.timeline, {m.index: m for m in motions}
    current, out = {r: tl.q_at(r, 0.0) for r in tl.robots}, {}
    for step in tl.steps:
        out[step.index] = dict(current)
        if step.index in by_index:
            m = by_index[step.index]
            for k, r in enumerate(m.robots):
                current[r] = m.waypoints[-1, 6 * k:6 * k + 6]
        else:
            for r in step.robots:
                current[r] = tl.q_at(r, step.end)
    return out


def recheck(model, playback, motion, start, resolution_deg=1.0):
    """Every segment of a planned step against the world of its phase, at ``resolution_deg``: ``None``
    if free, else ``(phase, the pair that collides)``."""
    from jaxpne.apps.cmd.motion_cmd import step_requests
    from kinematics.motion.step_motion import MotionSettings, allowed_contacts, check_path

    request = step_requests(playback)[motion.index]
    fixed = {r: q for r, q in start.items() if r not in motion.robots}
    np.testing.assert_allclose(motion.waypoints[0], np.concatenate([start[r] for r in motion.robots]))
    allowed = allowed_contacts(request, motion.robots, MotionSettings())
    for k, phase in enumerate(motion.phases):
        after = phase == "retreat"
        held = request.held_after if after else request.held_before
        resting = request.resting_after if after else request.resting_before
        checker = model.checker(motion.robots, fixed_q=fixed, held=held, resting=resting,
                                allowed=allowed if phase in ("approach", "dwell", "retreat") else ())
        hit, _ = check_path(checker, motion.waypoints[k:k + 2], resolution_deg)
        if hit is not None:
            return phase, hit[2]
    return None

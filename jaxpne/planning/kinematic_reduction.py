"""Action reduction from inverse kinematics: where the planner meets ``kinematics/``.

This module and :mod:`jaxpne.planning.planner` are the planner layer, the only part of ``jaxpne`` below the
applications that imports ``kinematics`` (``docs/architecture.md``, checked by
``tests/test_architecture.py``). ``kinematics`` returns plain arrays (the ground action -> global
action matrix of :mod:`kinematics.cell.action_map` and the IK :class:`kinematics.ik.batched_ik.FeasibilityTable`);
this module turns them into the search's :class:`jaxpne.core.reduction.ActionReduction`.
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from jaxpne.core import bits
from jaxpne.problems.bearing import spots_per_table
from jaxpne.core.errors import PlanningInputError
from jaxpne.core.reduction import ActionReduction
from jaxpne.core.task import Task
from kinematics.cell.action_map import action_global_map
from kinematics.cell.global_actions import global_actions, needed_globals
from kinematics.ik.batched_ik import FeasibilityTable, SolverSettings, solve_feasibility
from kinematics.cell.scene import Scene, load_scene


def task_spots_per_table(task: Task, scene: Scene) -> int:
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
    b = num_bearings or task_spots_per_table(task, scene)
    gas = global_actions(scene, b)
    known = [g.name for g in gas]
    # map first: a ground action the scene cannot map fails before the batched IK (seconds, and torch)
    matrix, extra = action_global_map(task, scene, b, known)
    table = solve_feasibility(scene, gas, settings=settings, use_cache=use_cache)
    assert list(table.names) == known, "the IK table lists the scene's global actions in their order"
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
    (:func:`kinematics.motion.ar_levels.refine_feasibility`; ``solve_time_s`` then includes that check).
    """
    loaded = _scene(scene)
    try:
        reduction, table = action_reduction(task, scene=loaded, num_bearings=num_bearings, use_cache=use_cache)
    except ValueError as e:
        raise PlanningInputError(f"action reduction in scene {loaded.name}: {e}", task.problem_file) from None
    if ar_level == "grasp":
        return reduction, table
    from kinematics.motion.ar_levels import refine_feasibility

    start = time.perf_counter()
    b = num_bearings or task_spots_per_table(task, loaded)
    gas = global_actions(loaded, b)
    refined = refine_feasibility(loaded, gas, table, ar_level, resting_places=resting_places(task, loaded, b))
    feasible = reduction.global_feasible.copy()
    feasible[:len(refined.feasible)] &= refined.feasible  # the table's global actions first, then the gripper-less ones
    clear = refined.clear + ((),) * (reduction.num_globals - len(refined.clear))
    return replace(reduction, global_feasible=feasible, global_clear=clear if any(clear) else (),
                   solve_time_s=reduction.solve_time_s + time.perf_counter() - start), table


def bearing_atoms(task: Task, scene: Scene, num_bearings: int, places) -> dict[str, list[int]]:
    """Place -> the atoms of ``task`` that say an object lies at it (``(on be3 t2-s2)``, ``(on-hi be1)``),
    from data.

    The scene's ``[actions.*]`` specs say which parameters of a schema are robots and places; the
    others are what the action handles (the bearing). An atom says "the handled object lies at place
    ``n``" when it names a handled object and nothing else but ``n`` (so no robot: a grasp is not a
    resting place), some action at ``n`` adds it (putting the object down) and some action at ``n``
    consumes it (precondition and delete: taking it away). A place that is no parameter (the inspection
    place ``hi``) is found the same way; an atom only ever added (``placed-hi``, ``discarded``) says
    nothing lies there. No predicate name is assumed."""
    wanted = set(places)
    added: dict[str, set[int]] = {n: set() for n in wanted}
    consumed: dict[str, set[int]] = {n: set() for n in wanted}
    atom_args = [set(name.strip("()").split()[1:]) for name in task.atoms]
    all_places = scene.places(num_bearings)
    for a, (schema, args) in enumerate(zip(task.action_schemas, task.action_args)):
        spec = scene.action_specs.get(schema.lower())
        if spec is None:
            continue
        located = {p.split(":")[0] for need in spec.needs for p in (need.robot, need.place) if p.startswith("?")}
        handled = {arg.lower() for param, arg in zip(spec.params, args) if param not in located}
        at = {place for _, place, _ in needed_globals(scene, schema, args, num_bearings, all_places)} & wanted
        if not at or not handled:
            continue
        for n in at:
            def about(x: int) -> bool:
                return bool(handled & atom_args[x]) and atom_args[x] <= handled | {n}

            added[n].update(x for x in bits.unpack(task.add[a]) if about(x))
            consumed[n].update(x for x in bits.unpack(task.pre_pos[a] & task.delete[a]) if about(x))
    return {n: sorted(added[n] & consumed[n]) for n in wanted}


def resting_places(task: Task, scene: Scene, num_bearings: int) -> tuple[str, ...]:
    """The scene's fixed places (``hi``, ``conveyor``, ``handover``) on which the task lets a bearing
    lie between actions: those some atom of the task says a bearing lies at (:func:`bearing_atoms`).
    The collision level checks a bearing on each of them as an obstacle of every other action."""
    fixed = sorted(scene.fixed_places)
    atoms = bearing_atoms(task, scene, num_bearings, fixed)
    return tuple(n for n in fixed if atoms[n])


def conditioned_task(task: Task, reduction: ActionReduction, scene: Scene | str | None = None,
                     num_bearings: int | None = None) -> Task:
    """``task`` with the reduction's place conditions as negative preconditions: a ground action whose
    global action needs place ``n`` clear gets ``(not x)`` for every atom ``x`` that puts a bearing on
    ``n`` (:func:`bearing_atoms`). ``task`` itself when there is no condition. A condition no atom of
    the task can express is a :class:`PlanningInputError` (nothing dropped silently)."""
    if not reduction.global_clear:
        return task
    loaded = _scene(scene)
    needed = sorted({n for c in reduction.global_clear for n in c})
    atoms = bearing_atoms(task, loaded, num_bearings or task_spots_per_table(task, loaded), needed)
    silent = [n for n in needed if not atoms[n]]
    if silent:
        raise PlanningInputError(f"the collision level needs place(s) {', '.join(silent)} clear, but no atom of "
                                 f"task {task.name} says a bearing lies there", task.problem_file)
    words = {n: bits.pack(atoms[n], task.num_words) for n in needed}
    pre_neg = task.pre_neg.copy()
    for a, row in enumerate(reduction.action_globals):
        for g in row[row >= 0]:
            for n in reduction.global_clear[g]:
                pre_neg[a] |= words[n]
    if np.array_equal(pre_neg, task.pre_neg):
        return task
    fields = {f: getattr(task, f) for f in ("name", "atoms", "action_names", "action_schemas", "action_args",
                                            "pre_pos", "add", "delete", "init", "goal", "domain_file",
                                            "problem_file", "notes")}
    return Task(pre_neg=pre_neg, **fields)  # a fresh index: the original task is left as it was


def reduced_task(task: Task, num_bearings: int | None = None, scene: Scene | str | None = None,
                 ar_level: str = "grasp") -> tuple[Task, ActionReduction]:
    """The task a planner gets at ``ar_level``: ``task`` with the level's place conditions as negative
    preconditions (:func:`conditioned_task`) and the reduction whose ``feasible_actions`` are the ground
    actions kept. What the search plans on, what the grounded export writes for the peers and what the
    closed loop executes, so all of them see the same task."""
    reduction, _ = bearing_reduction(task, num_bearings, scene, ar_level=ar_level)
    return conditioned_task(task, reduction, scene, num_bearings), reduction


def conditions_of(reduction: ActionReduction) -> dict[str, list[str]]:
    """Global action -> places that must be clear, for the feasible conditioned ones (for reports)."""
    return {reduction.global_names[g]: list(c) for g, c in enumerate(reduction.global_clear)
            if c and reduction.global_feasible[g]}


def scene_covers(task: Task, scene: Scene | str | None = None) -> bool:
    """Whether the scene describes every action schema of ``task`` (then AR applies to it)."""
    specs = _scene(scene).action_specs
    return all(schema in specs for schema in task.schema_names)


def kinematic_verdict(task: Task, plan: list[int], reduction: ActionReduction, conditioned: Task | None = None) -> str:
    """Say whether a plan found without AR is kinematically feasible, naming the first bad step.

    ``conditioned``: the task with the reduction's place conditions (:func:`conditioned_task`); a
    step that meets the task's preconditions but not a condition is named too."""
    feasible = reduction.feasible_actions
    state = task.init.copy()
    for step, a in enumerate(plan, start=1):
        if not feasible[a]:
            bad = [reduction.global_names[g] for g in reduction.action_globals[a] if g >= 0
                   and not reduction.global_feasible[g]]
            return (f"kinematically INFEASIBLE: step {step} {task.action_names[a]} needs "
                    f"unreachable global action(s) {', '.join(bad)}")
        if conditioned is not None and (blocking := conditioned.pre_neg[a] & ~task.pre_neg[a] & state).any():
            return (f"kinematically INFEASIBLE: step {step} {task.action_names[a]} collides with a bearing "
                    f"lying there: {', '.join(task.state_atoms(blocking))}")
        state = task.successor(state, a)
    return "kinematically feasible: every global action of the plan passed IK" + (
        " and its place conditions" if conditioned is not None and conditioned is not task else "")

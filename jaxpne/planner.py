"""Task -> (action reduction) -> search -> validated plan -> kinematic check: what ``jaxpne plan`` runs.

For the bearing task, action reduction (AR) from batched inverse kinematics is on by default; a plan
found without AR is checked against the same feasibility table and reported as kinematically
feasible or not. Other PDDL tasks plan without AR unless a reduction is passed in.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from jaxpne.errors import PlanningInputError, UnsolvableError
from jaxpne.reduction import ActionReduction
from jaxpne.task import Task
from jaxpne.validate import validate_plan


@dataclass
class PlanOutcome:
    task: Task
    result: object  # jaxpne.search.SearchResult
    reduction: ActionReduction | None  # the reduction the search used (None: no AR)
    kinematic_check: str | None = None  # for bearing plans found without AR
    ik_from_cache: bool = False  # T_A is then the time to load the IK table, not to solve it

    def to_dict(self) -> dict:
        out = {"task": self.task.name, "domain_file": self.task.domain_file,
               "problem_file": self.task.problem_file, "num_subgoals": self.task.num_subgoals}
        out.update(self.result.to_dict())
        out["action_reduction"] = self.reduction is not None
        if self.kinematic_check is not None:
            out["kinematic_check"] = self.kinematic_check
        out["ik_from_cache"] = self.ik_from_cache
        return out

    def figures_line(self) -> str:
        r = self.result
        t_a = self.reduction.solve_time_s if self.reduction is not None else 0.0
        cached = " (IK table from cache)" if self.ik_from_cache and self.reduction is not None else ""
        return (f"N={self.task.num_subgoals} D={r.D} L={r.L if r.solved else '-'} I/A={r.I}/{r.A} "
                f"T_L={r.T_L:.3f}s T_A={t_a:.3f}s{cached} reason={r.reason} most_subgoals={r.max_subgoals}")

    def human_report(self) -> str:
        r = self.result
        lines = []
        if r.solved:
            lines += [f"plan ({r.L} steps):"] + [f"  {n}" for n in r.plan_names]
        elif r.reason == "node_limit":
            lines.append(f"no plan: node limit reached ({r.D} nodes); most sub-goals on one path: "
                         f"{r.max_subgoals} of {self.task.num_subgoals}. Try a larger --max-nodes or --beta.")
        else:
            lines.append(f"no plan: {r.reason} after {r.D} nodes (every open node expanded)")
        if self.kinematic_check:
            lines.append(self.kinematic_check)
        lines.append(self.figures_line())
        return "\n".join(lines)


def bearing_reduction(task: Task, num_bearings: int | None = None, scene: str | None = None,
                      use_cache: bool = True, ar_level: str = "grasp"):
    """AR from the batched IK table: ``(ActionReduction, FeasibilityTable)``.

    ``num_bearings`` (spots per table) defaults to the largest spot the task names. A ground action
    the scene cannot map (unknown robot, place, or a schema without an ``[actions.*]`` entry) is a
    :class:`PlanningInputError` naming it: nothing is dropped silently.
    """
    from kinematics.reduction import action_reduction
    from kinematics.scene import load_scene

    loaded = load_scene(scene)
    try:
        reduction, table = action_reduction(task, scene=loaded, num_bearings=num_bearings, use_cache=use_cache)
    except ValueError as e:
        raise PlanningInputError(f"action reduction in scene {loaded.name}: {e}", task.problem_file) from None
    if ar_level != "grasp":  # approach poses and collisions on top of the IK table (kinematics.ar_levels)
        from dataclasses import replace

        from kinematics.ar_levels import refine_feasibility
        from kinematics.global_actions import global_actions
        from kinematics.reduction import infer_num_bearings

        start = time.perf_counter()
        gas = global_actions(loaded, num_bearings or infer_num_bearings(task, loaded))
        refined = refine_feasibility(loaded, gas, table, ar_level)
        feasible = reduction.global_feasible.copy()
        feasible[:len(refined)] &= refined
        reduction = replace(reduction, global_feasible=feasible,
                            solve_time_s=reduction.solve_time_s + time.perf_counter() - start)
    return reduction, table


def scene_covers(task: Task, scene: str | None = None) -> bool:
    """Whether the scene describes every action schema of ``task`` (then AR applies to it)."""
    from kinematics.scene import load_scene

    specs = load_scene(scene).action_specs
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


def plan_task(task: Task, config, engine: str = "jax", bearings: int | None = None,
              use_ar: bool = True, scene: str | None = None,
              reduction: ActionReduction | None = None, ar_level: str = "grasp") -> PlanOutcome:
    """Plan ``task``. Action reduction from IK applies when the scene describes the task's schemas
    (the bearing task, generated or from files); ``bearings`` fixes the spots per table, else it is
    inferred. ``use_ar=False`` plans without AR and then checks the plan against the IK table."""
    from jaxpne.search import run_search

    table_reduction, from_cache = None, False
    if reduction is None and (bearings is not None or scene_covers(task, scene)):
        table_reduction, table = bearing_reduction(task, bearings, scene, ar_level=ar_level)
        from_cache = bool(table.from_cache)
        if use_ar:
            reduction = table_reduction
    elif not use_ar:
        reduction = None
    if reduction is not None:
        # Cheap proof of unsolvability: a goal atom no kept action can ever add (e.g. a bearing that
        # starts on a spot out of reach) would otherwise cost a full search to the node limit.
        unreachable = task.goal & ~task.relaxed_reachable(reduction.feasible_actions)
        if unreachable.any():
            raise UnsolvableError(
                f"task {task.name} has no plan after action reduction: goal atom(s) "
                f"{', '.join(task.state_atoms(unreachable))} cannot be reached with the kinematically "
                "feasible actions (even ignoring delete effects)")
    result = run_search(task, config, reduction=reduction, engine=engine)
    if result.solved:
        check = validate_plan(task, list(result.plan),
                              reduction.feasible_actions if reduction is not None else None)
        if not check.ok:  # a search bug, never a user error: stop loudly
            raise AssertionError(f"search returned an invalid plan: {check.message}")
    verdict = None
    if table_reduction is not None and reduction is None and result.solved:
        verdict = kinematic_verdict(task, list(result.plan), table_reduction)
    return PlanOutcome(task, result, reduction, verdict, from_cache)


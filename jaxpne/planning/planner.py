"""Task -> (action reduction) -> search -> validated plan -> kinematic check: what ``jaxpne plan`` runs.

For the bearing task, action reduction (AR) from batched inverse kinematics is on by default; a plan
found without AR is checked against the same feasibility table and reported as kinematically
feasible or not. Other PDDL tasks plan without AR unless a reduction is passed in.

Every plan is validated once, by :func:`jaxpne.search.run_search` before it returns (against the
reduction's feasible actions too), so nothing here replays it again.
"""

from __future__ import annotations

from dataclasses import dataclass

from jaxpne.core.errors import PlanningInputError, UnsolvableError
from jaxpne.planning.kinematic_reduction import bearing_reduction, conditioned_task, conditions_of, kinematic_verdict, scene_covers
from jaxpne.core.reduction import ActionReduction
from jaxpne.search import SearchConfig, SearchResult, run_search
from jaxpne.search.presets import DEFAULT_ENGINE, SHORTEN_BY_DEFAULT, mode_of
from jaxpne.planning.shorten import ShortenResult, shorten_plan
from jaxpne.core.task import Task, cost_value


@dataclass
class PlanOutcome:
    task: Task
    result: SearchResult
    reduction: ActionReduction | None  # the reduction the search used (None: no AR)
    kinematic_check: str | None = None  # for bearing plans found without AR
    ik_from_cache: bool = False  # T_A is then the time to load the IK table, not to solve it
    shortening: ShortenResult | None = None  # plan post-processing (None: off, or no plan)

    @property
    def plan(self) -> list[int]:
        """The plan reported: the shortened one when shortening ran, else the search's."""
        if self.shortening is not None:
            return list(self.shortening.plan)
        return list(self.result.plan)

    @property
    def plan_names(self) -> list[str]:
        return [self.task.action_names[a] for a in self.plan]

    def to_dict(self) -> dict:
        out = {"task": self.task.name, "domain_file": self.task.domain_file,
               "problem_file": self.task.problem_file, "num_subgoals": self.task.num_subgoals}
        out.update(self.result.to_dict())
        if self.shortening is not None:
            # "plan", "plan_names" and "L" are the reported (shortened) plan; the search's own length
            # and what each pass removed are kept apart under "shortening".
            out["shortening"] = self.shortening.to_dict(self.task)
            out["shortening"]["search_plan_names"] = list(self.result.plan_names)
            out.update(plan=self.plan_names, plan_names=self.plan_names, plan_indices=self.plan,
                       L=len(self.plan), plan_length=len(self.plan))
        # the plan's cost beside L: the sum of its action costs (its length without action costs)
        out["cost"] = cost_value(self.task.plan_cost(self.plan)) if self.result.solved else None
        out["action_reduction"] = self.reduction is not None
        if self.reduction is not None and self.reduction.num_conditioned:
            out["ar_conditions"] = conditions_of(self.reduction)  # global action -> places that must be clear
        if self.kinematic_check is not None:
            out["kinematic_check"] = self.kinematic_check
        out["ik_from_cache"] = self.ik_from_cache
        return out

    def figures_line(self) -> str:
        r = self.result
        t_a = self.reduction.solve_time_s if self.reduction is not None else 0.0
        cached = " (IK table from cache)" if self.ik_from_cache and self.reduction is not None else ""
        if not r.solved:
            length = "-"
        elif self.shortening is not None:
            sh = self.shortening
            length = (f"{sh.length_after} (search {sh.length_before}; shortening removed "
                      f"{sh.removed_by_cycles} in cycles, {sh.removed_by_elimination} by action elimination)")
        else:
            length = str(r.L)
        conditioned = self.reduction.num_conditioned if self.reduction is not None else 0
        ia = f"I/A={r.I}/{r.A}" + (f" conditioned={conditioned}" if conditioned else "")
        cost = f" cost={cost_value(self.task.plan_cost(self.plan))}" if self.task.has_costs and r.solved else ""
        return (f"N={self.task.num_subgoals} D={r.D} L={length}{cost} {ia} "
                f"T_L={r.T_L:.3f}s T_A={t_a:.3f}s{cached} reason={r.reason} most_subgoals={r.max_subgoals}")

    def human_report(self) -> str:
        r = self.result
        lines = []
        if r.solved:
            lines += [f"plan ({len(self.plan)} steps):"] + [f"  {n}" for n in self.plan_names]
        elif r.reason == "node_limit":
            lines.append(f"no plan: node limit reached ({r.D} nodes); most sub-goals on one path: "
                         f"{r.max_subgoals} of {self.task.num_subgoals}. Try a larger --max-nodes or --beta.")
        else:
            lines.append(f"no plan: {r.reason} after {r.D} nodes (every open node expanded)")
        if self.kinematic_check:
            lines.append(self.kinematic_check)
        lines.append(self.figures_line())
        return "\n".join(lines)


def plan_task(task: Task, config: SearchConfig, engine: str = DEFAULT_ENGINE, bearings: int | None = None,
              use_ar: bool = True, scene=None,
              reduction: ActionReduction | None = None, ar_level: str = "grasp",
              shorten: bool | None = None) -> PlanOutcome:
    """Plan ``task``. Action reduction from IK applies when the scene describes the task's schemas
    (the bearing task, generated or from files); ``bearings`` fixes the spots per table, else it is
    inferred; ``scene``: a scene file or a :class:`kinematics.cell.scene.Scene` (e.g. with detected bearing
    poses). ``use_ar=False`` plans without AR and then checks the plan against the IK table.
    ``ar_level``: ``grasp`` (the IK table, Table I), ``approach`` or ``collision`` (:mod:`kinematics.motion.ar_levels`).
    ``shorten=True`` post-processes a found plan (:mod:`jaxpne.planning.shorten`: repeated states cut, greedy
    action elimination); ``None``: the mode's default (:data:`jaxpne.search.presets.SHORTEN_BY_DEFAULT`, on in the robust mode). The search's
    own plan stays in ``outcome.result``."""
    if shorten is None:
        shorten = SHORTEN_BY_DEFAULT[mode_of(config)]
    table_reduction, from_cache, unchecked = None, False, None
    if reduction is None and (bearings is not None or scene_covers(task, scene)):
        try:
            table_reduction, table = bearing_reduction(task, bearings, scene, ar_level=ar_level)
        except PlanningInputError as err:
            # The schemas are the scene's but some object is not (e.g. a reading with places the cell
            # does not have): AR cannot apply, which is an error only when AR was asked for.
            if use_ar:
                raise
            unchecked = f"not checked against IK: {err.detail}"
        else:
            from_cache = bool(table.from_cache)
            if use_ar:
                reduction = table_reduction
    elif not use_ar:
        reduction = None
    if reduction is not None:
        # the state-dependent collision level: "place n holds no bearing" as extra preconditions, so
        # the search, its validation and the shortening all see them (the action names stay the same)
        task = conditioned_task(task, reduction, scene, bearings)
        # Cheap proof of unsolvability: a goal atom no kept action can ever add (e.g. a bearing that
        # starts on a spot out of reach) would otherwise cost a full search to the node limit.
        unreachable = task.goal & ~task.relaxed_reachable(reduction.feasible_actions)
        if unreachable.any():
            raise UnsolvableError(
                f"task {task.name} has no plan after action reduction: goal atom(s) "
                f"{', '.join(task.state_atoms(unreachable))} cannot be reached with the kinematically "
                "feasible actions (even ignoring delete effects)")
    result = run_search(task, config, reduction=reduction, engine=engine)  # validates the plan
    shortening = None
    if shorten and result.solved:
        shortening = shorten_plan(task, list(result.plan),
                                  reduction.feasible_actions if reduction is not None else None)
    outcome = PlanOutcome(task, result, reduction, None, from_cache, shortening)
    if unchecked is not None and result.solved:
        outcome.kinematic_check = unchecked
    if table_reduction is not None and reduction is None and result.solved:
        outcome.kinematic_check = kinematic_verdict(task, outcome.plan, table_reduction,
                                                    conditioned_task(task, table_reduction, scene, bearings))
    return outcome


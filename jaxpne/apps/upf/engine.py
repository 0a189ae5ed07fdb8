"""jaxpne as a unified-planning engine: a ``OneshotPlanner`` and an ``AnytimePlanner``.

``OneshotPlanner(name="jaxpne", params={...})`` after :func:`jaxpne.apps.upf.register` (UP 1.3 has no
plug-in discovery: see ``docs/unified-planning.md``). The problem goes through UP's PDDL writer into
jaxpne's own front end and planner (:func:`jaxpne.planning.planner.plan_task`, what ``jaxpne plan`` runs), so
a plan is found, validated and (optionally) shortened exactly as on the command line; it comes back
as a :class:`~unified_planning.plans.SequentialPlan` of the problem's own actions and objects.

Status mapping (UP's :class:`PlanGenerationResultStatus`):

* plan found -> ``SOLVED_SATISFICING`` (PNE gives no optimality guarantee);
* a goal atom not even relaxed-reachable, or the whole search tree expanded without a goal ->
  ``UNSOLVABLE_PROVEN``;
* node limit reached -> ``UNSOLVABLE_INCOMPLETELY`` (the search gave up; a larger ``max_nodes`` or
  ``beta`` may solve it); ``TIMEOUT`` when a ``timeout`` was given and had passed (the compiled search
  loop cannot be interrupted, so the limit is checked after it);
* a problem outside :meth:`JaxpneEngine.supported_kind`, or a construct jaxpne's front end refuses ->
  ``UNSUPPORTED_PROBLEM`` with the reason in the log.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Iterator
from typing import IO, Any

import unified_planning as up
from unified_planning.engines import Credits, Engine, PlanGenerationResultStatus as Status
from unified_planning.engines.mixins import AnytimePlannerMixin, OneshotPlannerMixin
from unified_planning.engines.results import LogLevel, LogMessage, PlanGenerationResult
from unified_planning.exceptions import UPValueError
from unified_planning.model import ProblemKind

from jaxpne.core.errors import PlanningInputError, UnsolvableError
from jaxpne.core.task import cost_value
from jaxpne.apps.upf.params import EngineParams, parse_params

ENGINE_NAME = "jaxpne"

CREDITS = Credits(
    name="jaxpne",
    author="the jaxpne authors",
    contact="see the project's README",
    website="see the project's README",
    license="MIT",
    short_description="MCTS with prioritized node expansion (PNE) for multi-goal STRIPS planning, in JAX.",
    long_description=("Monte-Carlo tree search whose priority levels follow the number of achieved "
                      "sub-goals (prioritized node expansion), one jitted JAX loop over fixed-size tree "
                      "buffers, with an optional plan shortening pass; plans are validated before they "
                      "are returned."),
)


def supported_kind() -> ProblemKind:
    """What jaxpne grounds: classical planning with typing, negative, disjunctive and quantified
    conditions, equality, conditional and universal effects, and action costs from static fluents
    or numbers (``MINIMIZE_ACTION_COSTS``). Cost fluents may lack a value where no action reads one
    (``UNDEFINED_INITIAL_NUMERIC``: a missing value that an action's cost needs is refused)."""
    kind = ProblemKind(version=2)
    kind.set_problem_class("ACTION_BASED")
    kind.set_typing("FLAT_TYPING")
    kind.set_typing("HIERARCHICAL_TYPING")
    for feature in ("NEGATIVE_CONDITIONS", "EQUALITIES", "DISJUNCTIVE_CONDITIONS", "EXISTENTIAL_CONDITIONS",
                    "UNIVERSAL_CONDITIONS"):
        kind.set_conditions_kind(feature)
    kind.set_effects_kind("CONDITIONAL_EFFECTS")
    kind.set_effects_kind("FORALL_EFFECTS")
    kind.set_quality_metrics("ACTIONS_COST")
    for feature in ("STATIC_FLUENTS_IN_ACTIONS_COST", "INT_NUMBERS_IN_ACTIONS_COST", "REAL_NUMBERS_IN_ACTIONS_COST"):
        kind.set_actions_cost_kind(feature)
    kind.set_initial_state("UNDEFINED_INITIAL_NUMERIC")
    return kind


def unsupported_features(problem_kind: ProblemKind) -> list[str]:
    """The problem's features that :func:`supported_kind` lacks, sorted (empty: supported)."""
    return sorted(set(problem_kind.features) - set(supported_kind().features))


class JaxpneEngine(Engine, OneshotPlannerMixin, AnytimePlannerMixin):
    """The jaxpne planner behind UP's planning API. Parameters: see :mod:`jaxpne.apps.upf.params`."""

    def __init__(self, **params: Any):
        Engine.__init__(self)
        OneshotPlannerMixin.__init__(self)
        AnytimePlannerMixin.__init__(self)
        self._params: EngineParams = parse_params(params)

    @property
    def name(self) -> str:
        return ENGINE_NAME

    @staticmethod
    def supported_kind() -> ProblemKind:
        return supported_kind()

    @staticmethod
    def supports(problem_kind: ProblemKind) -> bool:
        return problem_kind <= supported_kind()

    @staticmethod
    def get_credits(**kwargs) -> Credits | None:
        return CREDITS

    @property
    def params(self) -> EngineParams:
        return self._params

    # --- OneshotPlanner ------------------------------------------------------------------------
    def _solve(self, problem, heuristic=None, timeout=None, output_stream=None):
        return self._solve_with_params(problem, heuristic, timeout, output_stream)

    def _solve_with_params(self, problem, heuristic=None, timeout: float | None = None,
                           output_stream: IO[str] | None = None, warm_start_plan=None, **kwargs):
        _warn_ignored(heuristic, warm_start_plan, timeout)
        start = time.perf_counter()
        refused = self._refusal(problem)
        if refused is not None:
            return refused
        try:
            converted = _convert(problem)
            outcome = self._plan(converted, self._params.search_config(), self._params.shortens)
        except (PlanningInputError, UnsolvableError) as e:
            return self._error_result(e, start)
        return self._from_outcome(converted, outcome, start, timeout, output_stream)

    # --- AnytimePlanner ------------------------------------------------------------------------
    def _get_solutions(self, problem, timeout=None, output_stream=None):
        return self._get_solutions_with_params(problem, timeout, output_stream)

    def _get_solutions_with_params(self, problem, timeout: float | None = None,
                                   output_stream: IO[str] | None = None, warm_start_plan=None,
                                   **kwargs) -> Iterator[PlanGenerationResult]:
        """Plans of strictly decreasing length, each as an ``INTERMEDIATE`` result, then a final one.

        1. the first plan PNE finds; 2. its shortened form (if ``shorten``); 3. the shortest plan of
        the whole tree grown to the node limit (jaxpne's anytime mode), shortened too. A step that
        does not improve on the best plan so far yields nothing.
        """
        _warn_ignored(None, warm_start_plan, timeout)
        start = time.perf_counter()
        refused = self._refusal(problem)
        if refused is not None:
            yield refused
            return
        best, logs, metrics = None, [], {}
        for step, config in (("first", self._params.search_config().replace(anytime=False)),
                             ("anytime", self._params.search_config().replace(anytime=True))):
            try:
                if best is None:
                    converted = _convert(problem)
                outcome = self._plan(converted, config, shorten=False)
            except (PlanningInputError, UnsolvableError) as e:
                yield self._error_result(e, start)
                return
            final = self._from_outcome(converted, outcome, start, timeout, output_stream)
            logs += final.log_messages or []
            metrics.update({f"{step}_{k}": v for k, v in (final.metrics or {}).items()})
            if not outcome.result.solved:
                if best is None:  # nothing found at all: the first search's verdict is final
                    yield final
                    return
                break
            candidates = [list(outcome.result.plan)]
            if self._params.shortens:
                from jaxpne.planning.shorten import shorten_plan

                candidates.append(list(shorten_plan(converted.task, candidates[0],
                                                    _feasible(outcome)).plan))
            for plan in candidates:
                if best is None or len(plan) < len(best):
                    best = plan
                    yield PlanGenerationResult(Status.INTERMEDIATE, converted.to_up_plan(plan), self.name,
                                               metrics={"L": str(len(plan)), "step": step})
        plan = best
        metrics.update(L=str(len(plan)), engine_internal_time=f"{time.perf_counter() - start:.6f}")
        yield PlanGenerationResult(Status.SOLVED_SATISFICING, converted.to_up_plan(plan), self.name,
                                   metrics=metrics, log_messages=logs)

    # --- shared --------------------------------------------------------------------------------
    def _refusal(self, problem) -> PlanGenerationResult | None:
        if not isinstance(problem, up.model.Problem):
            return self._result(Status.UNSUPPORTED_PROBLEM, None, time.perf_counter(), [LogMessage(
                LogLevel.ERROR, f"jaxpne plans for unified_planning.model.Problem, got {type(problem).__name__}")])
        missing = unsupported_features(problem.kind)
        if missing:
            return self._result(Status.UNSUPPORTED_PROBLEM, None, time.perf_counter(), [LogMessage(
                LogLevel.ERROR, "jaxpne plans classical problems (typing, negative, disjunctive and "
                "quantified conditions, equality, conditional effects, action costs); this problem also "
                f"has {', '.join(missing)}")])
        return None

    def _plan(self, converted, config, shorten: bool):
        from jaxpne.planning.planner import plan_task

        return plan_task(converted.task, config, engine=self._params.engine,
                         use_ar=self._params.action_reduction, shorten=shorten)

    def _error_result(self, error: Exception, start: float) -> PlanGenerationResult:
        if isinstance(error, UnsolvableError):
            return self._result(Status.UNSOLVABLE_PROVEN, None, start, [LogMessage(LogLevel.INFO, str(error))])
        return self._result(Status.UNSUPPORTED_PROBLEM, None, start, [LogMessage(
            LogLevel.ERROR, f"jaxpne's front end refused the PDDL written for this problem: {error}")])

    def _from_outcome(self, converted, outcome, start: float, timeout, output_stream) -> PlanGenerationResult:
        r = outcome.result
        report = outcome.human_report()
        if output_stream is not None:
            output_stream.write(report + "\n")
        logs = [LogMessage(LogLevel.INFO, f"note: {n}") for n in converted.task.notes]
        logs.append(LogMessage(LogLevel.INFO, outcome.figures_line()))
        if outcome.kinematic_check:
            logs.append(LogMessage(LogLevel.INFO, outcome.kinematic_check))
        metrics = _metrics(outcome)
        elapsed = time.perf_counter() - start
        if r.solved:
            return self._result(Status.SOLVED_SATISFICING, converted.to_up_plan(outcome.plan), start, logs, metrics)
        if timeout is not None and elapsed > timeout:
            status = Status.TIMEOUT
        elif r.reason == "exhausted":
            status = Status.UNSOLVABLE_PROVEN
            logs.append(LogMessage(LogLevel.INFO, "every node of the search tree was expanded without "
                                   "reaching the goal" + (" (with the kinematically feasible actions)"
                                                          if outcome.reduction is not None else "")))
        else:
            status = Status.UNSOLVABLE_INCOMPLETELY
            logs.append(LogMessage(LogLevel.INFO, f"node limit {r.config.max_nodes} reached; a larger "
                                   "max_nodes or beta may find a plan"))
        return self._result(status, None, start, logs, metrics)

    def _result(self, status, plan, start, logs, metrics=None) -> PlanGenerationResult:
        metrics = dict(metrics or {})
        metrics["engine_internal_time"] = f"{time.perf_counter() - start:.6f}"
        return PlanGenerationResult(status, plan, self.name, metrics=metrics, log_messages=logs)


def _convert(problem):
    from jaxpne.apps.upf.convert import task_from_problem

    return task_from_problem(problem)


def _feasible(outcome):
    return outcome.reduction.feasible_actions if outcome.reduction is not None else None


def _metrics(outcome) -> dict[str, str]:
    """Search statistics as UP metrics (strings, as UP's ``PlanGenerationResult`` declares them)."""
    r = outcome.result
    out = {"reason": r.reason, "D": r.D, "expansions": r.num_expansions, "max_subgoals": r.max_subgoals,
           "num_subgoals": r.num_subgoals, "A": r.A, "I": r.I, "T_L": f"{r.T_L:.6f}",
           "compile_time_s": f"{r.compile_time_s:.6f}", "search_engine": r.engine,
           "ground_actions": outcome.task.num_actions, "atoms": outcome.task.num_atoms,
           "action_reduction": outcome.reduction is not None}
    if r.solved:
        out["L"] = len(outcome.plan)
        out["L_search"] = r.L
        out["cost"] = cost_value(outcome.task.plan_cost(outcome.plan))
    if outcome.shortening is not None:
        out["removed_by_cycles"] = outcome.shortening.removed_by_cycles
        out["removed_by_elimination"] = outcome.shortening.removed_by_elimination
    return {k: str(v) for k, v in out.items()}


def _warn_ignored(heuristic, warm_start_plan, timeout) -> None:
    # UP asks an engine to warn about arguments it does not use.
    if heuristic is not None:
        warnings.warn("jaxpne ignores the heuristic argument (PNE uses sub-goal counts)", stacklevel=3)
    if warm_start_plan is not None:
        warnings.warn("jaxpne ignores warm_start_plan", stacklevel=3)
    if timeout is not None:
        if not (isinstance(timeout, (int, float)) and math.isfinite(timeout) and timeout > 0):
            raise UPValueError(f"timeout must be a positive number of seconds, got {timeout!r}")
        warnings.warn("jaxpne cannot interrupt its compiled search loop: the timeout is checked after "
                      "the search (bound the search with the max_nodes parameter)", stacklevel=3)


__all__ = ["JaxpneEngine", "ENGINE_NAME", "supported_kind", "unsupported_features"]

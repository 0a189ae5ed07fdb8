"""Closed-loop execution (``jaxpne execute``): plan, act in a world that fails, observe, replan.

The simulated world fails as the failure model says (a failed action leaves the state unchanged),
drawing its outcomes from its own seeded NumPy stream (``PCG64`` keyed by the world seed), which is
unrelated to the planner's counter-based outcome hash: the planner cannot foresee the world's draws.

After every action the observed state is compared with the state the plan predicts (the state of the
next node on the plan's path in the search tree: a step that failed in the tree predicts no change).
On a difference:

* ``scratch``: search again, from the observed state, with a fresh tree (the next planner seed);
* ``reuse``: keep the last tree's plan path; if the observed state is the state of a node on it,
  execution resumes at the deepest such node (the subtree under it holds the rest of the plan, so no
  search is needed); otherwise search from scratch as above.

A run ends when the goal holds (success) or with a reason: no plan from the observed state within
the node limit (after ``search_tries`` planner seeds), the goal proved unreachable from it (relaxed
reachability over the kept actions), or the step limit.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from jaxpne.core.reduction import ActionReduction
from jaxpne.search import SearchConfig, SearchResult, outcomes, run_search, run_search_batch
from jaxpne.core.task import Task

POLICIES = ("reuse", "scratch")
WORLD_STREAM = 0x0E0C  # second word of the world's seed sequence: a stream apart from any planner's


@dataclass
class RunRecord:
    """One closed-loop run."""

    success: bool
    reason: str
    actions: int  # actions executed (failed ones included)
    first_plan_length: int  # L of the first plan (0 if none)
    world_failures: int  # actions the world failed
    replans: int  # searches after the first one
    resumed: int  # deviations answered by resuming on the kept plan path (reuse)
    nodes: list[int] = field(default_factory=list)  # D of every search of the run
    time_s: float = 0.0

    @property
    def extra_actions(self) -> int:
        return self.actions - self.first_plan_length


def predicted_states(task: Task, state: np.ndarray, result: SearchResult) -> np.ndarray:
    """``uint32[L + 1, W]``: the states of the plan's nodes, from ``state`` (failed tree steps keep it)."""
    failed = set(outcomes.failed_steps(task, result.config, result.plan_nodes, list(result.plan)))
    states = [state]
    for k, a in enumerate(result.plan):
        states.append(states[-1] if k in failed else task.successor(states[-1], a))
    return np.array(states, dtype=np.uint32)


class World:
    """The simulated world: applies an action, failing it with the model's probability."""

    def __init__(self, task: Task, model: outcomes.FailureModel, seed: int):
        by_schema = dict(model)
        self.task = task
        self.fail_probability = np.array([by_schema.get(s, 0.0) for s in task.action_schemas])
        self.rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), WORLD_STREAM])))

    def act(self, state: np.ndarray, action: int) -> tuple[np.ndarray, bool]:
        """(next state, whether the action failed); the action must be applicable."""
        if not self.task.applicable_mask(state)[action]:
            raise RuntimeError(f"execution: {self.task.action_names[action]} is not applicable (a bug)")
        if self.rng.random() < self.fail_probability[action]:
            return state, True
        return self.task.successor(state, action), False


def _planner_seed(base: int, run: int, search: int) -> int:
    return (int(base) + 7919 * run + 104729 * search) % 2**32


def _search_from(task, state, config, reduction, engine, tries, run, searches):
    """(result, D of each try) of the first solved search from ``state``, or (last unsolved, Ds)."""
    at = dataclasses.replace(task, init=state.copy())
    nodes = []
    for t in range(tries):
        cfg = config.replace(seed=_planner_seed(config.seed or 0, run, searches + t))
        result = run_search(at, cfg, reduction, engine=engine)
        nodes.append(result.num_nodes)
        if result.solved:
            return result, nodes
    return result, nodes


def execute_run(task: Task, reduction: ActionReduction | None, config: SearchConfig,
                world_model: outcomes.FailureModel, policy: str, run: int, world_seed: int,
                first: SearchResult | None = None, engine: str = "jax", search_tries: int = 3,
                max_steps: int | None = None) -> RunRecord:
    """One closed-loop run; ``first``: the first plan if already searched (a batch), else searched here."""
    if policy not in POLICIES:
        raise ValueError(f"policy must be one of {POLICIES}, got {policy!r}")
    start = time.perf_counter()
    world = World(task, world_model, _planner_seed(world_seed, run, 0) ^ 0x5EED)
    keep = reduction.feasible_actions if reduction is not None else None
    state = task.init.copy()
    record = RunRecord(False, "", 0, 0, 0, 0, 0)
    if first is None:
        first, nodes = _search_from(task, state, config, reduction, engine, search_tries, run, 0)
    else:
        nodes = [first.num_nodes]
    record.nodes += nodes
    result = first
    record.first_plan_length = first.plan_length if first.solved else 0
    limit = max_steps if max_steps is not None else 20 * max(first.plan_length, 10) + 100
    while True:
        if not result.solved:
            record.reason = (f"no plan from the observed state within {config.max_nodes} nodes "
                             f"({search_tries} planner seeds)")
            break
        path = predicted_states(task, state, result)
        position = 0
        deviated = False
        while position < len(result.plan):
            if record.actions >= limit:
                break
            state, failed = world.act(state, result.plan[position])
            record.actions += 1
            record.world_failures += failed
            position += 1
            if not np.array_equal(state, path[position]):
                matches = np.flatnonzero((path == state).all(axis=1)) if policy == "reuse" else []
                if len(matches):
                    position = int(matches[-1])  # resume at the deepest node with the observed state
                    record.resumed += 1
                    continue
                deviated = True
                break
        if bool(((state & task.goal) == task.goal).all()):
            record.success, record.reason = True, "goal reached"
            break
        if record.actions >= limit:
            record.reason = f"step limit of {limit} actions reached"
            break
        if not deviated:  # the plan ran out without the goal: cannot happen with a validated plan
            record.reason = "the plan ended without the goal (a bug)"
            break
        at = dataclasses.replace(task, init=state.copy())
        unreachable = task.goal & ~at.relaxed_reachable(keep)
        if unreachable.any():
            record.reason = ("the goal is unreachable from the observed state: "
                             + ", ".join(at.state_atoms(unreachable)))
            break
        record.replans += 1
        result, nodes = _search_from(task, state, config, reduction, engine, search_tries, run,
                                     record.replans * search_tries)
        record.nodes += nodes
    record.time_s = time.perf_counter() - start
    return record


def execute_runs(task: Task, reduction: ActionReduction | None, config: SearchConfig,
                 world_model: outcomes.FailureModel, policy: str, runs: int, world_seed: int = 0,
                 engine: str = "jax", progress: bool = True, search_tries: int = 3) -> list[RunRecord]:
    """``runs`` closed-loop runs; the first plans of all runs are searched as one batch (JAX)."""
    from tqdm import tqdm

    base = config.seed or 0
    firsts = [None] * runs
    if engine == "jax":
        configs = [config.replace(seed=_planner_seed(base, r, 0)) for r in range(runs)]
        batch = run_search_batch(task, configs, reduction)
        firsts = [r if r.solved else None for r in batch]  # an unsolved first try gets more seeds
    records = []
    bar = tqdm(range(runs), desc=f"execute ({policy})", unit="run", disable=not progress, leave=False)
    for r in bar:
        records.append(execute_run(task, reduction, config, world_model, policy, r, world_seed, firsts[r],
                                   engine, search_tries))
        bar.set_postfix(success=f"{np.mean([x.success for x in records]):.0%}")
    return records


def summarize(records: list[RunRecord]) -> dict:
    """Success rate and means over runs (extra actions and replans over the successful runs too)."""
    ok = [r for r in records if r.success]
    all_nodes = [n for r in records for n in r.nodes]
    return {
        "runs": len(records), "successes": len(ok), "success_rate": len(ok) / max(len(records), 1),
        "mean_extra_actions": float(np.mean([r.extra_actions for r in ok])) if ok else None,
        "mean_world_failures": float(np.mean([r.world_failures for r in records])) if records else None,
        "mean_replans": float(np.mean([r.replans for r in records])) if records else None,
        "mean_resumed": float(np.mean([r.resumed for r in records])) if records else None,
        "max_nodes_per_search": max(all_nodes, default=0),
        "mean_time_s": float(np.mean([r.time_s for r in records])) if records else None,
        "failure_reasons": sorted({r.reason for r in records if not r.success}),
    }

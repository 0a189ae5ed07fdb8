"""MCTS with prioritized node expansion: one entry point over three engines.

* ``engine="reference"``: :mod:`jaxpne.search.reference`, plain Python/NumPy, the readable statement
  (the oracle the other two are tested against; a scan over every open node at each iteration).
* ``engine="numpy"``: :mod:`jaxpne.search.numpy_engine`, the reference's loop with an incremental
  selection: the CPU engine for trees too small to pay for JAX's start-up.
* ``engine="jax"``: :mod:`jaxpne.search.jax.kernel` (one jitted loop over fixed-size tree buffers), run
  by :mod:`jaxpne.search.jax.host`.
* ``engine="auto"``: the NumPy engine, up to :func:`auto_numpy_nodes` nodes (without importing
  JAX or compiling); a search that goes on past that runs again on the JAX engine from the start
  (for a dual search, pass by pass: a pass that ended within the share is kept).
  The limit is a node count chosen from measured costs, so that a small tree never pays for JAX's
  start-up and a large one is not left to the slower engine. The engines build the same tree, so the
  result does not depend on which one finished, and the choice depends only on the task, the config
  and the installed JAX backends (never on the machine's load).

All give the same tree, plan, ``D`` and ``A / I`` for the same task and config. Every plan returned is
checked by the plan validator first; an invalid plan raises (it would be a bug).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from jaxpne.search.config import REASON_NODE_LIMIT, REASONS, SearchConfig, SearchResult, accelerator_installed
from jaxpne.search.presets import DEFAULT_ENGINE, ENGINES

if TYPE_CHECKING:  # NumPy-backed types: imported where used, so that the config alone stays light
    from jaxpne.core.reduction import ActionReduction  # (``jaxpne --help`` reads its bounds, docs/performance.md)
    from jaxpne.core.task import Task

__all__ = ["SearchConfig", "SearchResult", "REASONS", "run_search", "run_search_batch", "check_plan"]

# engine="auto" with an accelerator installed: the NumPy engine's share before the search restarts on
# the JAX engine (a tree of 10^4 nodes costs the NumPy engine about what a new process needs to import
# JAX and load the compiled search). Not measured on an accelerator yet; on CPU see auto_numpy_nodes.
AUTO_NUMPY_NODES = 10_000
# The same share on a CPU-only install (auto_numpy_nodes says why).
AUTO_NUMPY_NODES_CPU = 100_000
def auto_numpy_nodes() -> int:
    """The nodes ``engine="auto"`` lets the NumPy engine build before it restarts on the JAX engine.

    A restart throws the NumPy engine's work away and pays JAX's start-up, so the share is about
    where the NumPy engine has spent that start-up (a rent-or-buy rule: never much worse than the
    better choice made in hindsight). On CPU, measured 17 Dec (load ~2, robust mode): the NumPy
    engine (then the reference's default selection) costs 55-180 us per node (gripper prob20 2.4 s
    for 30 271 nodes, blocks-12 13-16 s for 88 558); the JAX engine with its loops as one kernel
    (``compile_cache.enable_whole_loop_kernels``, which the engine turns on when imported) 18-23 us per node
    (0.53 s, 2.04 s), after ~1 s of import, a few s of tracing and 5.5-7 s of compile (~1 s from the
    compile cache). The whole CLI on blocks-12 with a share of 5 * 10^4 nodes: 23.7 s with an empty
    compile cache, 13.4 s warm, against 13.75 s for the NumPy engine alone. So 10^5 nodes, 5-18 s of
    the NumPy engine: a tree that ends below it never imports JAX, a larger one is built at 3-8x the
    NumPy engine's speed (docs/performance.md, "Whole process: engine choice"). With an accelerator
    installed, :data:`AUTO_NUMPY_NODES`.
    """
    return AUTO_NUMPY_NODES if accelerator_installed() else AUTO_NUMPY_NODES_CPU


def check_plan(task: Task, result: SearchResult, reduction: ActionReduction | None = None) -> None:
    """Raise ``AssertionError`` if a solved result's plan fails validation (or an unsolved one has a plan).

    With a reduction, a step using an action that AR removed fails validation too.
    """
    if not result.solved:
        if result.plan:
            raise AssertionError(f"unsolved search returned a plan ({result.engine})")
        return
    from jaxpne.core.validate import validate_plan

    feasible = reduction.feasible_actions if reduction is not None else None
    if result.config.failure:  # stochastic outcomes: the failed steps changed nothing
        from jaxpne.search import outcomes

        failed = outcomes.failed_steps(task, result.config, result.plan_nodes, list(result.plan))
        check = outcomes.validate_with_outcomes(task, list(result.plan), failed, feasible)
    else:
        check = validate_plan(task, list(result.plan), feasible)
    ok, message = bool(check.ok), str(check.message)
    if not ok:
        raise AssertionError(f"{result.engine} search returned an invalid plan: {message}")


def run_search(task: Task, config: SearchConfig = SearchConfig(), reduction: ActionReduction | None = None,
               engine: str = DEFAULT_ENGINE) -> SearchResult:
    """Run one search; the plan is validated before it is returned.

    ``engine``: one of :data:`~jaxpne.search.presets.ENGINES` (see the module docstring).
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine == "reference":
        from jaxpne.search import reference

        result = reference.search(task, config, reduction)
    elif engine == "numpy":
        from jaxpne.search import numpy_engine

        result = numpy_engine.search(task, config, reduction)
    elif engine == "auto" and config.dual:
        from jaxpne.search import common

        # the engine chosen pass by pass: a pruned pass that ends within the NumPy engine's share is not
        # built again on JAX when the complete pass goes past it (one JAX compile, not two: trucks-adl
        # p04, docs/performance.md, "Whole process: engine choice")
        result = common.run_dual(config, lambda cfg: _auto_search(task, cfg, reduction))
    elif engine == "auto":
        result = _auto_search(task, config, reduction)
    else:
        from jaxpne.search.jax import host as jax_search

        (result,) = jax_search.run_jax(task, [config], reduction)
    check_plan(task, result, reduction)
    return result


def _auto_search(task: Task, config: SearchConfig, reduction: ActionReduction | None) -> SearchResult:
    """``engine="auto"`` for one search (one pass of a dual one): the NumPy engine up to
    :func:`auto_numpy_nodes` nodes; a search that goes on past them starts again on the JAX engine."""
    from jaxpne.search import numpy_engine

    share = min(config.max_nodes, auto_numpy_nodes())
    result = numpy_engine.search(task, config.replace(max_nodes=share), reduction)
    if result.reason != REASON_NODE_LIMIT or config.max_nodes <= share:
        result.config = config
        return result
    from jaxpne.search.jax import host as jax_search

    # a tree past the share: the walk from the root compiles one loop instead of one per scanned buffer
    # size, which costs more than the scans would save on such a tree (docs/performance.md, "Compile
    # time against the ladder")
    (result,) = jax_search.run_jax(task, [config], reduction, walk_from=0)
    return result


def run_search_batch(task: Task, configs_or_seeds: Sequence[SearchConfig] | Sequence[int | None],
                     reduction: ActionReduction | None = None, base: SearchConfig = SearchConfig(),
                     batch_mode: str | None = None, devices=None) -> list[SearchResult]:
    """Run many searches of one task in one compiled call (JAX engine), one lane per config.

    ``configs_or_seeds``: ``SearchConfig`` objects, or seeds (ints / ``None``) applied to ``base``.
    Lanes are independent: each equals its single run. ``search_time_s`` of every result is the wall
    time of the whole batch. ``batch_mode``: ``"map"`` (``lax.map``) or ``"vmap"``; default per backend.
    Configs that differ in ``prune_repeated_states`` or ``novelty`` are run as separate compiled calls.
    ``devices``: the lanes are spread over all devices JAX sees (``None``), the first ``n`` (an int)
    or the given devices, each running its lanes as one batch; results are identical to one device
    (:mod:`jaxpne.search.jax.sharding`).
    """
    from jaxpne.search.jax import host as jax_search

    configs = [c if isinstance(c, SearchConfig) else base.replace(seed=None if c is None else int(c))
               for c in configs_or_seeds]
    results: list[SearchResult | None] = [None] * len(configs)
    for static in sorted({(c.prune_repeated_states, c.novelty) for c in configs}):
        idx = [i for i, c in enumerate(configs) if (c.prune_repeated_states, c.novelty) == static]
        for i, r in zip(idx, jax_search.run_jax(task, [configs[i] for i in idx], reduction, batch_mode,
                                                     devices=devices)):
            check_plan(task, r, reduction)
            results[i] = r
    return results  # type: ignore[return-value]


def first_solved(results: Sequence[SearchResult]) -> SearchResult | None:
    """Portfolio helper: the solved result with the fewest nodes (ties: the earliest lane)."""
    solved = [r for r in results if r.solved]
    return min(solved, key=lambda r: r.num_nodes) if solved else None

"""The host side of the JAX engine: shape buckets, packing, compiled-function cache, results.

:func:`run_jax` pads the task to shape buckets (so similar tasks share one compilation), compiles
:func:`jaxpne.search.jax.kernel.search_batch` once per bucket (ahead of time, so compile time is
reported apart from search time) and turns the final state into :class:`SearchResult` objects (by
:func:`jaxpne.search.common.search_result`, as the reference does).

The persistent compilation cache holds compiled code, so it is used only where the user opted in
(``--compile-cache`` or ``JAXPNE_COMPILE_CACHE=1``, read by :mod:`jaxpne.search.jax.compile_cache`).
"""

from __future__ import annotations

import threading
import time

import jax
import numpy as np

from jaxpne.core.reduction import ActionReduction
from jaxpne.core import bits
from jaxpne.search import common, novelty, outcomes, relaxed
from jaxpne.search.jax import compile_cache, sharding
from jaxpne.search.common import ROOT
from jaxpne.search.config import REASONS, SearchConfig
from jaxpne.search.jax.expansion import LaneParams, TaskArrays
from jaxpne.search.jax.kernel import search_batch
from jaxpne.search.jax.spec import WALK_FROM, KernelSpec
from jaxpne.search.jax.tree import field_names


def capacity_ladder(capacity: int, first: int = 4096, factor: int = 2, until: int | None = None) -> tuple[int, ...]:
    """Buffer sizes ``first, first * factor, ...`` below ``capacity`` (and below ``until``, if given),
    then ``capacity`` itself.

    The search passes ``until = walk_from``: the sizes below it select by a scan, whose cost follows
    the buffer, so growing them pays; from ``walk_from`` on selection walks one path, whose cost does
    not depend on the buffer, so the ladder jumps straight to ``capacity``. Every size is one more copy
    of the loop to compile (measured in docs/performance.md, "Compile time against the ladder").
    """
    sizes = []
    size = first
    while size < capacity and (until is None or size < until):
        sizes.append(size)
        size *= factor
    return tuple(sizes) + (capacity,)


def _round_up(x: int, multiple: int) -> int:
    return max(multiple, -(-x // multiple) * multiple)


def shape_buckets(num_actions: int, num_words: int, capacity: int, num_globals: int, globals_per_action: int):
    """Padded sizes ``(A, W, C, G, K)`` so that similar tasks share one compilation."""
    return (_round_up(num_actions, 128), _round_up(num_words, 4), _round_up(capacity, 4096),
            _round_up(num_globals, 64), _round_up(globals_per_action, 4))


def pack_task(task, reduction: ActionReduction | None, buckets, relaxed_atoms: np.ndarray | None = None,
              num_relaxed: int | None = None, recompute: bool = False) -> TaskArrays:
    """The task as arrays; ``relaxed_atoms``: the relaxed plan's atoms (partition "relaxed"), else none;
    ``num_relaxed``: the most ``#r`` counted (default ``|R|``); ``recompute``: with the relaxed task's
    index arrays (option ``relaxed_recompute``)."""
    a_pad, w_pad, c_pad, g_pad, k_pad = buckets
    relaxed_atoms = np.zeros(task.num_words, np.uint32) if relaxed_atoms is None else relaxed_atoms
    a, w = task.num_actions, task.num_words

    def pad2(arr, fill=0):
        out = np.full((a_pad, w_pad), fill, np.uint32)
        out[:a, :w] = arr
        return out

    def pad1(arr, size, fill, dtype):
        out = np.full(size, fill, dtype)
        out[: len(arr)] = arr
        return out

    enabled = pad1(common.enabled_actions(task, reduction), a_pad, False, bool)
    action_globals = np.full((a_pad, k_pad), -1, np.int32)
    global_feasible = np.ones(g_pad, bool)
    if reduction is not None:
        action_globals[:a, : reduction.action_globals.shape[1]] = reduction.action_globals
        global_feasible[: reduction.num_globals] = reduction.global_feasible
    pre_atoms, adders = (relaxed.relaxed_index_arrays(pad2(task.pre_pos), pad2(task.add), 32 * w_pad) if recompute
                         else (np.zeros((1, 1), np.int32), np.zeros((1, 1), np.int32)))
    num_relaxed = len(bits.unpack(relaxed_atoms)) if num_relaxed is None else num_relaxed
    return TaskArrays(pad2(task.pre_pos), pad2(task.pre_neg), pad2(task.add), pad2(task.delete), enabled,
                      pad1(task.init, w_pad, 0, np.uint32), pad1(task.goal, w_pad, 0, np.uint32),
                      action_globals, global_feasible, common.log_table(c_pad + 1),
                      np.int32(common.children_bound(task, reduction)), np.int32(task.num_subgoals),
                      pad1(relaxed_atoms, w_pad, 0, np.uint32), np.int32(num_relaxed), pre_atoms, adders,
                      *pack_extensions(task, a_pad, w_pad))


def pack_extensions(task, a_pad: int, w_pad: int) -> tuple:
    """The conditional effects grouped by action (``[A, E, W]``, E = most effects of one action,
    padded with effects that change nothing) and the axioms (``[R, W]``), as
    :class:`~jaxpne.search.jax.expansion.TaskArrays` holds them; zero-size for a STRIPS task."""
    def widen(arr):
        out = np.zeros(arr.shape[:-1] + (w_pad,), np.uint32)
        out[..., : arr.shape[-1]] = arr
        return out

    counts = np.bincount(task.cond_action, minlength=task.num_actions) if task.has_conditional_effects else [0]
    e_max = _round_up(int(np.max(counts)), 4) if task.has_conditional_effects else 0  # buckets, as A and W
    effects = [np.zeros((a_pad, e_max, w_pad), np.uint32) for _ in range(4)]
    slot = np.zeros(task.num_actions, np.int64)
    for e, a in enumerate(task.cond_action):  # effects keep their order within an action
        for out, arr in zip(effects, (task.cond_pos, task.cond_neg, task.cond_add, task.cond_del)):
            out[a, slot[a], : task.num_words] = arr[e]
        slot[a] += 1
    r, r_pad = len(task.axiom_head), _round_up(len(task.axiom_head), 32) if task.has_axioms else 0
    rules = [np.zeros((r_pad, w_pad), np.uint32) for _ in range(3)]  # padded rules: no layer, no head
    rules[0][:r, : task.num_words], rules[1][:r, : task.num_words] = task.axiom_pos, task.axiom_neg
    rules[2][np.arange(r), task.axiom_head // bits.WORD_BITS] = (
        np.uint32(1) << (task.axiom_head % bits.WORD_BITS).astype(np.uint32))
    layer = np.full(r_pad, -1, np.int32)
    layer[:r] = task.axiom_layer
    layers = int(task.axiom_layer.max()) + 1 if task.has_axioms else 0
    return (*effects, *rules, layer, np.int32(layers), widen(task.derived))


def pad_actions(values: np.ndarray, a_pad: int) -> np.ndarray:
    """``values[A]`` padded with zeros to ``a_pad`` (padded actions never fail)."""
    return np.concatenate([values, np.zeros(a_pad - len(values), values.dtype)])


def lane_partitions(task, cfg: SearchConfig, num_relaxed: int) -> int:
    """Novelty tables the lane ``cfg`` uses (:func:`novelty.num_partitions`)."""
    return novelty.num_partitions(task.num_subgoals, cfg.novelty_partition, num_relaxed, cfg.novelty_buckets,
                                  novelty.table_bytes(cfg.novelty, 1, task.num_atoms, task.num_words),
                                  int(cfg.novelty_table_limit_mb * 2**20))


def pack_lanes(task, configs: list[SearchConfig], buckets, num_relaxed: int = 0) -> LaneParams:
    a_pad, _, c_pad, _, _ = buckets
    rows = []
    for cfg in configs:
        keys = np.arange(a_pad, dtype=np.int32)
        keys[: task.num_actions] = common.sigma_keys(task, cfg.sigma_per_schema)
        # by keyword: thirteen fields of like dtypes, where a positional slip would still compile
        rows.append(LaneParams(
            beta=np.int32(cfg.beta),
            c2=common.c_squared(cfg.c),
            max_nodes=np.int32(cfg.max_nodes),
            seed_mix=common.seed_word(cfg.seed),
            penalty_table=common.penalty_table(cfg.kappa, c_pad + 1),
            action_keys=keys,
            anytime=np.bool_(cfg.anytime),
            fail_threshold=pad_actions(outcomes.failure_thresholds(task, cfg.failure), a_pad),
            novelty_by_level=np.bool_(cfg.novelty_partition == "level"),
            novelty_by_relaxed=np.bool_(cfg.novelty_partition == "relaxed"),
            novelty_partitions=np.int32(lane_partitions(task, cfg, num_relaxed)),
            novelty_count_cap=np.int32(novelty.count_cap_of(cfg.novelty_order)),
            newest_first=np.bool_(cfg.tie_break == "newest"),
        ))
    return LaneParams(*(np.stack(col) for col in zip(*rows)))


_COMPILED: dict = {}
_abandoned: list[threading.Thread] = []  # work left running when a signal stopped the wait


def abandoned_work() -> bool:
    """Whether a signal stopped :func:`interruptible`'s wait for a compile or search. That work cannot
    be stopped, and XLA's own threads may still run it after the Python thread ended (measured: the
    interpreter's shutdown then aborts, exit 134), so the command line then ends the process with
    ``os._exit`` after its own cleanup."""
    return bool(_abandoned)


def interruptible(work):
    """``work()``, run so that SIGINT and SIGTERM still stop the process at once.

    Python runs signal handlers only between the main thread's bytecodes, and XLA's compile and the
    compiled search loop are single C++ calls of tens of seconds (a SIGTERM during the robust loop's
    compile waited 24.6 s for it). In the main thread the call goes to a daemon thread, and the main
    thread waits in short joins, so a signal raises there at once (``KeyboardInterrupt``, or the
    command line's ``SystemExit`` on SIGTERM, whose ``finally`` blocks run); the abandoned work ends
    with the process. Elsewhere (a worker thread) it is called directly.
    """
    if threading.current_thread() is not threading.main_thread():
        return work()
    box: dict = {}

    def run():
        try:
            box["value"] = work()
        except BaseException as err:  # handed to the caller below
            box["error"] = err

    worker = threading.Thread(target=run, name="jaxpne-jax", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.1)
    except BaseException:
        _abandoned.append(worker)
        raise
    if "error" in box:
        raise box["error"]
    return box["value"]


def _compiled(task_arrays: TaskArrays, lanes: LaneParams, spec: KernelSpec, mesh=None):
    """AOT-compiled ``search_batch`` for these shapes and this spec (lanes split over ``mesh`` if
    given, see :mod:`jaxpne.search.jax.sharding`); ``(fn, compile seconds)``."""
    key = (tuple((x.shape, x.dtype.str) for x in (*task_arrays, *lanes)), spec,
           None if mesh is None else tuple(d.id for d in mesh.devices.flat))
    if key in _COMPILED:
        return _COMPILED[key], 0.0
    compile_cache.apply_requested()
    start = time.perf_counter()
    if mesh is None:
        lowered = jax.jit(search_batch, static_argnames="spec").lower(task_arrays, lanes, spec=spec)
        fn = interruptible(lowered.compile)
    else:
        fn = interruptible(lambda: sharding.compile_sharded(task_arrays, lanes, spec, mesh))
    _COMPILED[key] = fn
    return fn, time.perf_counter() - start


def default_batch_mode() -> str:
    """``lax.map`` on CPU (measured faster, see docs/performance.md); ``vmap`` on accelerators."""
    return "map" if jax.default_backend() == "cpu" else "vmap"


def default_walk_from() -> int:
    """``walk_from`` for :func:`run_jax`: 0 (one full-size loop that walks from the root) where XLA:CPU
    compiles the search loop as one kernel (:func:`compile_cache.whole_loop_kernels_requested`),
    else :data:`WALK_FROM` (scanned small buffers first).

    Run op by op, an iteration's cost is the dispatch of its ops, and the scan's few ops beat the
    walk's many on small trees (Table I: b = 8 with AR, 0.048 s against 0.137 s). As one kernel, the
    walk is faster at every size measured (0.011 s against 0.013 s there; 10^5 nodes: 0.13 s
    against 0.21 s), and one loop compiles in a third of the time of the four-loop ladder
    (docs/performance.md, "Cost per expansion").
    """
    return 0 if compile_cache.whole_loop_kernels_requested() and jax.default_backend() == "cpu" else WALK_FROM


def _shared(configs: list[SearchConfig], field: str):
    """The value of ``field`` that every config of one batch must share (it changes the compiled loop)."""
    values = {getattr(c, field) for c in configs}
    if len(values) != 1:
        raise ValueError(f"one batch must share {field} (it changes the compiled loop)")
    return values.pop()


def kernel_inputs(task, configs: list[SearchConfig], reduction: ActionReduction | None = None, *,
            batch_mode: str | None = None, full_tree: bool = False, ladder: bool = True,
            walk_from: int | None = None, capacity: int | None = None) -> tuple[TaskArrays, LaneParams, KernelSpec]:
    """The kernel's inputs for one batch of configs (none of them dual): the task's arrays, the lanes
    and the :class:`KernelSpec`, which is built here alone.

    Refuses a batch whose configs would need different compiled loops, and a novelty table that does
    not fit, before anything is allocated. ``capacity``: the largest buffer (default: what the node
    limit needs); the other options as in :func:`run_jax`.
    """
    if any(c.dual for c in configs):
        raise ValueError("kernel_inputs takes one pass of a dual search (SearchConfig.dual_passes)")
    walk_from = default_walk_from() if walk_from is None else walk_from
    prune_repeated = _shared(configs, "prune_repeated_states")
    width = _shared(configs, "novelty")
    recompute, prune = _shared(configs, "relaxed_recompute"), _shared(configs, "novelty_prune")
    bound = common.children_bound(task, reduction)
    if capacity is None:
        capacity = common.capacity_needed(max(c.max_nodes for c in configs), bound)
    num_globals = reduction.num_globals if reduction is not None else 0
    k = reduction.action_globals.shape[1] if reduction is not None else 1
    buckets = shape_buckets(task.num_actions, task.num_words, capacity, num_globals, k)
    relaxed_atoms = (relaxed.initial_relaxed_atoms(task, common.enabled_actions(task, reduction))
                     if width and any(c.novelty_partition == "relaxed" for c in configs) else None)
    num_relaxed = len(bits.unpack(relaxed_atoms)) if relaxed_atoms is not None else 0
    count_cap = max(novelty.count_cap_of(c.novelty_order) for c in configs)
    if recompute:  # a later state's R may hold any atom (the same bound as the reference's tables)
        num_relaxed = novelty.recomputed_relaxed_bound(width, task.num_subgoals, task.num_atoms, count_cap)
    most = max(lane_partitions(task, c, num_relaxed) for c in configs)
    if width:  # refuse before anything is allocated (the size of the task's table, unpadded)
        novelty.check_key_range(width, task.num_subgoals, num_relaxed, count_cap)
        novelty.check_table_fits(width, most, task.num_atoms, task.num_words,
                                 int(min(c.novelty_table_limit_mb for c in configs) * 2**20))
    task_arrays = pack_task(task, reduction, buckets, relaxed_atoms, num_relaxed if recompute else None, recompute)
    lanes = pack_lanes(task, configs, buckets, num_relaxed)
    first = _round_up(max(4096, 4 * bound), 4096)
    spec = KernelSpec(
        capacities=capacity_ladder(buckets[2], first, until=walk_from) if ladder else (buckets[2],),
        prune_repeated=prune_repeated,
        use_priority=any(c.seed is not None or c.tie_break == "newest" for c in configs),
        walk_from=int(walk_from),
        novelty_width=width,
        num_partitions=_round_up(most, 8) if width else 2,
        num_pairs=novelty.num_pairs(task.num_subgoals, num_relaxed) if relaxed_atoms is not None else 1,
        relaxed_recompute=recompute,
        novelty_prune=prune,
        batch_mode=batch_mode or default_batch_mode(),
        full_tree=full_tree)
    return task_arrays, lanes, spec


def run_jax(task, configs: list[SearchConfig], reduction: ActionReduction | None = None,
            batch_mode: str | None = None, return_trees: bool = False, ladder: bool = True,
            walk_from: int | None = None, devices=None):
    """Run one lane per config; returns ``list[SearchResult]`` (and the final trees, as NumPy, if asked).

    ``ladder``: grow the buffers in steps (faster for small trees); ``False`` = one full-size buffer.
    ``walk_from``: buffers of at least this many slots select by the walk, smaller ones by a scan
    (0 = always the walk: one loop, one full-size buffer; ``None``: :func:`default_walk_from`); the
    choice never changes the result.
    The ladder grows the buffers by doubling up to ``walk_from``, then jumps to the full size.
    ``devices``: spread the lanes over all devices JAX sees (``None``), the first ``n`` (an int) or
    the given ones (:mod:`jaxpne.search.jax.sharding`); never more devices than lanes.
    """
    if not configs:
        return ([], []) if return_trees else []
    if any(c.dual for c in configs):  # two passes per config (common.run_dual), each its own batch of one
        def one(cfg):
            out = run_jax(task, [cfg], reduction, batch_mode, return_trees, ladder, walk_from, devices)
            return (out[0][0], out[1][0]) if return_trees else out[0]

        outs = [common.run_dual(c, one, return_trees) if c.dual else one(c) for c in configs]
        return ([o[0] for o in outs], [o[1] for o in outs]) if return_trees else outs
    task_arrays, lanes, spec = kernel_inputs(task, configs, reduction, batch_mode=batch_mode, full_tree=return_trees,
                                       ladder=ladder, walk_from=walk_from)
    devs = sharding.lane_devices(devices)[: len(configs)]
    if len(devs) > 1:
        mesh = sharding.lane_mesh(devs)
        lanes = sharding.pad_lanes(lanes, len(devs))  # padding lanes' results are never read
        fn, compile_s = _compiled(task_arrays, lanes, spec, mesh)
        args = sharding.place(task_arrays, lanes, mesh)
    else:
        fn, compile_s = _compiled(task_arrays, lanes, spec)
        args = jax.device_put((task_arrays, lanes), devs[0])
    start = time.perf_counter()
    out = interruptible(lambda: jax.block_until_ready(fn(*args)))
    wall = time.perf_counter() - start
    results, trees = decode(task, configs, reduction, jax.device_get(out), return_trees, wall, compile_s)
    return (results, trees) if return_trees else results


def decode(task, configs: list[SearchConfig], reduction: ActionReduction | None, out, return_trees: bool,
           wall: float, compile_s: float) -> tuple[list, list]:
    """``(results, trees)`` of a finished batch (``out``: ``search_batch``'s output, on the host)."""
    out, summary = out if return_trees else (None, out)
    if summary.overflow.any():
        raise RuntimeError("JAX search: an expansion overflowed the tree buffer (capacity bug)")
    num_globals = reduction.num_globals if reduction is not None else 0
    results, trees = [], []
    for b, cfg in enumerate(configs):
        goal_node = int(summary.goal_node[b])
        plan, plan_nodes = [], []
        if goal_node >= 0:
            j = goal_node
            while j != ROOT:
                plan.append(int(summary.action[b, j]))
                plan_nodes.append(j)
                j = int(summary.parent[b, j])
            plan.reverse()
            plan_nodes = [ROOT] + plan_nodes[::-1]
        # the padded global actions (beyond num_globals) are never seen: no action needs them
        results.append(common.search_result(
            task, cfg, reduction, "jax", goal_node=goal_node, plan=plan, plan_nodes=plan_nodes,
            reason=REASONS[int(summary.reason[b])], num_nodes=summary.size[b], num_expansions=summary.expansions[b],
            max_subgoals=summary.max_subgoals[b], seen_globals=summary.seen_globals[b][:num_globals],
            search_time_s=wall, compile_time_s=compile_s))
        if return_trees:
            d = int(out.tree.size[b])
            trees.append({name: np.asarray(getattr(out.tree, name)[b])[:d]
                          for name in field_names() if name != "size"})
            trees[-1]["states"] = trees[-1]["states"][:, : task.num_words]
    return results, trees

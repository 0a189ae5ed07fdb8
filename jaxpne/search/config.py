"""Search settings and results shared by both engines.

``SearchConfig()`` is plain UCT with the paper's constants (Sec. IV): ``beta = 0``, ``c = sqrt(2)``,
``kappa = 3``, node limit ``3 * 10**4``, deterministic tie-break by node index; ``beta >= 1`` is PNE.
The named presets (the paper's PNE, plain UCT, the robust mode) live in :mod:`jaxpne.search.presets`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field

from jaxpne.core.errors import InvalidValueError
from jaxpne.search import presets

# Bounds of the settings. Node counts, levels and bridging counters are int32 in the JAX engine, and
# the tree holds max_nodes - 1 + A slots, so the node limit stays well below 2**31. c enters UCT as
# c ** 2 in float32; kappa as sigma ** kappa, which saturates at float32's largest value beyond ~16.
MAX_NODES = 2**31 - 2**24
MAX_BETA = 2**20
MAX_C = 1e6
MAX_KAPPA = 16.0
MAX_BUCKETS = 2**20  # novelty tables of the "relaxed" partition


def _is_int(x) -> bool:
    return isinstance(x, numbers.Integral) and not isinstance(x, bool)


def _is_real(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class SearchConfig:
    """Settings of one search.

    Attributes:
      beta: bridging factor (0 = plain UCT, no priority levels).
      c: UCT exploration constant.
      kappa: exponent of the action-repetition term ``sigma ** kappa`` (prioritized nodes only).
      max_nodes: node limit ``D_max``; a node is expanded only while the tree holds fewer nodes.
      seed: ``None`` = ties go to the lowest node index; an int = ties go to the node with the largest
        pseudo-random priority ``hash(seed, node index)`` (see :func:`jaxpne.search.common.tiebreak_priority`).
      tie_break: ``"index"`` (the paper's: ties go to the lowest node index, or with a ``seed`` to the
        largest pseudo-random priority) or ``"newest"`` (beyond the paper: ties of key and UCT go to
        the newest node, the highest index, whatever the seed; the seed then only draws stochastic
        outcomes): inside a plateau of equal keys the search goes on from the node it just made
        instead of breadth-first (docs/search.md, "Which nodes are off the plan").
      sigma_per_schema: beyond the paper: count repetitions of the action *schema* for ``sigma``
        instead of the ground action.
      prune_repeated_states: beyond the paper: do not create a child whose state equals the state of
        one of its ancestors (the expanded node included).
      anytime: beyond the paper: do not stop at the first goal node; goal nodes are never expanded,
        the search runs to the node limit (or exhaustion) and returns the shortest plan found
        (ties: the goal node created first).
      failure: stochastic outcomes (paper Sec. III-D): ``((schema, f), ...)``, the action schemas that
        fail with probability ``f`` and then leave the state unchanged (:mod:`jaxpne.search.outcomes`);
        ``()`` = deterministic.
      novelty: beyond the paper: width-based PNE. ``0`` = the paper's selection (highest level, then
        UCT); ``1`` or ``2`` = open nodes are ordered by their novelty of that width first (a node that
        makes an atom, or a pair of atoms, true for the first time in its partition), then by true
        goal atoms, then by level, then UCT (:func:`jaxpne.search.novelty.selection_key`). Nothing
        is pruned: nodes that are not novel are expanded last, so the search stays complete.
      novelty_partition: ``"subgoals"`` (nodes with the same number of true goal atoms share a
        novelty table), ``"level"`` (nodes of the same priority level do) or ``"relaxed"``
        (BFWS(f5): nodes with the same pair (#g, #r) do, ``#r`` = atoms of the initial state's
        relaxed plan made true on the path, :mod:`jaxpne.search.relaxed`; ``#r`` also orders the
        open nodes, after the goal atoms).
      novelty_order: ``"novelty"`` (the key above: novelty, goal atoms, ``#r``, level; the robust
        preset's) or ``"count"`` (between ``#r`` and the level, more atoms new in the node's table
        first, counted up to :data:`jaxpne.search.novelty.COUNT_CAP`: a quantified novelty that
        orders the ties of the plain key; docs/search.md, "Which nodes are off the plan").
      novelty_buckets: partition ``"relaxed"``: the most tables (at least ``N + 2``); pairs get
        them in the order they first occur, later pairs share them (less novel, never pruned).
      novelty_table_limit_mb: the most memory the novelty tables may take; a task whose width-2
        table is larger is refused before anything is allocated (naming the size).
      novelty_prune: beyond the paper, as LAPKT's 1-BFWS: a child whose novelty is above 1 is not
        created (it is rated, and recorded in its table, first). Incomplete: a search that runs dry
        proves nothing. Needs ``novelty > 0``, ``beta == 0`` and a partition other than ``"level"``
        (the novelty is rated before the level rule would need the kept children).
      relaxed_recompute: partition ``"relaxed"``, as LAPKT's BFWS(f5) keeps ``R``: a node with more
        true goal atoms than its parent gets the relaxed plan of its own state, and the ``#r`` of its
        descendants counts that plan's atoms made true on the path below it (until the next such
        node); without it ``R`` is the initial state's for every node. ``#r`` is then counted up to
        :func:`jaxpne.search.novelty.recomputed_relaxed_bound`.
      dual: beyond the paper, as LAPKT's DUAL-BFWS: first the same settings with ``novelty=1``,
        ``beta=0`` and ``novelty_prune`` (a fast, greedy, incomplete pass), and only if that finds no plan the
        search itself from the root (complete). The result counts the nodes, expansions and time of
        both passes; each pass has ``max_nodes``.

    Named presets (:mod:`jaxpne.search.presets`): ``SearchConfig.for_mode("paper")`` is the paper's
    PNE, ``"uct"`` plain UCT (``SearchConfig()``), ``"robust"`` (:meth:`robust`, ``--mode robust``)
    width-based PNE for tasks the paper's settings were not shaped for.
    """

    beta: int = 0
    c: float = math.sqrt(2.0)
    kappa: float = 3.0
    max_nodes: int = 30_000
    seed: int | None = None
    tie_break: str = "index"
    sigma_per_schema: bool = False
    prune_repeated_states: bool = False
    anytime: bool = False
    failure: tuple[tuple[str, float], ...] = ()
    novelty: int = 0
    novelty_partition: str = "subgoals"
    novelty_order: str = "novelty"
    novelty_table_limit_mb: float = 1024.0
    novelty_buckets: int = 512
    novelty_prune: bool = False
    relaxed_recompute: bool = False
    dual: bool = False

    @classmethod
    def robust(cls, **overrides) -> "SearchConfig":
        """Width-based PNE as measured best on the development benchmarks (docs/search.md, "Robust mode")."""
        return cls.for_mode("robust", **overrides)

    @classmethod
    def dual_preset(cls, **overrides) -> "SearchConfig":
        """The robust preset in LAPKT's dual configuration, ``R`` recomputed as BFWS(f5) does
        (``--mode dual``, the command line's default; docs/search.md, "Closing the gap to BFWS")."""
        return cls.for_mode("dual", **overrides)

    @classmethod
    def for_mode(cls, mode: str, **overrides) -> "SearchConfig":
        """The preset named ``mode`` (one of :data:`jaxpne.search.presets.MODES`) with ``overrides`` applied."""
        if mode not in presets.PRESETS:
            raise ValueError(f"mode must be one of {presets.MODES}, got {mode!r}")
        return cls(**{**presets.PRESETS[mode], **overrides})

    @property
    def mode(self) -> str:
        """The preset this config searches like (:func:`jaxpne.search.presets.mode_of`)."""
        return presets.mode_of(self)

    def __post_init__(self):
        # Each bound keeps the engines' int32 / float32 arithmetic exact (see jaxpne/search/common.py);
        # the CLI checks the same bounds on its options (jaxpne/apps/cmd/arg_types.py).
        def bad(name, why):
            raise InvalidValueError(f"{why}, got {getattr(self, name)!r}", f"SearchConfig.{name}")

        if not _is_int(self.beta) or not 0 <= self.beta <= MAX_BETA:
            bad("beta", f"beta must be an integer from 0 to {MAX_BETA}")
        if not _is_int(self.max_nodes) or not 1 <= self.max_nodes <= MAX_NODES:
            bad("max_nodes", f"max_nodes must be an integer from 1 to {MAX_NODES}")
        if self.seed is not None and (not _is_int(self.seed) or not 0 <= self.seed < 2**32):
            bad("seed", "seed must be None or an integer in [0, 2**32)")
        if not _is_real(self.c) or not 0 <= self.c <= MAX_C:
            bad("c", f"c must be a finite number from 0 to {MAX_C:g}")
        if not _is_real(self.kappa) or not 0 <= self.kappa <= MAX_KAPPA:
            bad("kappa", f"kappa must be a finite number from 0 to {MAX_KAPPA:g}")
        object.__setattr__(self, "failure", tuple((str(s), float(f)) for s, f in self.failure))
        if any(not 0.0 <= f < 1.0 for _, f in self.failure):  # NaN fails this too
            bad("failure", "failure probabilities must be in [0, 1)")
        if self.novelty not in (0, 1, 2):
            bad("novelty", "novelty must be 0 (off), 1 or 2")
        if self.novelty_partition not in ("subgoals", "level", "relaxed"):
            bad("novelty_partition", "novelty_partition must be 'subgoals', 'level' or 'relaxed'")
        if self.tie_break not in ("index", "newest"):
            bad("tie_break", "tie_break must be 'index' or 'newest'")
        if self.novelty_order not in ("novelty", "count"):
            bad("novelty_order", "novelty_order must be 'novelty' or 'count'")
        if not _is_int(self.novelty_buckets) or not 1 <= self.novelty_buckets <= MAX_BUCKETS:
            bad("novelty_buckets", f"novelty_buckets must be an integer from 1 to {MAX_BUCKETS}")
        if not _is_real(self.novelty_table_limit_mb) or not self.novelty_table_limit_mb > 0:
            bad("novelty_table_limit_mb", "novelty_table_limit_mb must be a positive finite number")
        if self.novelty_prune and (self.novelty == 0 or self.beta != 0 or self.novelty_partition == "level"):
            bad("novelty_prune", "novelty_prune needs novelty > 0, beta = 0 and a novelty_partition other than 'level'")
        if self.dual and (self.novelty == 0 or self.novelty_partition == "level"):
            bad("dual", "dual needs novelty > 0 and a novelty_partition other than 'level'")
        if self.relaxed_recompute and (self.novelty == 0 or self.novelty_partition != "relaxed"):
            bad("relaxed_recompute", "relaxed_recompute needs novelty > 0 and novelty_partition 'relaxed'")
        if self.novelty_prune and self.dual:
            bad("dual", "dual runs its own pruned pass; it cannot be combined with novelty_prune")

    def dual_passes(self) -> tuple["SearchConfig", "SearchConfig"]:
        """``dual``: the pruned first pass (novelty 1, plain UCT inside a key) and the complete second
        one, these settings as given (neither of them dual)."""
        return self.replace(dual=False, novelty=1, novelty_prune=True, beta=0), self.replace(dual=False)

    def replace(self, **changes) -> "SearchConfig":
        return SearchConfig(**{**asdict(self), **changes})



REASON_GOAL = "goal"
REASON_NODE_LIMIT = "node_limit"
REASON_EXHAUSTED = "exhausted"
REASONS = (REASON_GOAL, REASON_NODE_LIMIT, REASON_EXHAUSTED)  # index = the JAX engine's reason code


@dataclass
class SearchResult:
    """What a search returns (the paper's table columns plus bookkeeping).

    Attributes:
      solved: a node whose state holds every goal atom was created.
      reason: ``"goal"``, ``"node_limit"`` or ``"exhausted"`` (no open node left).
      plan: ground-action indices from the initial state to the goal (empty if unsolved).
      plan_names: the same actions in IPC syntax.
      num_nodes: ``D``, nodes in the tree when the search stopped (root included).
      plan_length: ``L``.
      num_globals_seen: ``A``, distinct global actions among the applicable actions of expanded nodes.
      num_infeasible_seen: ``I``, those of them that are infeasible.
      search_time_s: ``T_L`` (for the JAX engine: warm run time, compilation excluded).
      reduction_time_s: ``T_A`` as reported by the action reduction (0 without one).
      max_subgoals: most sub-goals true in any state of the tree.
      num_subgoals: ``N``.
      num_expansions: nodes expanded.
      engine: ``"reference"``, ``"numpy"`` or ``"jax"`` (``"auto"`` reports the one that finished).
      compile_time_s: JAX only: time spent tracing/compiling (or loading from the cache) for this call.
      plan_nodes: the tree nodes of the plan, root to goal node (empty if unsolved).
    """

    solved: bool
    reason: str
    plan: list[int]
    plan_names: list[str]
    num_nodes: int
    plan_length: int
    num_globals_seen: int
    num_infeasible_seen: int
    search_time_s: float
    reduction_time_s: float
    max_subgoals: int
    num_subgoals: int
    num_expansions: int
    engine: str
    config: SearchConfig = field(default_factory=SearchConfig)
    compile_time_s: float = 0.0
    plan_nodes: list[int] = field(default_factory=list)
    first_pass_nodes: int = 0  # config.dual: the nodes of the pruned first pass (counted in num_nodes)

    # The paper's letters, for readers of Table I.
    @property
    def D(self) -> int:
        return self.num_nodes

    @property
    def L(self) -> int:
        return self.plan_length

    @property
    def A(self) -> int:
        return self.num_globals_seen

    @property
    def I(self) -> int:  # noqa: E743 - the paper's name
        return self.num_infeasible_seen

    @property
    def T_L(self) -> float:
        return self.search_time_s

    def to_dict(self) -> dict:
        out = asdict(self)
        # "plan" holds the action names, as plan files do (jaxpne validate and replay read them);
        # the ground-action indices are "plan_indices" ("plan_names" is kept for older readers).
        out["plan"] = list(self.plan_names)
        out["plan_indices"] = list(self.plan)
        out["config"] = asdict(self.config)
        out.update(D=self.D, L=self.L, A=self.A, I=self.I, T_L=self.T_L, T_A=self.reduction_time_s)
        return out


# Packages that give JAX a backend other than the CPU (CUDA / ROCm plugins live in jax_plugins).
ACCELERATOR_MODULES = ("jax_plugins", "libtpu")


def accelerator_installed() -> bool:
    """Whether JAX could run on something other than the CPU here: a JAX plugin package or libtpu is
    installed and ``JAX_PLATFORMS`` does not say ``cpu``. Read from the installed packages (a few ms),
    without importing JAX (1-2 s)."""
    import importlib.util
    import os

    if os.environ.get("JAX_PLATFORMS", "").strip().lower() == "cpu":
        return False
    return any(importlib.util.find_spec(name) is not None for name in ACCELERATOR_MODULES)

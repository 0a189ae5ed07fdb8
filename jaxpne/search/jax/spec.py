"""The kernel's one static argument: what shapes the compiled search loop, as a frozen, hashable value.

Everything else the kernel reads is an array (the task's, :class:`~jaxpne.search.jax.expansion.TaskArrays`,
and each lane's, :class:`~jaxpne.search.jax.expansion.LaneParams`), so lanes that differ only there
share one compilation; two searches with equal specs (and array shapes) run the same compiled loop.
:func:`jaxpne.search.jax.host.kernel_inputs` builds the spec from the configs, the task and the backend: it
is built there alone, and the kernel never reads a config.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

# Buffers of at least this many slots select by the walk, smaller ones by a scan. A scan costs about
# the buffer size, the walk about depth x children per step: on the bearing task (depth up to ~90)
# they break even near 3 * 10^4 slots (docs/performance.md, "Selection").
WALK_FROM = 32768


@dataclass(frozen=True)
class KernelSpec:
    """The static settings of one compiled ``search_batch`` (each field changes the traced loop)."""

    capacities: tuple[int, ...]  # increasing buffer sizes (the ladder); the last holds any tree the node limit allows
    prune_repeated: bool = False  # SearchConfig.prune_repeated_states
    use_priority: bool = False  # some lane breaks ties by a priority (a seed, or tie_break "newest")
    walk_from: int = WALK_FROM  # buffers of at least this many slots select by the walk (0: always)
    novelty_width: int = 0  # SearchConfig.novelty: 0 is the paper's PNE, 1 or 2 width-based PNE
    num_partitions: int = 2  # novelty tables per lane (>= N + 2; padded to a multiple of 8)
    num_pairs: int = 1  # pairs (#g, #r) of the partition "relaxed" (novelty.table_slot), else 1
    relaxed_recompute: bool = False  # SearchConfig.relaxed_recompute
    novelty_prune: bool = False  # SearchConfig.novelty_prune
    batch_mode: str = "map"  # lanes as lax.map ("map", CPU) or vmap ("vmap", accelerators)
    full_tree: bool = False  # return every lane's final state (the trees), not only its summary

    def __post_init__(self):
        if not self.capacities or list(self.capacities) != sorted(set(self.capacities)):
            raise ValueError(f"capacities must be increasing, got {self.capacities}")
        if self.batch_mode not in ("map", "vmap"):
            raise ValueError(f"batch_mode must be 'map' or 'vmap', got {self.batch_mode!r}")

    @property
    def keeps_relaxed_per_node(self) -> bool:
        """``#r`` kept per node (either option): the children are rated before they are written."""
        return self.relaxed_recompute or self.novelty_prune

    def replace(self, **changes) -> "KernelSpec":
        return dataclasses.replace(self, **changes)

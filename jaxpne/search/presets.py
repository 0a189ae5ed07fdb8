"""Named search settings: the one home of each preset's numbers, the engines and the defaults.

A preset is a set of :class:`~jaxpne.search.config.SearchConfig` fields over the dataclass defaults,
which are plain UCT (``beta = 0``, no novelty, ``c = sqrt 2``, ``kappa = 3``). The command line
(``jaxpne plan --mode``), the unified-planning engine (``params={"mode": ...}``) and the sweep take
their mode names, defaults and engine names from here; explicit values override a preset's.
"""

from __future__ import annotations

# The paper's PNE (Sec. IV, Table I's beta = 5 column): bridging factor 5, node limit D_max = 3 * 10^4.
PAPER = {"beta": 5, "max_nodes": 30_000}
# Plain UCT (Table I's beta = 0 column): the dataclass defaults.
UCT = {"beta": 0, "max_nodes": 30_000}
# Width-based PNE for tasks nobody shaped the paper's settings for (docs/search.md, "Robust mode").
ROBUST = {"beta": 0, "novelty": 2, "novelty_partition": "relaxed", "max_nodes": 1_000_000}

# The robust mode in LAPKT's dual configuration (1-BFWS with novelty-1 pruning first, then the complete
# search), R recomputed where #g grows as BFWS(f5) keeps it (docs/search.md, "Closing the gap to BFWS").
DUAL = {**ROBUST, "dual": True, "relaxed_recompute": True}

PRESETS: dict[str, dict] = {"dual": DUAL, "robust": ROBUST, "paper": PAPER, "uct": UCT}
MODES = tuple(PRESETS)
# The command line's mode when none is given: the one that solved the most of the IPC sets and the
# bearing readings (docs/search.md, "Closing the gap to BFWS"); the paper's settings are --mode paper.
DEFAULT_MODE = "dual"

# Planner options per mode: not search settings (the search never reads them), so not in SearchConfig.
# shorten: post-process a found plan (jaxpne.planning.shorten); the robust mode's plans are far from
# shortest, the paper's are what Table I reports.
SHORTEN_BY_DEFAULT = {"dual": True, "robust": True, "paper": False, "uct": False}

# The search settings a user sets by name (CLI flags --name-with-dashes, UP params, sweep grids).
USER_SETTINGS = ("beta", "c", "kappa", "max_nodes", "seed", "prune_repeated_states", "sigma_per_schema", "anytime")

ENGINES = ("auto", "jax", "numpy", "reference")
DEFAULT_ENGINE = "auto"  # the NumPy engine for small trees, then JAX (jaxpne.search.auto_numpy_nodes)


def mode_of(config) -> str:
    """The preset a config belongs to by what it searches with: dual, robust (novelty), paper (beta > 0) or uct."""
    if config.dual:
        return "dual"
    if config.novelty > 0:
        return "robust"
    return "paper" if config.beta > 0 else "uct"

"""jaxpne: multi-goal task planning by MCTS with prioritized node expansion (PNE), in JAX."""

__version__ = "0.1.0"

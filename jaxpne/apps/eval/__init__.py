"""Evaluation: the paper's Table I, the stochastic claim, peer planners, generated doc sections, the search-tree picture."""

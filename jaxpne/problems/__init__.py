"""Problems the project ships: the paper's bearing task and its readings, and generators of classic STRIPS domains. Imports :mod:`jaxpne.core` and :mod:`jaxpne.pddl`."""

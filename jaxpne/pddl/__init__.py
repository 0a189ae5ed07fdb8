"""PDDL in and out: parse (on the maintained ``pddl`` library), check, ground to a :class:`~jaxpne.core.task.Task`, the task cache, grounded PDDL out. Imports only :mod:`jaxpne.core`."""

"""Action reduction (AR, paper Sec. III-F): the contract between kinematics and the search.

Each ground action depends on zero or more *global actions* (a robot reaching a place with a grasp).
A global action found kinematically infeasible removes every ground action that depends on it, in
the whole tree. The search needs only the arrays below; :mod:`jaxpne.planning.kinematic_reduction` builds them
from the IK verdicts of ``kinematics/``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class ActionReduction:
    """Ground action -> global actions, and which global actions are feasible.

    Attributes:
      global_names: ``[G]`` names of the global actions, e.g. ``"r1@t1-s3/top"``.
      action_globals: ``int32[A, K]`` global-action indices each ground action needs, ``-1`` padded
        (``K >= 1``; an action that needs none has a row of ``-1``).
      global_feasible: ``bool[G]`` IK verdict per global action.
      solve_time_s: ``T_A``, seconds spent deciding feasibility (the batched IK solve).
      global_clear: ``[G]`` per global action the places that must hold no bearing for it (the
        state-dependent collision level; empty: no condition). The search does not read it: the
        planner turns it into negative preconditions of the task (:func:`jaxpne.planning.kinematic_reduction.conditioned_task`).
    """

    global_names: tuple[str, ...]
    action_globals: np.ndarray
    global_feasible: np.ndarray
    solve_time_s: float = 0.0
    global_clear: tuple[tuple[str, ...], ...] = ()

    def __post_init__(self):
        g = len(self.global_names)
        if self.action_globals.ndim != 2 or self.action_globals.dtype != np.int32:
            raise ValueError(f"action_globals must be int32[A, K], got {self.action_globals.dtype}{list(self.action_globals.shape)}")
        if self.global_feasible.shape != (g,) or self.global_feasible.dtype != np.bool_:
            raise ValueError(f"global_feasible must be bool[{g}], got {self.global_feasible.dtype}{list(self.global_feasible.shape)}")
        if self.action_globals.size and (self.action_globals.max() >= g or self.action_globals.min() < -1):
            raise ValueError("action_globals holds an index outside [-1, G)")

        if self.global_clear and len(self.global_clear) != g:
            raise ValueError(f"global_clear must have {g} entries, got {len(self.global_clear)}")

    @property
    def num_conditioned(self) -> int:
        """Global actions feasible only with some places clear (the state-dependent collision level)."""
        return sum(1 for g, c in enumerate(self.global_clear) if c and self.global_feasible[g])

    @property
    def num_globals(self) -> int:
        return len(self.global_names)

    @property
    def feasible_actions(self) -> np.ndarray:
        """``bool[A]``: ground actions whose global actions are all feasible."""
        padded = np.append(self.global_feasible, True)  # index -1 -> the padding entry, always True
        return padded[self.action_globals].all(axis=1)

    def globals_of(self, actions: np.ndarray) -> np.ndarray:
        """``bool[G]``: global actions needed by any of the ground actions flagged in ``bool[A]``."""
        out = np.zeros(self.num_globals + 1, dtype=bool)
        out[self.action_globals[np.asarray(actions, dtype=bool)].ravel()] = True
        return out[:-1]

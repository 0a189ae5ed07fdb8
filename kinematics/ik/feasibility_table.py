"""The feasibility table of a scene's global actions (what :func:`kinematics.ik.batched_ik.solve_feasibility`
returns and caches): per global action its verdict, chosen candidate and joint solution."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class FeasibilityTable:
    """IK verdict per global action (a global action is feasible iff one of its candidate targets is).

    Attributes:
      names: ``[G]`` global-action names, e.g. ``"r1@t1-s3/top"``.
      robots: ``[G]`` robot of each global action.
      targets: ``float64[G, 4, 4]`` the *chosen* candidate's tool0 target in the robot's base_link
        frame: the first feasible candidate in the scene's yaw order, else the one with the smallest
        normalised error (``pos_err / pos_tol + rot_err / rot_tol``).
      feasible: ``bool[G]``; q: ``float64[G, D]`` joint solution (D: the most joints of the arms solved, NaN-padded) for the chosen target (best retry,
        also when infeasible).
      pos_err, rot_err: ``float64[G]`` errors of ``q`` against the chosen target (m, rad).
      time_s: seconds of the batched solve of all candidates (``T_A``; the cached load time when
        ``from_cache``); building the solver (once per process and settings) is not included.
      from_cache: the verdicts were read from the disk cache.
      settings: the solver settings.
      candidate: ``int64[G]`` index of the chosen candidate in its global action's ``yaw_deg``.
      candidate_yaw_deg: ``float64[G, K]`` candidate spins (deg), NaN-padded to the largest K.
      candidate_feasible: ``bool[G, K]`` verdict per candidate (False-padded).
      candidate_solved: ``bool[G, K]`` candidates that went through the IK solve (the others were
        beyond the reach bound, see ``SolverSettings.prune_beyond_reach``, or padding).
    """

    names: tuple[str, ...]
    robots: tuple[str, ...]
    targets: np.ndarray
    feasible: np.ndarray
    q: np.ndarray
    pos_err: np.ndarray
    rot_err: np.ndarray
    time_s: float
    from_cache: bool
    settings: object  # kinematics.ik.batched_ik.SolverSettings
    candidate: np.ndarray | None = None
    candidate_yaw_deg: np.ndarray | None = None
    candidate_feasible: np.ndarray | None = None
    candidate_solved: np.ndarray | None = None

    @property
    def num_infeasible(self) -> int:
        return int((~self.feasible).sum())

    @property
    def yaw_deg(self) -> np.ndarray:
        """``float64[G]`` spin (deg) of the chosen candidate."""
        return self.candidate_yaw_deg[np.arange(len(self.names)), self.candidate]

    @property
    def num_candidates(self) -> int:
        """Candidate targets of all global actions."""
        return int((~np.isnan(self.candidate_yaw_deg)).sum())

    @property
    def num_solved(self) -> int:
        """Candidate targets that went through the one batched IK call (the rest: beyond reach)."""
        return int(self.candidate_solved.sum())

    def by_name(self) -> dict[str, bool]:
        return dict(zip(self.names, self.feasible.tolist()))

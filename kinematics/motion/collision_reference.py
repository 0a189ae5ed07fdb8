"""The plain statement of the batched collision check: every checked pair of a
:class:`kinematics.motion.collision.Checker` through coal, no broad phase (the tests compare the two)."""

from __future__ import annotations

import numpy as np

from kinematics.motion.collision import Checker, _collide


def first_collision_reference(checker: Checker, q: np.ndarray, margin: float = 0.0) -> list[tuple[str, str] | None]:
    """The plain statement of :meth:`Checker.first_collision`: every checked pair through coal, no broad phase."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    frames = checker.frames(q)
    out = []
    for n in range(len(q)):
        hit = None
        for i in checker.floor_bodies:
            if _collide(checker.mov[i].geometry, checker._body_pose(frames, n, i), checker.model.floor, np.eye(4), margin):
                hit = (checker.mov[i].part, "work-surface")
                break
        for i, j, both in ([] if hit else checker.pairs):
            other = (checker.mov[j].geometry, checker._body_pose(frames, n, j)) if both else \
                (checker.stat[j].geometry, checker.stat[j].offset)
            if _collide(checker.mov[i].geometry, checker._body_pose(frames, n, i), *other, margin):
                hit = (checker.mov[i].part, checker.mov[j].part if both else checker.stat[j].part)
                break
        out.append(hit)
    return out

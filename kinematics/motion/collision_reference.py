"""The plain statement of the batched collision check: every checked pair of a
:class:`kinematics.motion.collision.Checker` through coal, no broad phase (the tests compare the two),
and the independent re-check of executed trajectories (:func:`recheck_path`).

:func:`first_collision_spheres` is the same plain loop with one cut that is exact by construction:
a pair whose bounding spheres (each body's ``radius`` round its centre holds it) are farther apart
than the margin cannot touch, so only the other pairs go to coal. It shares the bodies and the pair
rules with the planner's checker (the model of the cell), not its broad phase (no boxes, no sweep over
a batch, no chunks): the closed loop (``jaxpne execute --motion``) re-checks every executed
configuration with it, at most 1 degree apart, in the world where the bearings truly lie.
"""

from __future__ import annotations

import math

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


def first_collision_spheres(checker: Checker, q: np.ndarray, margin: float = 0.0) -> list[tuple[str, str] | None]:
    """:func:`first_collision_reference` (the same answer: free, or the first colliding pair in the
    checker's pair order), with pairs whose bounding spheres stay more than ``margin`` apart skipped."""
    q = np.atleast_2d(np.asarray(q, dtype=np.float64))
    frames = checker.frames(q)
    mov_radius = np.array([b.radius for b in checker.mov])
    stat_radius = np.array([b.radius for b in checker.stat])
    stat_centre = np.array([b.offset[:3, 3] for b in checker.stat]).reshape(-1, 3)
    pairs = checker.pairs
    first = np.array([i for i, _, _ in pairs], dtype=np.int64)
    second = np.array([j for _, j, _ in pairs], dtype=np.int64)
    both = np.array([d for _, _, d in pairs], dtype=bool)
    reach = np.array([mov_radius[i] + (mov_radius[j] if d else stat_radius[j]) for i, j, d in pairs])
    floor_z = checker.model.floor_z
    out = []
    offsets = np.array([b.offset for b in checker.mov]).reshape(-1, 4, 4)
    every = frames[:, checker.mov_robot, checker.mov_frame] @ offsets  # [N, M, 4, 4] body poses
    for n in range(len(q)):
        poses = every[n]
        centres = poses[:, :3, 3]
        hit = None
        for i in checker.floor_bodies:
            if centres[i, 2] - mov_radius[i] <= floor_z + margin and \
                    _collide(checker.mov[i].geometry, poses[i], checker.model.floor, np.eye(4), margin):
                hit = (checker.mov[i].part, "work-surface")
                break
        if hit is None and len(pairs):
            other = np.empty((len(pairs), 3))
            other[both] = centres[second[both]]
            other[~both] = stat_centre[second[~both]]
            near = np.flatnonzero(np.linalg.norm(centres[first] - other, axis=1) <= reach + margin)
            for k in near:
                i, j, dual = pairs[k]
                geometry, pose = (checker.mov[j].geometry, poses[j]) if dual else (checker.stat[j].geometry, checker.stat[j].offset)
                if _collide(checker.mov[i].geometry, poses[i], geometry, pose, margin):
                    hit = (checker.mov[i].part, checker.mov[j].part if dual else checker.stat[j].part)
                    break
        out.append(hit)
    return out


def interpolate_path(path: np.ndarray, resolution_deg: float) -> np.ndarray:
    """``[M, D]``: the polyline ``path[K, D]`` with every segment cut so that no joint changes more than
    ``resolution_deg`` between neighbours (the waypoints included, each once)."""
    path = np.atleast_2d(np.asarray(path, dtype=np.float64))
    step = math.radians(resolution_deg)
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(float(np.max(np.abs(b - a))) / step)))
        out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    return np.concatenate(out)


def recheck_path(checker: Checker, path: np.ndarray, resolution_deg: float = 1.0, margin: float = 0.0):
    """``(first hit or None, configurations checked)`` along the polyline ``path``, every configuration
    at most ``resolution_deg`` apart through :func:`first_collision_spheres`; a hit is
    ``(configuration index, q, pair)``."""
    q = interpolate_path(path, resolution_deg)
    for n, hit in enumerate(first_collision_spheres(checker, q, margin)):
        if hit is not None:
            return (n, q[n], hit), n + 1
    return None, len(q)

"""Collision model of the cell, checked by coal (the maintained successor of FCL), batched over configurations.

Bodies (every one a coal primitive built from geometry the project already has):

* per robot: the UR3e link primitives of :data:`kinematics.model.ur3e.LINK_GEOMETRY` on the URDF link frames,
  the gripper primitives of the scene (on ``tool0``), and a held bearing (on ``tool0``);
* the cell: the work surface (a half-space at the top of the drawn work-surface slab), the tables, the
  other surfaces (inspection table, conveyor), the camera bodies, and the bearings at rest.

Bodies are grouped by *part* (``r1:forearm_link``, ``r1:gripper``, ``t1``, ``be2``); a collision is
reported as a pair of parts. Excluded pairs: parts of one robot at most one link apart in the chain
(the joint between them always touches), the base and the work surface it stands on, a held bearing
and its holder's gripper and wrist, and whatever a caller allows (the gripper and the bearing it is
grasping, see :mod:`kinematics.motion.step_motion`).

Batching: :meth:`Checker.first_collision` takes ``q[N, D]`` (D = 6 per moving robot). Forward kinematics
is one vectorised NumPy product per joint (:mod:`kinematics.motion.collision_bodies`); each body carries a
bounding sphere and a world AABB (from its oriented half extents). For a batch, the pairs whose boxes
are apart over the whole batch (each moving body's box swept over the N configurations) are dropped
first: they fail the box test at every configuration, so this changes no answer, it only shrinks the
next step; one vectorised sphere and box test over the remaining pairs of all N configurations
(``[N, P]``) leaves only the pairs that may touch; coal decides those exactly (``coal.collide``).
:func:`kinematics.motion.collision_reference.first_collision_reference` is the plain loop (every checked pair
through coal, no broad phase) the tests compare it with.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import coal
import numpy as np

from kinematics.motion.collision_bodies import (GRIPPER, LINKS, TOOL, Body, _body, bearing_primitive, cell_bodies,
                                         link_poses, robot_bodies, self_pair_excluded)
from kinematics.cell.scene import Scene

WORK_SURFACE_DEPTH = 0.02  # the work surface's top is this far below z = 0 (tables lie on it, see scene_graph)


def _transform(m: np.ndarray):
    return coal.Transform3s(np.ascontiguousarray(m[:3, :3]), np.ascontiguousarray(m[:3, 3]))


_IDENTITY = _transform(np.eye(4))
CHECKER_CACHE = 256  # checkers a model keeps (each holds its pairs and static transforms)
SWEEP_MIN = 8  # from this many configurations on, pairs apart over the whole batch are dropped first
SWEEP_SLACK = 1e-9  # m: that sweep test keeps every pair within rounding of the exact box test's bound


_REQUESTS: dict[float, "coal.CollisionRequest"] = {}


_RESULT = coal.CollisionResult()  # cleared before each test (coal.collide only adds contacts to it)


def _request(margin: float):
    req = _REQUESTS.get(margin)
    if req is None:  # one request per margin (a request is only read by coal.collide)
        req = _REQUESTS[margin] = coal.CollisionRequest()
        req.security_margin = margin
    return req


def _collide(g1, m1, g2, m2, margin: float) -> bool:
    """Exact test of two primitives at ``[4, 4]`` poses (or ready ``coal.Transform3s``)."""
    req = _request(margin)
    t1 = m1 if isinstance(m1, coal.Transform3s) else _transform(m1)
    t2 = m2 if isinstance(m2, coal.Transform3s) else _transform(m2)
    return coal.collide(g1, t1, g2, t2, req, coal.CollisionResult()) > 0


@dataclass(frozen=True, eq=False)
class Attachment:
    """A bearing held by ``robot`` at ``offset[4, 4]`` (tool0 -> bearing centre frame, z = its axis)."""

    robot: str
    bearing: str
    offset: np.ndarray


class CollisionModel:
    """The cell's bodies (built once per scene); :meth:`checker` fixes one situation to check in."""

    def __init__(self, scene: Scene, obstacles=()):
        """``obstacles``: extra ``(name, Primitive, world pose [4, 4])`` bodies of the cell."""
        self.scene = scene
        self.robots = {name: robot_bodies(scene, name) for name in scene.robots}
        self.cell = cell_bodies(scene) + [_body(name, None, -1, np.asarray(pose, dtype=np.float64) @ p.origin, p)
                                          for name, p, pose in obstacles]
        self.floor_z = -WORK_SURFACE_DEPTH
        self.floor = coal.Halfspace(np.array([0.0, 0.0, 1.0]), self.floor_z)  # solid: z <= floor_z
        self.bearing = bearing_primitive(scene)
        self.default_touching = self._default_touching()
        self._checkers: dict = {}

    def _default_touching(self) -> frozenset:
        """Link pairs of one arm that touch at q = 0 although not adjacent (MoveIt's "default" pairs: the
        gripper on the flange meets the end of the wrist-2 tube): excluded like adjacent ones."""
        robot = next(iter(self.scene.robots))
        bodies = self.world_bodies(robot, np.zeros(6))
        out = set()
        for a, b in itertools.combinations(bodies, 2):
            if a.part != b.part and not self_pair_excluded(a.part, b.part) and \
                    _collide(a.geometry, a.offset, b.geometry, b.offset, 0.0):
                out.add(frozenset((a.part.split(":", 1)[1], b.part.split(":", 1)[1])))
        return frozenset(out)

    def bearing_body(self, name: str, owner: str | None, frame: int, offset: np.ndarray) -> Body:
        return _body(name, owner, frame, offset, self.bearing)

    def world_bodies(self, robot: str, q: np.ndarray) -> list[Body]:
        """``robot``'s bodies at ``q[6]`` as world-fixed bodies (the arm standing still)."""
        frames = self.scene.robots[robot].base @ link_poses(np.asarray(q, dtype=np.float64)[None])[0]
        return [Body(b.part, None, -1, frames[b.frame] @ b.offset, b.geometry, b.radius, b.half) for b in self.robots[robot]]

    def checker(self, moving, fixed_q=None, held=(), resting=None, allowed=()) -> "Checker":
        """Check ``moving`` robots (joint vector = their q in this order) against everything else.

        ``fixed_q``: robot -> ``q[6]`` of each robot standing still; ``held``: :class:`Attachment` s
        (of moving or standing robots); ``resting``: bearing -> world pose ``[4, 4]`` of the bearings
        not held; ``allowed``: pairs of parts that may touch (e.g. a gripper and the bearing it grasps).
        """
        moving = tuple(moving)
        fixed_q = dict(fixed_q or {})
        key = (moving, tuple((r, np.asarray(q, dtype=np.float64).tobytes()) for r, q in sorted(fixed_q.items())),
               tuple((a.robot, a.bearing, np.asarray(a.offset).tobytes()) for a in held),
               tuple((n, np.asarray(p).tobytes()) for n, p in sorted((resting or {}).items())),
               frozenset(frozenset(p) for p in allowed))
        if key not in self._checkers:  # the same situation is asked for again and again within a step
            if len(self._checkers) >= CHECKER_CACHE:
                self._checkers.clear()
            self._checkers[key] = self._checker(moving, fixed_q, held, resting, allowed)
        return self._checkers[key]

    def _checker(self, moving, fixed_q, held, resting, allowed) -> "Checker":
        unknown = [r for r in (*moving, *fixed_q) if r not in self.scene.robots]
        if unknown or set(moving) & set(fixed_q):
            raise ValueError(f"collision check: bad robot set moving={moving} fixed={sorted(fixed_q)}")
        tool = LINKS.index(TOOL)
        mov, stat = [], list(self.cell)
        for robot in moving:
            mov += [(moving.index(robot), b) for b in self.robots[robot]]
        for robot, q in fixed_q.items():
            stat += self.world_bodies(robot, q)
        for att in held:
            if att.robot in moving:
                mov.append((moving.index(att.robot), self.bearing_body(att.bearing, att.robot, tool, att.offset)))
            elif att.robot in fixed_q:
                frames = self.scene.robots[att.robot].base @ link_poses(np.asarray(fixed_q[att.robot])[None])[0]
                stat.append(self.bearing_body(att.bearing, None, -1, frames[tool] @ att.offset))
        for name, pose in (resting or {}).items():
            stat.append(self.bearing_body(name, None, -1, pose))
        holders = {att.bearing: att.robot for att in held}
        allowed = {frozenset(p) for p in allowed}
        for robot, r in self.scene.robots.items():
            allowed |= {frozenset(f"{robot}:{link}" for link in pair) for pair in self.default_touching}
            allowed |= {frozenset(f"{robot}:{link}" for link in pair) for pair in r.allowed_collisions}  # the scene's list
        return Checker(self, moving, mov, stat, holders, allowed)


def _robot_of(part: str, holders: dict[str, str]) -> str | None:
    return part.split(":", 1)[0] if ":" in part else holders.get(part)


def pair_checked(a: str, b: str, holders: dict[str, str], allowed: set) -> bool:
    """Whether parts ``a`` and ``b`` are checked against each other (see the module docstring)."""
    if a == b or frozenset((a, b)) in allowed:
        return False
    ra, rb = _robot_of(a, holders), _robot_of(b, holders)
    if ra is None or ra != rb:
        return True
    if ":" in a and ":" in b:
        return not self_pair_excluded(a, b)
    link = (b if ":" in b else a).split(":", 1)[1]  # a held bearing and a part of its holder
    return link not in (GRIPPER, "wrist_3_link")


def _checked(a: str, b: str, holders: dict[str, str], allowed: set) -> bool:
    """:func:`pair_checked`, a part of the cell ``b`` (the common case) decided without the rules of
    one robot's parts: checked unless allowed."""
    if ":" not in b and b not in holders:  # a part of the cell
        return a != b and frozenset((a, b)) not in allowed
    return pair_checked(a, b, holders, allowed)


@functools.lru_cache(maxsize=CHECKER_CACHE)
def _checked_pairs(mov: tuple, stat: tuple, holders: tuple, allowed: frozenset) -> list:
    """``(i, j, both)``: the checked pairs of moving body ``i`` and static body ``j`` (``both`` False) or
    moving body ``j`` (True), by part names alone (cached: the situations of a step share them)."""
    holders = dict(holders)
    return [(i, j, False) for i, j in itertools.product(range(len(mov)), range(len(stat)))
            if _checked(mov[i], stat[j], holders, allowed)] + \
        [(i, j, True) for i, j in itertools.combinations(range(len(mov)), 2)
         if pair_checked(mov[i], mov[j], holders, allowed)]


class Checker:
    """One situation: which robots move, what stands still, what is held, which pairs may touch."""

    def __init__(self, model: CollisionModel, moving, mov, stat, holders, allowed):
        self.model, self.moving, self.holders, self.allowed = model, moving, holders, allowed
        self.dof = 6 * len(moving)
        self.bases = np.stack([model.scene.robots[r].base for r in moving]) if moving else np.zeros((0, 4, 4))
        self.mov_robot = np.array([k for k, _ in mov], dtype=np.int64)
        self.mov = [b for _, b in mov]
        self.stat = stat
        self.pairs = _checked_pairs(tuple(b.part for b in self.mov), tuple(b.part for b in stat),
                                    tuple(sorted(holders.items())), frozenset(allowed))
        self.floor_bodies = [i for i, b in enumerate(self.mov) if b.part.split(":")[-1] != "base_link_inertia"]
        # broad phase: a bounding sphere and a world AABB per body; pairs split into moving-static and
        # moving-moving (a pair goes to coal only where both overlap)
        self.mov_frame = np.array([b.frame for b in self.mov], dtype=np.int64)
        self.mov_offset = np.array([b.offset for b in self.mov]).reshape(-1, 4, 4)
        self.mov_centre = np.array([b.offset[:3, 3] for b in self.mov]).reshape(-1, 3)  # in its link frame
        self.mov_radius = np.array([b.radius for b in self.mov])
        static = [(k, i, j) for k, (i, j, both) in enumerate(self.pairs) if not both]
        dual = [(k, i, j) for k, (i, j, both) in enumerate(self.pairs) if both]
        self.static_pairs = np.array(static, dtype=np.int64).reshape(-1, 3)
        self.dual_pairs = np.array(dual, dtype=np.int64).reshape(-1, 3)
        stat_centre = np.array([b.offset[:3, 3] for b in stat]).reshape(-1, 3)
        stat_radius = np.array([b.radius for b in stat])
        self.static_centre = stat_centre[self.static_pairs[:, 2]]
        self.static_reach = self.mov_radius[self.static_pairs[:, 1]] + stat_radius[self.static_pairs[:, 2]]
        self.dual_reach = self.mov_radius[self.dual_pairs[:, 1]] + self.mov_radius[self.dual_pairs[:, 2]]
        self.mov_half = np.array([b.offset[:3, :3] for b in self.mov]).reshape(-1, 3, 3), \
            np.array([b.half for b in self.mov]).reshape(-1, 3)  # (rotation in the link frame, half extents)
        stat_extent = np.array([np.abs(b.offset[:3, :3]) @ b.half for b in stat]).reshape(-1, 3)  # world AABB
        self.static_extent = stat_extent[self.static_pairs[:, 2]]
        self.stat_transform = [_transform(b.offset) for b in stat]
        self.floor_mask = np.zeros(len(self.mov), dtype=bool)
        self.floor_mask[self.floor_bodies] = True
        self.known_paths: dict = {}  # polyline -> its check_path answer in this situation (kinematics.motion.transit)

    def frames(self, q: np.ndarray) -> np.ndarray:
        """``q[N, D]`` -> ``[N, R, L, 4, 4]`` world link frames of the moving robots."""
        q = np.asarray(q, dtype=np.float64).reshape(len(q), len(self.moving), 6)
        return np.stack([self.bases[k] @ link_poses(q[:, k]) for k in range(len(self.moving))], axis=1)

    def _body_pose(self, frames, n, i):
        b = self.mov[i]
        return frames[n, self.mov_robot[i], b.frame] @ b.offset

    def first_collision(self, q: np.ndarray, margin: float = 0.0, stop: bool = False) -> list[tuple[str, str] | None]:
        """Per configuration ``q[N, D]``: ``None`` if collision-free, else the first colliding pair of parts.

        ``stop``: give up after the first colliding configuration (the later ones are then left ``None``:
        for "is the whole batch free", see :meth:`first_hit`)."""
        q = np.atleast_2d(np.asarray(q, dtype=np.float64))
        if q.shape[1] != self.dof:
            raise ValueError(f"collision check: q has {q.shape[1]} joints, the moving robots {self.moving} have {self.dof}")
        n = len(q)
        body_frames, cent, extent = self.body_boxes(q)
        sp, dp = self.static_pairs, self.dual_pairs
        ks, kd = self.swept_pairs(cent, extent, margin) if n >= SWEEP_MIN else (slice(None), slice(None))
        sp, dp, a = sp[ks], dp[kd], sp[ks, 1]
        diff = cent[:, a] - self.static_centre[ks]
        near_static = (np.einsum("npi,npi->np", diff, diff) <= (self.static_reach[ks] + margin) ** 2) & \
            np.all(np.abs(diff) <= extent[:, a] + self.static_extent[ks] + margin, axis=-1)  # [N, Ps]
        diff = cent[:, dp[:, 1]] - cent[:, dp[:, 2]]
        near_dual = (np.einsum("npi,npi->np", diff, diff) <= (self.dual_reach[kd] + margin) ** 2) & \
            np.all(np.abs(diff) <= extent[:, dp[:, 1]] + extent[:, dp[:, 2]] + margin, axis=-1)  # [N, Pd]
        low = (cent[..., 2] - extent[..., 2] <= self.model.floor_z + margin) & self.floor_mask  # [N, B]
        out: list[tuple[str, str] | None] = [None] * n
        busy = np.flatnonzero(near_static.any(axis=1) | near_dual.any(axis=1) | low.any(axis=1))
        poses = body_frames[busy] @ self.mov_offset  # [K, B, 4, 4] world poses of the moving bodies
        rotations, translations = np.ascontiguousarray(poses[..., :3, :3]), np.ascontiguousarray(poses[..., :3, 3])
        for m, k in enumerate(busy.tolist()):  # only configurations with a pair the broad phase could not rule out
            candidates = sp[near_static[k], 0].tolist() + dp[near_dual[k], 0].tolist()
            out[k] = self._narrow(rotations[m], translations[m], candidates, np.flatnonzero(low[k]).tolist(), margin)
            if stop and out[k] is not None:
                break
        return out

    def body_boxes(self, q: np.ndarray):
        """``q[N, D]`` -> the moving bodies' link frames ``[N, B, 4, 4]``, box centres ``[N, B, 3]`` and
        world AABB half sizes ``[N, B, 3]``."""
        frames = self.frames(q)
        body_frames = frames[:, self.mov_robot, self.mov_frame]  # [N, B, 4, 4]
        cent = np.matmul(body_frames[..., :3, :3], self.mov_centre[None, :, :, None])[..., 0] + body_frames[..., :3, 3]
        rot = body_frames[..., :3, :3] @ self.mov_half[0][None]  # [N, B, 3, 3] body axes in world
        return body_frames, cent, np.einsum("nbij,bj->nbi", np.abs(rot), self.mov_half[1])

    def swept_pairs(self, cent: np.ndarray, extent: np.ndarray, margin: float):
        """Indices into :attr:`static_pairs` and :attr:`dual_pairs` of the pairs whose world boxes (centres
        ``cent[N, B, 3]``, half sizes ``extent[N, B, 3]``), each swept over the N configurations, come
        within ``margin`` (and :data:`SWEEP_SLACK`): the others fail the box test at every configuration."""
        sp, dp, slack = self.static_pairs, self.dual_pairs, margin + SWEEP_SLACK
        lo, hi = (cent - extent).min(axis=0), (cent + extent).max(axis=0)  # [B, 3] swept AABB per body
        reach = self.static_extent + slack
        ks = np.flatnonzero(np.all((lo[sp[:, 1]] <= self.static_centre + reach) &
                                   (self.static_centre - reach <= hi[sp[:, 1]]), axis=1))
        kd = np.flatnonzero(np.all((lo[dp[:, 1]] <= hi[dp[:, 2]] + slack) & (lo[dp[:, 2]] <= hi[dp[:, 1]] + slack),
                                   axis=1))
        return ks, kd

    def first_hit(self, q: np.ndarray, margin: float = 0.0, chunk: int = 64) -> tuple[int, tuple[str, str]] | None:
        """``(index, pair)`` of the first colliding configuration of ``q[N, D]``, or ``None`` if all are free.

        Checked ``chunk`` configurations at a time, in order: a blocked segment stops at the chunk of
        its first collision instead of paying the broad phase of the whole segment (same answer)."""
        for start in range(0, len(q), chunk):
            for k, hit in enumerate(self.first_collision(q[start:start + chunk], margin, stop=True)):
                if hit is not None:
                    return start + k, hit
        return None

    def _narrow(self, rotations, translations, pair_ids, floor_bodies, margin):
        """The first colliding pair among ``pair_ids`` (and the work surface) with the moving bodies at
        world rotations ``[B, 3, 3]`` and translations ``[B, 3]`` (contiguous), else ``None``."""
        req, res, collide, transform = _request(margin), _RESULT, coal.collide, coal.Transform3s
        poses = {}  # body -> its coal transform in this configuration, built once
        for i in floor_bodies:
            poses[i] = transform(rotations[i], translations[i])
            res.clear()
            if collide(self.mov[i].geometry, poses[i], self.model.floor, _IDENTITY, req, res):
                return self.mov[i].part, "work-surface"
        for k in pair_ids:
            i, j, both = self.pairs[k]
            if i not in poses:
                poses[i] = transform(rotations[i], translations[i])
            if both:
                if j not in poses:
                    poses[j] = transform(rotations[j], translations[j])
                g2, m2 = self.mov[j].geometry, poses[j]
            else:
                g2, m2 = self.stat[j].geometry, self.stat_transform[j]
            res.clear()
            if collide(self.mov[i].geometry, poses[i], g2, m2, req, res):
                return self.mov[i].part, (self.mov[j] if both else self.stat[j]).part
        return None

    def free(self, q: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """``bool[N]``: configuration collision-free (every configuration decided)."""
        return np.array([c is None for c in self.first_collision(q, margin)], dtype=bool)

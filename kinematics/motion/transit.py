"""Collision-free joint paths for one robot: straight segments checked at a joint resolution, and OMPL
queries (RRT-Connect by default) with a batched segment validator and path simplification.

Used by :mod:`kinematics.motion.step_motion` for the transit of each step; ``settings`` is its ``MotionSettings``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from kinematics.model import ur3e
from kinematics.motion.collision import Checker


def interpolate(a: np.ndarray, b: np.ndarray, resolution_rad: float) -> np.ndarray:
    """``[M, D]`` configurations from ``a`` to ``b`` (both included), no joint changing more than
    ``resolution_rad`` between neighbours."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    n = max(1, int(math.ceil(np.max(np.abs(b - a)) / resolution_rad)))
    return a + np.linspace(0.0, 1.0, n + 1)[:, None] * (b - a)


def check_path(checker: Checker, path: np.ndarray, resolution_deg: float, margin: float = 0.0):
    """First collision along the polyline ``path[K, D]`` checked at ``resolution_deg``: ``(segment,
    configuration, pair)`` or ``None``, and the number of configurations checked.

    A polyline checked before in the same situation (``checker``) is answered from what that check
    found (:attr:`Checker.known_paths`): a step checks its approach line when it chooses the grasp and
    again after its transit, a handover its retreats when it pairs the grasps and again when it moves."""
    path = np.asarray(path, dtype=np.float64)
    key = (path.tobytes(), path.shape, resolution_deg, margin)
    known = checker.known_paths.get(key)
    if known is None:
        known = checker.known_paths[key] = _check_path(checker, path, resolution_deg, margin)
    return known


def _check_path(checker: Checker, path: np.ndarray, resolution_deg: float, margin: float):
    count = 0
    for k in range(len(path) - 1):
        q = interpolate(path[k], path[k + 1], math.radians(resolution_deg))
        hit = checker.first_hit(q, margin)
        count += len(q)
        if hit is not None:
            return (k, q[hit[0]], hit[1]), count
    return None, count


COARSE_STRIDE = 8  # the segment validator checks every 8th configuration of an edge first

PLANNERS = ("rrtconnect", "rrt", "rrt-goal", "bitrrt", "prm")
GOAL_BIAS = 0.3  # rrt-goal: RRT steering at the goal in 30 % of its samples (OMPL's RRT default: 5 %)


def _planner(og, si, name: str):
    if name == "rrtconnect":
        return og.RRTConnect(si)
    if name in ("rrt", "rrt-goal"):
        planner = og.RRT(si)
        if name == "rrt-goal":
            planner.setGoalBias(GOAL_BIAS)
        return planner
    if name == "bitrrt":
        return og.BiTRRT(si)
    if name == "prm":
        return og.PRM(si)
    raise ValueError(f"unknown planner {name!r} (known: {', '.join(PLANNERS)})")


def plan_transit(checker: Checker, q_start, q_goal, settings: MotionSettings, seed: int):
    """Collision-free joint path ``[K, 6]`` from ``q_start`` to ``q_goal`` for the one moving robot of
    ``checker`` (OMPL), or ``(None, pair)`` with the pair that blocks the start, the goal or the query."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    q_start, q_goal = np.asarray(q_start, dtype=np.float64), np.asarray(q_goal, dtype=np.float64)
    margin = settings.margin_m
    if checker.first_collision(np.stack([q_start, q_goal]), margin) != [None, None]:
        margin = 0.0  # an end of the query lies within the clearance (it is checked at 0 below)
    for q, what in ((q_start, "start"), (q_goal, "approach")):
        hit = checker.first_collision(q[None])[0]
        if hit is not None:
            return None, (hit, f"the {what} configuration is in collision"), 0
    direct, count = check_path(checker, np.stack([q_start, q_goal]), settings.resolution_deg, margin)
    if direct is None:
        return np.stack([q_start, q_goal]), None, count
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(1 + seed)  # before any RNG of this query is created (OMPL takes 0 as 'no seed')
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    low = np.maximum(np.minimum(q_start, q_goal) - math.pi, ur3e.JOINT_LOWER)
    high = np.minimum(np.maximum(q_start, q_goal) + math.pi, ur3e.JOINT_UPPER)
    for j in range(6):
        bounds.setLow(j, float(low[j]))
        bounds.setHigh(j, float(high[j]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    si = setup.getSpaceInformation()
    counter = [count]
    resolution = math.radians(settings.resolution_deg)

    def state_q(s):
        return np.array([s[j] for j in range(6)])

    setup.setStateValidityChecker(lambda s: checker.first_collision(state_q(s)[None], margin)[0] is None)

    class SegmentValidator(ob.MotionValidator):  # one batched check per segment instead of per state
        def checkMotion(self, s1, s2, *rest):
            q = interpolate(state_q(s1), state_q(s2), resolution)
            counter[0] += len(q)
            # every 8th configuration first: a blocked edge is found in the first chunk (same verdict)
            coarse = np.arange(0, len(q), COARSE_STRIDE)
            return checker.first_hit(q[np.concatenate([coarse, np.setdiff1d(np.arange(len(q)), coarse)])],
                                     margin) is None

    validator = SegmentValidator(si)
    si.setMotionValidator(validator)
    start, goal = space.allocState(), space.allocState()
    for j in range(6):
        start[j], goal[j] = float(q_start[j]), float(q_goal[j])
    setup.setStartAndGoalStates(start, goal)
    setup.setPlanner(_planner(og, si, settings.planner))
    # stop on a budget of checked configurations, not on time: the result does not depend on the load
    budget, deadline = counter[0] + settings.max_checks, time.perf_counter() + settings.plan_time_s
    solved = setup.solve(ob.PlannerTerminationCondition(
        lambda: counter[0] > budget or time.perf_counter() > deadline))
    if not solved or str(solved) != "Exact solution":
        return None, (direct[2], f"no path within {settings.max_checks} checked configurations, the straight line"), \
            counter[0]
    path = setup.getSolutionPath()
    simplifier = og.PathSimplifier(si)
    for _ in range(settings.simplify_rounds):
        simplifier.reduceVertices(path)
        simplifier.collapseCloseVertices(path)
    simplifier.reduceVertices(path)
    out = np.array([state_q(path.getState(i)) for i in range(path.getStateCount())])
    del simplifier, path, setup, validator, si, space  # free the OMPL objects before returning
    return out, None, counter[0]

"""Action reduction levels beyond the grasp pose: ``grasp`` (the IK table alone, the default and Table I),
``approach`` and ``collision``.

* ``grasp``: a global action is feasible iff one of its candidate grasp poses passes the IK rule
  (:func:`kinematics.ik.solve_feasibility`).
* ``approach``: and, for that candidate, an approach (= retreat) pose of :func:`kinematics.motion.approach_poses`
  has a closed-form IK solution on the same branch family as a grasp solution (joints within 90 deg),
  so the arm can come in and back out along the grasp direction.
* ``collision``: and some such (grasp, approach) pair is collision-free in the cell with the other
  robot at home: the approach configuration strictly, the straight approach segment with the contacts
  :mod:`kinematics.motion` allows (the gripper and wrist on the support surface of the place), with a
  bearing lying on every other spot of the place's table (:func:`neighbour_bearings`). Where bearings
  lie depends on the state and AR is state-independent, so the level takes the worst state, every
  neighbour present: conservative (it may remove an action a state with empty neighbours would
  allow, never keeps one a state with neighbours forbids at the grasp). It is needed: the two-jaw
  gripper's jaws reach 4.6 cm off the grasp axis and its body is 9 cm wide, while the 8 cm spot pitch
  leaves 4.4 cm from a bearing's centre to its neighbour's rim, so no side grasp at a table spot
  with a neighbour is collision-free at any spin (docs/motion.md).

Every candidate spin the IK table found feasible is tried, in the listed order; the verdicts are exact
for the closed-form IK (no sampling), so the levels are deterministic.
"""

from __future__ import annotations

import math

import numpy as np

from kinematics import transforms as tf
from kinematics.collision import CollisionModel
from kinematics.motion import MotionPlanningError, MotionSettings, StepRequest, choose_grasps, grasp_candidates

AR_LEVELS = ("grasp", "approach", "collision")
HOME_Q = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])  # the playback's home


def support_of(scene, place: str) -> str | None:
    """The table or surface a place lies on (``t1-s3`` -> ``t1``, ``hi`` -> ``hi``), else ``None``."""
    for name in scene.tables:
        if place.startswith(f"{name}-s"):
            return name
    return place if place in scene.surfaces else None


TOP_SPINS_DEG = (0.0, 90.0, -90.0, 180.0)  # extra spins of a top grasp about the tool axis (wrist 3 alone)


def feasible_candidates(global_action, table, i: int) -> np.ndarray:
    """``[K', 4, 4]`` the IK-feasible candidate targets (in base_link) of global action ``i``, the
    table's choice first. A top grasp's candidates are also turned about the tool axis by
    :data:`TOP_SPINS_DEG`: for reachability that is wrist 3 alone (the IK table keeps one), but it turns
    the jaws of a two-jaw gripper away from a neighbouring bearing."""
    order = [int(table.candidate[i])] + [k for k in range(global_action.num_candidates)
                                         if k != table.candidate[i] and table.candidate_feasible[i, k]]
    targets = global_action.candidates_in_base[[k for k in order if table.candidate_feasible[i, k]]]
    if global_action.grasp != "top" or not len(targets):
        return targets
    spins = [tf.make_transform(tf.rot_z(math.radians(a))) for a in TOP_SPINS_DEG]
    return np.stack([t @ spin for t in targets for spin in spins]).reshape(-1, 4, 4)


def neighbour_bearings(scene, place: str, num_spots: int) -> dict:
    """Bearing name -> world pose ``[4, 4]`` of a bearing lying on every spot of ``place``'s table but
    ``place`` itself (``num_spots`` spots per table); empty for a place that is not a table spot."""
    from kinematics.scene import UP

    table = next((t for name, t in scene.tables.items() if place.startswith(f"{name}-s")), None)
    if table is None or place not in {table.spot_name(k) for k in range(1, num_spots + 1)}:
        return {}
    lift = np.array([0.0, 0.0, scene.bearing.width / 2])
    return {f"neighbour@{table.spot_name(k)}": tf.frame_from_z_and_x(np.array(UP), (1.0, 0.0, 0.0),
                                                                       table.spot_surface(k) + lift)
            for k in range(1, num_spots + 1) if table.spot_name(k) != place}


def spots_per_table(scene, gas) -> int:
    """The number of spots per table the global actions ``gas`` were built for."""
    places = {ga.place for ga in gas}
    return max((k for t in scene.tables.values() for k in range(1, len(places) + 1) if t.spot_name(k) in places),
               default=0)


def refine_feasibility(scene, gas, table, level: str, model: CollisionModel | None = None,
                       settings: MotionSettings = MotionSettings(), neighbours: bool = True) -> np.ndarray:
    """``bool[G]``: the verdict of ``level`` per global action of ``gas`` (the IK table's rows).

    ``neighbours=False``: the ``collision`` level without the neighbour bearings (for comparison)."""
    if level not in AR_LEVELS:
        raise ValueError(f"unknown action-reduction level {level!r} (known: {', '.join(AR_LEVELS)})")
    feasible = np.asarray(table.feasible, dtype=bool).copy()
    if level == "grasp":
        return feasible
    model = model or (CollisionModel(scene) if level == "collision" else None)
    num_spots = spots_per_table(scene, gas) if neighbours else 0
    for i, ga in enumerate(gas):
        if not feasible[i]:
            continue
        targets = feasible_candidates(ga, table, i)
        if level == "approach":
            feasible[i] = any(next(grasp_candidates(t, HOME_Q), None) is not None for t in targets)
            continue
        around = neighbour_bearings(scene, ga.place, num_spots)
        request = StepRequest(i, ga.name, (ga.robot,), {r: HOME_Q for r in scene.robots}, {ga.robot: targets},
                              resting_before=around, resting_after=around, support=support_of(scene, ga.place))
        try:
            choose_grasps(model, request, settings)
        except MotionPlanningError:
            feasible[i] = False
    return feasible

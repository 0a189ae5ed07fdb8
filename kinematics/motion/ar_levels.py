"""Action reduction levels beyond the grasp pose: ``grasp`` (the IK table alone, the default and Table I),
``approach`` and ``collision``.

* ``grasp``: a global action is feasible iff one of its candidate grasp poses passes the IK rule
  (:func:`kinematics.ik.batched_ik.solve_feasibility`).
* ``approach``: and, for that candidate, an approach (= retreat) pose of :func:`kinematics.motion.step_motion.approach_poses`
  has a closed-form IK solution on the same branch family as a grasp solution (joints within 90 deg),
  so the arm can come in and back out along the grasp direction.
* ``collision``: and some such (grasp, approach) pair is collision-free in the cell with the other
  robot at home: the approach configuration strictly, the straight approach segment with the contacts
  :mod:`kinematics.motion.step_motion` allows (the gripper and wrist on the support surface of the place). Where
  bearings lie depends on the state, so the level is **state-dependent**: a global action at a table
  spot that is collision-free alone but not with a bearing on every other spot of its table gets the
  spots that must hold no bearing (:func:`clear_spots`), and the planner adds "spot n holds no bearing"
  to the preconditions of its ground actions. It is needed: the two-jaw gripper's jaws reach 4.6 cm off
  the grasp axis and its body is 9 cm wide, while the 8 cm spot pitch leaves 4.4 cm from a bearing's
  centre to its neighbour's rim, so no side grasp at a table spot beside an occupied spot is
  collision-free at any spin, while beside an empty one it is (docs/motion.md). The condition is
  sound: the action is collision-free with every spot outside it occupied at once, and a bearing
  removed never makes a collision-free configuration collide, so it is collision-free in every state
  that meets the condition.

Every candidate spin the IK table found feasible is tried, in the listed order; the verdicts are exact
for the closed-form IK (no sampling), so the levels are deterministic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kinematics.model import transforms as tf
from kinematics.motion.collision import CollisionModel
from kinematics.motion.step_motion import MotionSettings, StepRequest, grasp_candidates, option_hit, option_worlds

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


def neighbour_bearings(scene, place: str, num_spots: int, resting_places: tuple[str, ...] = ()) -> dict:
    """Bearing name -> world pose ``[4, 4]`` of a bearing lying on every place a bearing can rest on but
    ``place`` itself: every spot of every table (``num_spots`` spots per table) and the shared places of
    ``resting_places`` (e.g. ``hi``, the inspection place; a fixed place of the scene that holds a
    bearing on its surface). A bearing on another table or on the inspection place can be in the way of
    an arm as much as one beside the grasp; which of them matter is what the collision check finds."""
    from kinematics.cell.scene import UP

    lift = np.array([0.0, 0.0, scene.bearing.width / 2])
    out = {f"neighbour@{table.spot_name(k)}": tf.frame_from_z_and_x(np.array(UP), (1.0, 0.0, 0.0),
                                                                      table.spot_surface(k) + lift)
           for table in scene.tables.values() for k in range(1, num_spots + 1) if table.spot_name(k) != place}
    for name in resting_places:
        if name == place:
            continue
        fixed = scene.fixed_places.get(name)
        if fixed is None:
            raise ValueError(f"scene {scene.name}: no fixed place {name!r} a bearing could rest on")
        out[f"neighbour@{name}"] = tf.frame_from_z_and_x(np.asarray(fixed.axis, dtype=float), (1.0, 0.0, 0.0),
                                                         np.asarray(fixed.position, dtype=float))
    return out


def spots_per_table(scene, gas) -> int:
    """The number of spots per table the global actions ``gas`` were built for."""
    places = {ga.place for ga in gas}
    return max((k for t in scene.tables.values() for k in range(1, len(places) + 1) if t.spot_name(k) in places),
               default=0)


@dataclass(frozen=True, eq=False)
class Refinement:
    """What a level says of each global action: ``feasible`` ``bool[G]`` (in some state), and
    ``clear[G]`` the spots that must hold no bearing for it (``()``: none; at the ``collision`` level
    only). Plain data: the planner turns ``clear`` into preconditions."""

    feasible: np.ndarray
    clear: tuple[tuple[str, ...], ...]

    @property
    def num_conditioned(self) -> int:
        return sum(1 for c in self.clear if c)


NEIGHBOURS = ("conditioned", "all", "none")  # how the collision level treats the other spots of the table


def refine_feasibility(scene, gas, table, level: str, model: CollisionModel | None = None,
                       settings: MotionSettings = MotionSettings(), neighbours: str = "conditioned",
                       resting_places: tuple[str, ...] = (), num_spots: int | None = None) -> Refinement:
    """The verdict of ``level`` per global action of ``gas`` (the IK table's rows).

    ``neighbours`` (the ``collision`` level): ``conditioned`` (the level's behaviour) gives a global
    action blocked by bearings on other places the places that must be clear (:func:`clear_spots`);
    ``all`` is the worst case (a bearing on every other place, no condition: an action a neighbour can
    block is removed); ``none`` checks with no other bearing. The other places are every table spot
    and the fixed places of ``resting_places`` (:func:`neighbour_bearings`). ``num_spots``: spots per
    table (default: what ``gas`` were built for; give it when ``gas`` are a part of a scene's global
    actions, e.g. those at one spot whose bearing moved, so the neighbours are those of the whole task)."""
    if level not in AR_LEVELS:
        raise ValueError(f"unknown action-reduction level {level!r} (known: {', '.join(AR_LEVELS)})")
    if neighbours not in NEIGHBOURS:
        raise ValueError(f"unknown neighbours {neighbours!r} (known: {', '.join(NEIGHBOURS)})")
    feasible = np.asarray(table.feasible, dtype=bool).copy()
    clear: list[tuple[str, ...]] = [()] * len(feasible)
    if level == "grasp":
        return Refinement(feasible, tuple(clear))
    model = model or (CollisionModel(scene) if level == "collision" else None)
    if num_spots is None:
        num_spots = spots_per_table(scene, gas)
    num_spots = num_spots if neighbours != "none" else 0
    for i, ga in enumerate(gas):
        if not feasible[i]:
            continue
        targets = feasible_candidates(ga, table, i)
        if level == "approach":
            feasible[i] = any(next(grasp_candidates(t, HOME_Q), None) is not None for t in targets)
            continue
        around = neighbour_bearings(scene, ga.place, num_spots, resting_places if neighbours != "none" else ())
        options = GraspOptions(model, ga, targets, scene, settings)

        def free_with(spots) -> bool:
            return options.free_with({n: around[n] for n in spots})

        if neighbours == "all" or not around:
            feasible[i] = free_with(around)
            continue
        spots = clear_spots(free_with, list(around), scene.places(num_spots), ga.place)
        feasible[i] = spots is not None
        clear[i] = tuple(n.split("@", 1)[1] for n in spots or ())
    return Refinement(feasible, tuple(clear))


class GraspOptions:
    """The (grasp, approach) options of one global action with the other robot at home, in the motion
    planner's order (:func:`kinematics.motion.step_motion.grasp_options`: per target, per IK branch
    nearest home, per approach pose), and whether some option is collision-free with a given set of
    bearings at rest (:meth:`free_with`).

    :func:`clear_spots` asks that of some 20 sets per global action (every other place's bearing alone,
    all of them, none); the options and their IK are found once, and what one check says of an option
    is kept, because a collision only gains collisions from an added bearing: an option free with some
    set is free with each of its subsets, and an option blocked by a body that is no bearing at rest
    (a table, the other robot) is blocked with any set, one blocked by a bearing with any set that holds
    it. So each answer is the one a full walk of the options would give."""

    def __init__(self, model: CollisionModel, ga, targets, scene, settings: MotionSettings):
        self.model, self.ga, self.settings = model, ga, settings
        self.fixed = {r: HOME_Q for r in scene.robots if r != ga.robot}
        self.support = support_of(scene, ga.place)
        self._candidates = (option for target in targets for option in grasp_candidates(target, HOME_Q))
        self.options: list = []  # (q_grasp, q_approach), as far as walked
        self.blocked: list = []  # per option: the bearings known to block it; None: blocked by a body in every set's world
        self.free: list = []  # per option: the sets of bearings it is known to be free with
        self._worlds: dict = {}  # set of bearings -> its checkers (option_worlds)

    def free_with(self, resting: dict) -> bool:
        """Whether some option is collision-free with the bearings ``resting`` (name -> world pose [4, 4];
        a name stands for one pose in every question, as :func:`neighbour_bearings` gives them)."""
        names = frozenset(resting)
        k = 0
        while self._option(k):
            if self._free(k, names, resting):
                return True
            k += 1
        return False

    def _option(self, k: int) -> bool:
        """Whether there is a ``k``-th option (walking the candidates that far)."""
        while len(self.options) <= k:
            option = next(self._candidates, None)
            if option is None:
                return False
            self.options.append(option)
            self.blocked.append(set())
            self.free.append([])
        return True

    def _free(self, k: int, names: frozenset, resting: dict) -> bool:
        blocked = self.blocked[k]
        if blocked is None or blocked & names:
            return False
        if any(names <= known for known in self.free[k]):
            return True
        if names not in self._worlds:
            request = StepRequest(0, self.ga.name, (self.ga.robot,), {}, {}, resting_before=resting,
                                  resting_after=resting, support=self.support)
            self._worlds[names] = option_worlds(self.model, request, self.ga.robot, self.fixed, self.settings)
        q_grasp, q_app = self.options[k]
        hit = option_hit(self._worlds[names], q_app, q_grasp, self.settings)
        if hit is None:
            self.free[k].append(names)
            return True
        body = hit[2][1]  # the pair is (a part of the moving robot, what it hits)
        if body in names:
            blocked.add(body)
        else:
            self.blocked[k] = None
        return False


def clear_spots(free_with, others: list[str], places: dict, place: str) -> list[str] | None:
    """The bearings of ``others`` (``neighbour@<spot>``) that must be absent for ``free_with(bearings)``
    to hold whatever subset of the rest is present; ``None`` when it fails with none present.

    The blocking ones (it fails with that bearing alone) must be absent; then it must hold with all
    the rest present at once, else more are added, nearest ``place`` first, until it does. Sound
    because a collision check only gains collisions from an added bearing: holding with every
    bearing outside the result present, it holds with any subset of them."""
    if free_with(others):
        return []
    if not free_with([]):
        return None
    blocking = [n for n in others if not free_with([n])]
    rest = sorted((n for n in others if n not in blocking),
                  key=lambda n: float(np.linalg.norm(places[n.split("@", 1)[1]].position - places[place].position)))
    while not free_with(rest):  # ends: free_with([]) holds
        blocking.append(rest.pop(0))
    return sorted(blocking, key=others.index)

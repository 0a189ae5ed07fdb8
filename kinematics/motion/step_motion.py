"""Collision-free motion per plan step: OMPL in joint space, straight approach and retreat, ruckig timing.

A step (:class:`StepRequest`, plain data the caller builds from the plan) moves one robot (two for a
handover) from where it is to the approach configuration of its global action (tool0 backed off from
the grasp), straight in to the grasp configuration, and straight back out; the effect (grasp,
release, hand-over, face shown) happens at the grasp configuration. Phases:

One robot moves at a time (a handover: the giver comes in and holds the bearing still at the
handover place, then the receiver comes in, its transit to the approach pose before the giver's
where the giver at the handover place would block its way, :func:`_transit_orders`; after the effect
the giver backs out first, or the receiver where the giver is in its way):

* ``transit``: start -> approach, planned by OMPL (RRT-Connect by default) in the robot's 6-D joint
  space, the other robot standing still, held bearings attached to their grippers; the path is
  simplified (OMPL's ``PathSimplifier``: vertex reduction and collapsing, no B-spline, so the path
  stays a polyline whose segments were each checked);
* ``approach``: approach -> grasp, a straight joint-space segment; the gripper may touch the bearing
  it grasps and, as in MoveIt's pick pipeline (``allow_gripper_support_collision``), the gripper and
  wrists the support surface the bearing lies on (:func:`allowed_contacts`);
* ``retreat``: grasp -> approach with the bearings as they are after the effect.

Every segment is checked at ``resolution_deg`` (largest joint change between checked configurations)
by the batched coal checker of :mod:`kinematics.motion.collision`; a segment or a query that cannot be made
collision-free raises :class:`MotionPlanningError` naming the step, the robot, the phase and the
colliding pair. The polyline is timed by ruckig, rest to rest per segment with phase synchronisation
(every joint on the same normalised profile, so the motion stays on the checked straight segment),
within the UR3e joint velocity and acceleration limits below. Deterministic: OMPL's random number
generator is seeded per query from ``MotionSettings.seed`` and the step index, and the simplifier
runs a fixed number of rounds (no time limits in the result; a time limit only bounds failure).
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from kinematics.motion.collision import Attachment, CollisionModel
from kinematics.ik.grasps import APPROACH_M, approach_poses, grasp_candidates, ik_branches, unwrap_near  # noqa: F401
from kinematics.motion.transit import PLANNERS, check_path, interpolate, plan_transit  # noqa: F401
from kinematics.motion.timing import segment_durations

# the parts that may touch the support surface of the bearing being grasped (see allow_support_contact):
# a bearing lying flat is only 1.65 cm high at its centre, so a side grasp brings the wrist tubes
# (radius 3.2 cm) round the tool axis below the table top
SUPPORT_CONTACT_PARTS = ("gripper", "wrist_3_link", "wrist_2_link")


@dataclass(frozen=True)
class MotionSettings:
    seed: int = 0
    planner: str = "rrtconnect"  # rrtconnect | rrt | prm (see PLANNERS)
    max_checks: int = 40_000  # per OMPL query: configurations checked before it is given up (load-independent)
    plan_time_s: float = 120.0  # per OMPL query, a wall-clock safety net only (max_checks ends a query first)
    resolution_deg: float = 0.5  # largest joint change between checked configurations while planning
    margin_m: float = 0.002  # clearance OMPL keeps in transit (the segments' re-check uses 0)
    dwell_s: float = 0.3  # at the grasp configuration, for the effect
    simplify_rounds: int = 3
    allow_support_contact: bool = True


@dataclass(frozen=True, eq=False)
class StepRequest:
    """One plan step to move. ``robots``: the moving robots (giver first in a handover); ``start``: every
    robot's ``q[6]`` at the step start; ``targets``: per moving robot its candidate tool0 poses
    ``[K, 4, 4]`` in base_link at the grasp (the global action's IK-feasible candidates, the
    feasibility table's choice first; they differ only by a spin about the bearing axis);
    ``held_before`` / ``resting_before``: the bearings until the effect, ``*_after`` from it on;
    ``bearing``: the one the step handles; ``support``: the part it stands on (a table or surface), if any."""

    index: int
    name: str
    robots: tuple[str, ...]
    start: dict
    targets: dict
    held_before: tuple[Attachment, ...] = ()
    held_after: tuple[Attachment, ...] = ()
    resting_before: dict = field(default_factory=dict)
    resting_after: dict = field(default_factory=dict)
    bearing: str | None = None
    support: str | None = None


@dataclass(frozen=True, eq=False)
class StepMotion:
    """The timed polyline of one step: ``waypoints[K, 6 R]`` (the moving robots' joints, in ``robots``
    order) at ``times[K]``; ``phases[K - 1]`` names each segment; ``effect_time`` when the effect happens."""

    index: int
    name: str
    robots: tuple[str, ...]
    waypoints: np.ndarray
    times: np.ndarray
    phases: tuple[str, ...]
    effect_time: float
    plan_time_s: float
    checks: int

    @property
    def duration(self) -> float:
        return float(self.times[-1])


class MotionPlanningError(ValueError):
    """A step that cannot be moved collision-free; names the step, the robot, the phase and the pair."""

    def __init__(self, step: StepRequest, robot: str, phase: str, pair, detail: str = "", pairs=()):
        what = detail or f"{pair[0]} hits {pair[1]}"
        super().__init__(f"step {step.index + 1} {step.name}: robot {robot}, {phase}: {what}")
        self.step, self.robot, self.phase, self.pair = step.index, robot, phase, pair
        # every colliding pair the message names (the most frequent first), for a report of the bodies
        self.pairs = tuple(pairs) or ((pair,) if pair else ())


def allowed_contacts(step: StepRequest, robots, settings: MotionSettings) -> list[tuple[str, str]]:
    """Pairs of parts that may touch while ``robots`` approach, dwell and retreat in ``step``."""
    pairs = []
    for robot in robots:
        if step.bearing is not None:
            pairs += [(f"{robot}:gripper", step.bearing), (f"{robot}:wrist_3_link", step.bearing)]
        if settings.allow_support_contact and step.support is not None:
            pairs += [(f"{robot}:{part}", step.support) for part in SUPPORT_CONTACT_PARTS]
            if step.bearing is not None:
                pairs.append((step.bearing, step.support))
    return pairs


def grasp_options(model: CollisionModel, step: StepRequest, robot: str, fixed: dict, settings: MotionSettings,
                  hits: dict):
    """Yields ``robot``'s good ``(q_approach, q_grasp)`` options, nearest IK branch first, lazily: the grasp
    and approach configurations and the straight approach and retreat collision-free with the other
    robots at ``fixed`` (in the world before and after the effect); the pair blocking each bad option is
    counted in ``hits``."""
    worlds = option_worlds(model, step, robot, fixed, settings)
    for target in step.targets[robot]:
        for q_grasp, q_app in grasp_candidates(target, np.asarray(step.start[robot])):
            hit = option_hit(worlds, q_app, q_grasp, settings)
            if hit is None:
                yield q_app, q_grasp
            else:
                hits[hit[2]] = hits.get(hit[2], 0) + 1


def option_worlds(model: CollisionModel, step: StepRequest, robot: str, fixed: dict, settings: MotionSettings) -> list:
    """``[(touching, strict)]``: the checkers of ``robot``'s grasp options (the others at ``fixed``) in the
    world before and in the world after the effect, with and without the grasp's contacts; a world
    twice (an effect that moves no bearing) once, as it can only give the same answer twice."""
    allowed = allowed_contacts(step, step.robots, settings)
    worlds = []
    for held, resting in ((step.held_before, step.resting_before), (step.held_after, step.resting_after)):
        world = (model.checker([robot], fixed_q=fixed, held=held, resting=resting, allowed=allowed),
                 model.checker([robot], fixed_q=fixed, held=held, resting=resting))
        if not any(w[0] is world[0] and w[1] is world[1] for w in worlds):  # the model's cache: one situation, one checker
            worlds.append(world)
    return worlds


def option_hit(worlds: list, q_app: np.ndarray, q_grasp: np.ndarray, settings: MotionSettings):
    """``(segment, configuration, pair)`` of the first collision of the option ``(q_app, q_grasp)`` in
    ``worlds`` (:func:`option_worlds`), else ``None``: the approach configuration strictly (as in
    transit), then the straight line to the grasp with the grasp's contacts allowed."""
    for touching, strict in worlds:
        hit = strict.first_collision(q_app[None])[0]
        hit = (0, q_app, hit) if hit is not None else check_path(touching, np.stack([q_app, q_grasp]),
                                                                  settings.resolution_deg)[0]
        if hit is not None:
            return hit
    return None


def _no_option(step: StepRequest, robot: str, hits: dict, what: str = "every IK branch and spin"):
    ranked = sorted(hits.items(), key=lambda kv: -kv[1])
    detail = "; ".join(f"{a} hits {b} ({n} options)" for (a, b), n in ranked[:3])
    return MotionPlanningError(step, robot, f"grasp, approach and retreat ({what})",
                               ranked[0][0] if ranked else None, detail or "no IK branch reaches the target",
                               pairs=[p for p, _ in ranked[:3]])


HANDOVER_OPTIONS = (8, 8)  # giver options x receiver options the joint handover search walks at most
CHOICE_TRIES = 4  # grasp choices whose transits are planned before a step is given up


def grasp_choices(model: CollisionModel, step: StepRequest, settings: MotionSettings):
    """Yields ``{robot: (q_approach, q_grasp)}`` for the moving robots, best first; raises
    :class:`MotionPlanningError` with the most frequent blocking pairs when there is none.

    One robot: its good options in order (the others at their start). A handover: the joint search
    over both arms' options: the giver's good options (the receiver at its start), each with the
    receiver's good options with the giver at that grasp, holding the bearing still; the pairs whose
    straight retreats are collision-free in some order (:func:`retreat_order`), in rounds: the
    receiver's first option beside each giver option, then its second, ...; at most
    :data:`HANDOVER_OPTIONS` of each robot."""
    first = step.robots[0]
    hits: dict = {}
    fixed = {r: q for r, q in step.start.items() if r != first}
    if len(step.robots) == 1:
        found = 0
        for option in grasp_options(model, step, first, fixed, settings, hits):
            found += 1
            yield {first: option}
        if not found:
            raise _no_option(step, first, hits)
        return
    (receiver,), found, tried, pair_hits, retreat_error = step.robots[1:], 0, 0, {}, None
    givers = grasp_options(model, step, first, fixed, settings, hits)
    walked: list = []  # (giver option, the receiver's options with the giver there), in the giver's order

    def round_of(k):  # the giver options of round k; round 0 finds them (lazily, as the others)
        if k:
            yield from walked
            return
        for _, g in zip(range(HANDOVER_OPTIONS[0]), givers):
            at = {r: (g[1] if r == first else q) for r, q in step.start.items() if r != receiver}
            walked.append((g, grasp_options(model, step, receiver, at, settings, pair_hits)))
            yield walked[-1]

    for k in range(HANDOVER_OPTIONS[1]):  # round k: the receiver's k-th option beside each giver option
        for giver, receivers in round_of(k):
            option = next(receivers, None)
            if option is None:
                continue
            chosen, tried = {first: giver, receiver: option}, tried + 1
            try:
                retreat_order(model, step, chosen, settings)
            except MotionPlanningError as err:
                retreat_error = retreat_error or err
                continue
            found += 1
            yield chosen
    if not found:
        if tried:  # both arms have options, but no pair backs out
            raise retreat_error
        if not pair_hits:
            raise _no_option(step, first, hits)
        raise _no_option(step, receiver, pair_hits, f"with each of the giver's first {HANDOVER_OPTIONS[0]} options")


def choose_grasps(model: CollisionModel, step: StepRequest, settings: MotionSettings) -> dict:
    """The first of :func:`grasp_choices` (raises :class:`MotionPlanningError` when there is none)."""
    return next(grasp_choices(model, step, settings))


def retreat_order(model: CollisionModel, step: StepRequest, chosen: dict, settings: MotionSettings):
    """``(order, checks)``: the order in which the moving robots back out straight from their grasp to
    their approach configurations after the effect (the giver first; if it is in the way, the receiver
    first), every robot's line collision-free (the grasp's contacts allowed) and its end strictly
    free; raises :class:`MotionPlanningError` (the first order's failure) when no order works."""
    allowed = allowed_contacts(step, step.robots, settings)
    first_error, checks = None, 0
    for order in (step.robots, step.robots[::-1]):
        at = {r: (chosen[r][1] if r in chosen else np.asarray(q)) for r, q in step.start.items()}
        try:
            for robot in order:
                others = {r: q for r, q in at.items() if r != robot}
                kw = dict(fixed_q=others, held=step.held_after, resting=step.resting_after)
                hit, count = check_path(model.checker([robot], allowed=allowed, **kw),
                                        np.stack([chosen[robot][1], chosen[robot][0]]), settings.resolution_deg)
                checks += count
                if hit is not None:
                    raise MotionPlanningError(step, robot, "retreat", hit[2])
                end = model.checker([robot], **kw).first_collision(chosen[robot][0][None])[0]
                if end is not None:  # backed out, the grasp's contacts are over: the end must be clear
                    raise MotionPlanningError(step, robot, "end of the retreat", end)
                at[robot] = chosen[robot][0]
            return order, checks
        except MotionPlanningError as err:
            first_error = first_error or err
        if len(step.robots) == 1:
            break
    raise first_error


def plan_step(model: CollisionModel, step: StepRequest, settings: MotionSettings = MotionSettings(),
              first: dict | None = None) -> StepMotion:
    """The motion of one step (see the module docstring); raises :class:`MotionPlanningError`.

    The grasp choices of :func:`grasp_choices` are tried in order until the transits are found (at
    most :data:`CHOICE_TRIES`; a handover walks the joint search); the first failure is the one reported.
    ``first``: the first of them when it is known already (:mod:`kinematics.motion.choice_prefetch`);
    the others are then found as without it."""
    t0 = time.perf_counter()
    first_error = None
    attempt = 0
    choices = grasp_choices(model, step, settings)
    if first is not None:
        choices = itertools.chain([first], itertools.islice(choices, 1, None))
    for _, chosen in zip(range(CHOICE_TRIES), choices):
        for receiver_first in _transit_orders(model, step, settings, chosen):
            try:
                return _plan_step(model, step, settings, chosen, t0, receiver_first, attempt)
            except MotionPlanningError as err:
                first_error = first_error or err
                attempt += 1
    raise first_error


def _transit_orders(model: CollisionModel, step: StepRequest, settings: MotionSettings, chosen: dict) -> tuple:
    """``receiver_first`` values to try for ``chosen``: one robot ``(False,)``; a handover both, the
    receiver first when its straight line to its approach pose is free before the giver comes in and
    blocked once the giver holds the bearing at the handover place (a receiver an earlier step left
    beside that place; the other order would spend the transit budget looking for a way round)."""
    if len(step.robots) == 1:
        return (False,)
    giver, receiver = step.robots
    line = np.stack([np.asarray(step.start[receiver], dtype=np.float64), chosen[receiver][0]])

    def blocked(giver_q):
        others = {r: (giver_q if r == giver else q) for r, q in step.start.items() if r != receiver}
        checker = model.checker([receiver], fixed_q=others, held=step.held_before, resting=step.resting_before)
        return check_path(checker, line, settings.resolution_deg)[0] is not None

    early = not blocked(step.start[giver]) and blocked(chosen[giver][1])
    return (True, False) if early else (False, True)


def _plan_step(model: CollisionModel, step: StepRequest, settings: MotionSettings, chosen: dict, t0: float,
               receiver_first: bool = False, attempt: int = 0) -> StepMotion:
    robots = step.robots
    order, checks = retreat_order(model, step, chosen, settings)  # cheap, before the transits
    current = {r: np.asarray(q, dtype=np.float64) for r, q in step.start.items()}
    full = [np.concatenate([current[r] for r in robots])]
    phases = []
    allowed = allowed_contacts(step, robots, settings)

    def move(robot, phase, goal):
        current[robot] = goal
        full.append(np.concatenate([current[r] for r in robots]))
        phases.append(phase)

    def transit(k, robot):
        others = {r: q for r, q in current.items() if r != robot}
        checker = model.checker([robot], fixed_q=others, held=step.held_before, resting=step.resting_before)
        path, pair, count = plan_transit(checker, current[robot], chosen[robot][0], settings,
                                         seed=settings.seed * 100003 + step.index * 17 + k + 1009 * attempt)
        if path is None:
            raise MotionPlanningError(step, robot, f"transit to the approach pose ({pair[1]})", pair[0])
        for q in path[1:]:
            move(robot, f"transit:{robot}", q)
        return count

    # one robot moves at a time: a handover giver comes in and holds the bearing still at the
    # handover place, then the receiver comes in; after the effect they back out in `order`.
    # `receiver_first`: the receiver goes to its approach pose before the giver's transit (a receiver
    # left beside the handover place by an earlier step may find no way round the giver once it is there)
    if receiver_first:
        checks += transit(1, robots[1])
    for k, robot in enumerate(robots):
        others = {r: q for r, q in current.items() if r != robot}
        if not (receiver_first and k == 1):
            checks += transit(k, robot)
        checker = model.checker([robot], fixed_q=others, held=step.held_before, resting=step.resting_before,
                                allowed=allowed)
        hit, count = check_path(checker, np.stack([current[robot], chosen[robot][1]]), settings.resolution_deg)
        checks += count
        if hit is not None:
            raise MotionPlanningError(step, robot, "approach", hit[2])
        move(robot, "approach", chosen[robot][1])
    full.append(full[-1].copy())  # dwell at the grasp for the effect
    phases.append("dwell")
    for robot in order:  # checked by retreat_order
        move(robot, "retreat", chosen[robot][0])
    waypoints = np.stack(full)
    durations = segment_durations(waypoints)
    dwell = phases.index("dwell")
    durations[dwell] = settings.dwell_s
    times = np.concatenate([[0.0], np.cumsum(durations)])
    return StepMotion(step.index, step.name, robots, waypoints, times, tuple(phases),
                      float(times[dwell] + settings.dwell_s / 2), time.perf_counter() - t0, checks)

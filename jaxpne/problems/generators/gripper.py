"""Gripper: a robot with grippers carries balls between rooms.

Sizes: ``balls`` (1+), ``rooms`` (2+), ``grippers`` (1+). Every ball starts in a random room and must
end in another random room; the robot starts in a random room. The classic instance (all balls from
one room to the other) is ``rooms=2`` with a lucky seed; here every ball has to move.
"""

from __future__ import annotations

from jaxpne.problems.generators.instance import check_size, problem_text, rng_for

DOMAIN = """\
(define (domain gripper)
  (:requirements :strips :typing)
  (:types room ball gripper)
  (:predicates (at-robby ?r - room)
               (at ?b - ball ?r - room)
               (free ?g - gripper)
               (carry ?b - ball ?g - gripper))
  (:action move
    :parameters (?from - room ?to - room)
    :precondition (at-robby ?from)
    :effect (and (at-robby ?to) (not (at-robby ?from))))
  (:action pick
    :parameters (?b - ball ?r - room ?g - gripper)
    :precondition (and (at ?b ?r) (at-robby ?r) (free ?g))
    :effect (and (carry ?b ?g) (not (at ?b ?r)) (not (free ?g))))
  (:action drop
    :parameters (?b - ball ?r - room ?g - gripper)
    :precondition (and (carry ?b ?g) (at-robby ?r))
    :effect (and (at ?b ?r) (free ?g) (not (carry ?b ?g)))))
"""

SIZES = {"balls": 4, "rooms": 2, "grippers": 2}


def problem(balls: int = 4, rooms: int = 2, grippers: int = 2, seed: int = 0) -> str:
    check_size("balls", balls, 1)
    check_size("rooms", rooms, 2, 1000)
    check_size("grippers", grippers, 1, 1000)
    rng = rng_for(seed)
    room_names = [f"room{i}" for i in range(1, rooms + 1)]
    ball_names = [f"ball{i}" for i in range(1, balls + 1)]
    hand_names = [f"hand{i}" for i in range(1, grippers + 1)]
    init = [f"(at-robby {rng.choice(room_names)})"] + [f"(free {g})" for g in hand_names]
    goal = []
    for ball in ball_names:
        start = rng.choice(room_names)
        end = rng.choice([r for r in room_names if r != start])
        init.append(f"(at {ball} {start})")
        goal.append(f"(at {ball} {end})")
    return problem_text(f"gripper-b{balls}-r{rooms}-g{grippers}-s{seed}", "gripper",
                        {"room": room_names, "ball": ball_names, "gripper": hand_names}, init, goal)

"""Blocksworld (four operators, one hand): rebuild random towers into other random towers.

Sizes: ``blocks`` (2+). Start and goal are random arrangements of the blocks into towers (a random
order cut at random places); the goal lists the ``on`` atoms of its towers, as the IPC instances do,
and is redrawn until it is not already true at the start.
"""

from __future__ import annotations

import random

from jaxpne.problems.generators.instance import check_size, problem_text, rng_for

DOMAIN = """\
(define (domain blocksworld)
  (:requirements :strips :typing)
  (:types block)
  (:predicates (on ?x - block ?y - block)
               (ontable ?x - block)
               (clear ?x - block)
               (handempty)
               (holding ?x - block))
  (:action pick-up
    :parameters (?x - block)
    :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (holding ?x) (not (ontable ?x)) (not (clear ?x)) (not (handempty))))
  (:action put-down
    :parameters (?x - block)
    :precondition (holding ?x)
    :effect (and (ontable ?x) (clear ?x) (handempty) (not (holding ?x))))
  (:action stack
    :parameters (?x - block ?y - block)
    :precondition (and (holding ?x) (clear ?y))
    :effect (and (on ?x ?y) (clear ?x) (handempty) (not (holding ?x)) (not (clear ?y))))
  (:action unstack
    :parameters (?x - block ?y - block)
    :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (on ?x ?y)) (not (clear ?x)) (not (handempty)))))
"""

SIZES = {"blocks": 4}


def random_towers(blocks: list[str], rng: random.Random) -> list[list[str]]:
    """The blocks in a random order, cut into towers (bottom first) at random places."""
    order = blocks[:]
    rng.shuffle(order)
    towers = [[order[0]]]
    for block in order[1:]:
        if rng.random() < 0.5:
            towers.append([block])
        else:
            towers[-1].append(block)
    return towers


def on_atoms(towers: list[list[str]]) -> list[str]:
    return [f"(on {top} {below})" for tower in towers for below, top in zip(tower, tower[1:])]


def problem(blocks: int = 4, seed: int = 0) -> str:
    check_size("blocks", blocks, 2)
    rng = rng_for(seed)
    names = [f"b{i}" for i in range(1, blocks + 1)]
    start = random_towers(names, rng)
    init = [f"(ontable {t[0]})" for t in start] + on_atoms(start) + [f"(clear {t[-1]})" for t in start]
    init.append("(handempty)")
    while True:
        goal = on_atoms(random_towers(names, rng))
        if goal and not set(goal) <= set(init):
            break
    return problem_text(f"blocksworld-{blocks}-s{seed}", "blocksworld", {"block": names}, init, goal)

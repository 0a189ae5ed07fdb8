"""Miconic (STRIPS elevator): a lift carries passengers from their origin to their destination floor.

Sizes: ``floors`` (2+), ``passengers`` (1+). Origins and destinations are random distinct floors; the
lift starts on a random floor. ``(above f1 f2)``: f2 is higher than f1.
"""

from __future__ import annotations

from jaxpne.problems.generators.instance import check_size, problem_text, rng_for

DOMAIN = """\
(define (domain miconic)
  (:requirements :strips :typing)
  (:types passenger floor)
  (:predicates (origin ?p - passenger ?f - floor)
               (destin ?p - passenger ?f - floor)
               (above ?f1 - floor ?f2 - floor)
               (boarded ?p - passenger)
               (served ?p - passenger)
               (lift-at ?f - floor))
  (:action board
    :parameters (?f - floor ?p - passenger)
    :precondition (and (lift-at ?f) (origin ?p ?f))
    :effect (boarded ?p))
  (:action depart
    :parameters (?f - floor ?p - passenger)
    :precondition (and (lift-at ?f) (destin ?p ?f) (boarded ?p))
    :effect (and (served ?p) (not (boarded ?p))))
  (:action up
    :parameters (?f1 - floor ?f2 - floor)
    :precondition (and (lift-at ?f1) (above ?f1 ?f2))
    :effect (and (lift-at ?f2) (not (lift-at ?f1))))
  (:action down
    :parameters (?f1 - floor ?f2 - floor)
    :precondition (and (lift-at ?f1) (above ?f2 ?f1))
    :effect (and (lift-at ?f2) (not (lift-at ?f1)))))
"""

SIZES = {"floors": 4, "passengers": 2}


def problem(floors: int = 4, passengers: int = 2, seed: int = 0) -> str:
    check_size("floors", floors, 2, 1000)
    check_size("passengers", passengers, 1)
    rng = rng_for(seed)
    floor_names = [f"f{i}" for i in range(floors)]
    people = [f"p{i}" for i in range(1, passengers + 1)]
    init = [f"(above {low} {high})" for i, low in enumerate(floor_names) for high in floor_names[i + 1:]]
    init.append(f"(lift-at {rng.choice(floor_names)})")
    for p in people:
        origin, destin = rng.sample(floor_names, 2)
        init += [f"(origin {p} {origin})", f"(destin {p} {destin})"]
    goal = [f"(served {p})" for p in people]
    return problem_text(f"miconic-f{floors}-p{passengers}-s{seed}", "miconic",
                        {"passenger": people, "floor": floor_names}, init, goal)

"""Logistics: trucks move packages inside a city, airplanes between the cities' airports.

Sizes: ``cities`` (1+), ``locations`` per city (1+; the first is the airport), ``packages`` (1+),
``airplanes`` (1+). One truck per city. Trucks, airplanes and packages start at random places; every
package must reach another random location.
"""

from __future__ import annotations

from jaxpne.problems.generators.instance import check_size, problem_text, rng_for

DOMAIN = """\
(define (domain logistics)
  (:requirements :strips :typing)
  (:types truck airplane - vehicle
          package vehicle - locatable
          locatable location city - object)
  (:predicates (in-city ?l - location ?c - city)
               (airport ?l - location)
               (at ?x - locatable ?l - location)
               (in ?p - package ?v - vehicle))
  (:action load-truck
    :parameters (?p - package ?t - truck ?l - location)
    :precondition (and (at ?t ?l) (at ?p ?l))
    :effect (and (in ?p ?t) (not (at ?p ?l))))
  (:action load-airplane
    :parameters (?p - package ?a - airplane ?l - location)
    :precondition (and (at ?a ?l) (at ?p ?l))
    :effect (and (in ?p ?a) (not (at ?p ?l))))
  (:action unload-truck
    :parameters (?p - package ?t - truck ?l - location)
    :precondition (and (at ?t ?l) (in ?p ?t))
    :effect (and (at ?p ?l) (not (in ?p ?t))))
  (:action unload-airplane
    :parameters (?p - package ?a - airplane ?l - location)
    :precondition (and (at ?a ?l) (in ?p ?a))
    :effect (and (at ?p ?l) (not (in ?p ?a))))
  (:action drive-truck
    :parameters (?t - truck ?from - location ?to - location ?c - city)
    :precondition (and (at ?t ?from) (in-city ?from ?c) (in-city ?to ?c))
    :effect (and (at ?t ?to) (not (at ?t ?from))))
  (:action fly-airplane
    :parameters (?a - airplane ?from - location ?to - location)
    :precondition (and (at ?a ?from) (airport ?from) (airport ?to))
    :effect (and (at ?a ?to) (not (at ?a ?from)))))
"""

SIZES = {"cities": 2, "locations": 2, "packages": 2, "airplanes": 1}


def problem(cities: int = 2, locations: int = 2, packages: int = 2, airplanes: int = 1, seed: int = 0) -> str:
    check_size("cities", cities, 1, 1000)
    check_size("locations", locations, 1, 1000)
    check_size("packages", packages, 1)
    check_size("airplanes", airplanes, 1, 1000)
    if cities * locations < 2:
        from jaxpne.core.errors import PlanningInputError

        raise PlanningInputError("sizes cities x locations must give at least 2 locations, got 1 x 1")
    rng = rng_for(seed)
    city_names = [f"city{c}" for c in range(1, cities + 1)]
    places = {c: [f"loc{i}-{k}" for k in range(1, locations + 1)] for i, c in enumerate(city_names, start=1)}
    all_places = [loc for c in city_names for loc in places[c]]
    airports = [places[c][0] for c in city_names]
    trucks = [f"truck{i}" for i in range(1, cities + 1)]
    planes = [f"plane{i}" for i in range(1, airplanes + 1)]
    package_names = [f"pkg{i}" for i in range(1, packages + 1)]
    init = [f"(in-city {loc} {c})" for c in city_names for loc in places[c]]
    init += [f"(airport {a})" for a in airports]
    init += [f"(at {t} {rng.choice(places[c])})" for t, c in zip(trucks, city_names)]
    init += [f"(at {a} {rng.choice(airports)})" for a in planes]
    goal = []
    for p in package_names:
        start = rng.choice(all_places)
        init.append(f"(at {p} {start})")
        goal.append(f"(at {p} {rng.choice([x for x in all_places if x != start])})")
    name = f"logistics-c{cities}-l{locations}-p{packages}-a{airplanes}-s{seed}"
    return problem_text(name, "logistics", {"city": city_names, "location": all_places, "truck": trucks,
                                            "airplane": planes, "package": package_names}, init, goal)

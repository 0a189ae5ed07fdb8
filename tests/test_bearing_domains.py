"""The shipped bearing domains and the names the bearing cell shares with them."""

from __future__ import annotations

import pytest
from pddl.logic.base import And
from pddl.parser.domain import DomainParser

from jaxpne.problems.bearing import CAMERAS, ROBOTS, bearing_problem, domain_path, domain_text, parse_spot, spot_name
from kinematics.cell.scene import default_scene_path, load_scene

# What the capacity-one variant adds to the default domain, written out by hand: one predicate, true
# while the inspection table is empty; placing there needs and deletes it, picking from there adds it.
ADDED_PREDICATES = {"(hi-clear)"}
ADDED = {  # action -> (added preconditions, added effects)
    "place-hi-top": ({"(hi-clear)"}, {"(not (hi-clear))"}),
    "place-hi-side": ({"(hi-clear)"}, {"(not (hi-clear))"}),
    "pick-hi-top": (set(), {"(hi-clear)"}),
    "pick-hi-side": (set(), {"(hi-clear)"}),
}


def _parts(formula) -> set[str]:
    operands = formula.operands if isinstance(formula, And) else (formula,)
    return {str(x) for x in operands}


def test_capacity_one_domain_differs_from_the_default_only_as_intended():
    default, one = (DomainParser()(domain_text(flag)) for flag in (False, True))
    assert domain_path(True) != domain_path(False) and domain_path(True).is_file()
    assert one.name == default.name and one.requirements == default.requirements
    assert one.types == default.types and one.constants == default.constants
    assert {str(p) for p in one.predicates} == {str(p) for p in default.predicates} | ADDED_PREDICATES
    ours = {a.name: a for a in default.actions}
    theirs = {a.name: a for a in one.actions}
    assert set(ours) == set(theirs) and set(ADDED) <= set(ours)
    for name, action in ours.items():
        pre, eff = ADDED.get(name, (set(), set()))
        assert theirs[name].parameters == action.parameters, name
        assert _parts(theirs[name].precondition) == _parts(action.precondition) | pre, name
        assert _parts(theirs[name].effect) == _parts(action.effect) | eff, name


@pytest.mark.parametrize("b", [1, 4, 9])
def test_the_cell_names_spots_robots_and_cameras_as_the_problem_does(b):
    scene = load_scene()
    places = scene.places(b)
    problem = bearing_problem(b)
    assert {s for s in places if parse_spot(s)} == set(problem.spots)
    assert set(scene.robots) == set(ROBOTS) and set(scene.cameras) == set(CAMERAS)
    assert [t.spot_name(k) for t in scene.tables.values() for k in (1, b)] == [
        spot_name(t, k) for t in scene.tables for k in (1, b)]


def test_spot_names_parse_back():
    assert parse_spot(spot_name("t2", 12)) == ("t2", 12)
    assert parse_spot("T1-S3") == ("t1", 3)
    assert parse_spot("cam1:top") is None and parse_spot("t1-sx") is None


@pytest.mark.parametrize("pattern", ['"t1-s"', '"t1-{k}-{k}"', '"t1-{j}"', "3"])
def test_a_bad_spot_name_pattern_is_named(tmp_path, pattern):
    text = default_scene_path().read_text().replace('spot_names = "t1-s{k}"', f"spot_names = {pattern}")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=r"tables\.t1\.spot_names"):
        load_scene(path)


def test_turn_reading_is_the_free_reading_plus_the_station_and_cameras_from_below():
    """What bearing-turn-domain.pddl changes in bearing-free-domain.pddl, written out by hand."""
    from jaxpne.problems.domains.readings import reading_domain_text

    free, turn = (DomainParser()(reading_domain_text(r)) for r in ("free", "turn"))
    assert turn.types == free.types and turn.constants == free.constants
    assert {str(p) for p in turn.predicates} == {str(p) for p in free.predicates} | {
        "(turner ?p)", "(upright ?b)", "(upside-down ?b)", "(unclamped ?b)", "(clamped ?b)"}
    ours, theirs = {a.name: a for a in free.actions}, {a.name: a for a in turn.actions}
    station = {"clamp", "turn-over", "turn-back", "unclamp"}
    assert set(theirs) == (set(ours) - {"present-top"}) | station | {"present-top-top", "present-top-side"}
    for name in ("pick-top", "pick-side"):  # a clamped bearing cannot be picked up
        assert _parts(theirs[name].precondition) == _parts(ours[name].precondition) | {"(unclamped ?b)"}
    for name in ("present-bottom-top", "present-bottom-side"):  # the bottom points down while upright
        assert _parts(theirs[name].precondition) == _parts(ours[name].precondition) | {"(upright ?b)"}
    for name in set(ours) - {"pick-top", "pick-side", "present-bottom-top", "present-bottom-side", "present-top"}:
        assert theirs[name].parameters == ours[name].parameters, name
        assert _parts(theirs[name].precondition) == _parts(ours[name].precondition), name
        assert _parts(theirs[name].effect) == _parts(ours[name].effect), name
    for name, grasp in (("present-top-top", "holding-top"), ("present-top-side", "holding-side")):
        assert f"({grasp} ?r ?b)" in _parts(theirs[name].precondition)
        assert "(upside-down ?b)" in _parts(theirs[name].precondition)


def test_the_default_placements_task_is_built_once_per_process():
    from jaxpne.problems.bearing import bearing_task, default_placement

    task = bearing_task(2)
    assert bearing_task(2) is task  # the plan, motion and playback stages share it
    assert bearing_task(2, hi_capacity_one=True) is not task and bearing_task(3) is not task
    swapped = {"be1": "t2-s1", "be2": "t1-s1"}
    assert default_placement(2) != swapped
    other = bearing_task(2, placement=swapped)
    assert other is not task and "(on be1 t2-s1)" in other.state_atoms(other.init)

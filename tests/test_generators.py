"""The project's own STRIPS generators: deterministic, sized as asked, parsed by the front end, and
solvable: pyperplan (an independent parser, grounder and planner) finds a plan that jaxpne's validator
accepts, and jaxpne's own search solves them."""

import pytest

from jaxpne.core.errors import PlanningInputError
from jaxpne.problems.generators import GENERATORS, parse_sizes, write_problem
from jaxpne.pddl.grounding import load_task
from jaxpne.search import SearchConfig, check_plan, run_search
from jaxpne.core.validate import validate_plan

SEEDS = (0, 1, 2)
CASES = [(name, seed) for name in GENERATORS for seed in SEEDS]


def pyperplan_plan(domain, problem) -> list[str]:
    from pyperplan.heuristics.relaxation import hFFHeuristic
    from pyperplan.planner import search_plan
    from pyperplan.search import greedy_best_first_search

    plan = search_plan(str(domain), str(problem), greedy_best_first_search, hFFHeuristic)
    assert plan is not None, f"pyperplan found no plan for {problem.name}"
    return [op.name.lower() for op in plan]


@pytest.mark.parametrize("name,seed", CASES, ids=[f"{n}-s{s}" for n, s in CASES])
def test_generated_problem_parses_and_is_solvable(tmp_path, name, seed):
    domain, problem = write_problem(name, tmp_path, seed=seed)
    task = load_task(domain, problem)
    assert not task.notes, task.notes  # our own files need no leniency of the front end
    assert not task.is_goal(task.init)
    plan = [task.action_index(n) for n in pyperplan_plan(domain, problem)]
    check = validate_plan(task, plan)
    assert check.ok, check.message
    result = run_search(task, SearchConfig(beta=5, prune_repeated_states=True), engine="reference")
    assert result.solved, (name, seed, result.reason)
    check_plan(task, result)


@pytest.mark.parametrize("name", GENERATORS)
def test_same_seed_same_text_other_seeds_differ(name):
    gen = GENERATORS[name]
    texts = [gen.problem(seed=s) for s in range(6)]
    assert gen.problem(seed=3) == texts[3]
    assert len(set(texts)) > 1, f"{name}: the seed changes nothing"


# Sizes of the grounded task, counted by hand from each domain (every listed atom and action is
# relaxed-reachable in these instances; static predicates are compiled away).
def blocks_counts(n):  # on n^2, ontable/clear/holding n each, handempty; pick-up/put-down n, stack/unstack n^2
    return n * n + 3 * n + 1, 2 * n + 2 * n * n


def gripper_counts(balls, rooms, grippers):  # at-robby R, at B R, free G, carry B G; move R^2, pick/drop B R G
    return rooms + balls * rooms + grippers + balls * grippers, rooms * rooms + 2 * balls * rooms * grippers


def visitall_counts(w, h):  # at-robot and visited per cell; one move per directed grid edge
    return 2 * w * h, 2 * (w - 1) * h + 2 * w * (h - 1)


def miconic_counts(floors, people):  # lift-at F, boarded/served P; up and down F(F-1)/2 each, board/depart P
    return floors + 2 * people, floors * (floors - 1) + 2 * people


def logistics_counts(c, l, p, a):
    # at: trucks C L, planes A C (airports), packages P C L; in: P C (trucks), P A
    atoms = c * l + a * c + p * c * l + p * c + p * a
    # drive C L^2, fly A C^2, load/unload truck P C L each, load/unload airplane P A C each
    return atoms, c * l * l + a * c * c + 2 * p * c * l + 2 * p * a * c


SIZED = [
    ("blocksworld", {"blocks": 3}, blocks_counts(3)), ("blocksworld", {"blocks": 6}, blocks_counts(6)),
    ("gripper", {"balls": 3, "rooms": 3, "grippers": 1}, gripper_counts(3, 3, 1)),
    ("gripper", {"balls": 6}, gripper_counts(6, 2, 2)),
    ("visitall", {"width": 4, "height": 2}, visitall_counts(4, 2)),
    ("visitall", {"width": 5, "height": 1}, visitall_counts(5, 1)),
    ("miconic", {"floors": 6, "passengers": 3}, miconic_counts(6, 3)),
    ("logistics", {"cities": 3, "locations": 3, "packages": 2, "airplanes": 2}, logistics_counts(3, 3, 2, 2)),
]


@pytest.mark.parametrize("name,sizes,counts", SIZED, ids=[f"{n}-{'-'.join(map(str, s.values()))}" for n, s, _ in SIZED])
def test_sizes_give_the_hand_counted_task(tmp_path, name, sizes, counts):
    task = load_task(*write_problem(name, tmp_path, seed=1, **sizes))
    assert (task.num_atoms, task.num_actions) == counts


def test_sizes_are_checked_before_anything_is_written(tmp_path):
    with pytest.raises(PlanningInputError, match="miconic generator: size floors must be in"):
        write_problem("miconic", tmp_path / "a", floors=1)
    with pytest.raises(PlanningInputError, match="logistics generator: no size 'trucks'.*cities"):
        write_problem("logistics", tmp_path / "b", trucks=2)
    with pytest.raises(PlanningInputError, match="unknown domain 'sokoban'"):
        write_problem("sokoban", tmp_path / "c")
    with pytest.raises(PlanningInputError, match="must be an integer"):
        write_problem("gripper", tmp_path / "d", balls=2.5)
    assert not any(tmp_path.iterdir())
    assert parse_sizes(["balls=4", "rooms = 3"]) == {"balls": 4, "rooms": 3}
    with pytest.raises(PlanningInputError, match="expected NAME=INTEGER"):
        parse_sizes(["balls"])


def test_cli_generate_writes_the_files(tmp_path, capsys):
    from jaxpne.cli import main

    assert main(["generate", "miconic", "--out", str(tmp_path), "--size", "floors=5", "--seed", "4"]) == 0
    problem = tmp_path / "miconic-floors5-passengers2-s4.pddl"
    assert f"wrote {problem}" in capsys.readouterr().out
    assert problem.read_text() == GENERATORS["miconic"].problem(seed=4, floors=5)
    assert (tmp_path / "domain.pddl").read_text() == GENERATORS["miconic"].domain
    assert main(["generate", "miconic", "--out", str(tmp_path), "--size", "floors=0"]) == 2
    assert "size floors" in capsys.readouterr().err

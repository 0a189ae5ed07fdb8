"""Plan shortening on hand-made plans whose shortened forms are written out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from jaxpne.planning.shorten import eliminate_actions, remove_cycles, shorten_plan
from jaxpne.core.task import task_from_sets
from jaxpne.core.validate import validate_plan
from helpers import GRIPPER_2, GRIPPER_DOMAIN


def rooms():
    """Rooms a - b - c in a line, a key that unlocks a door nobody needs, a light switch.

    init {at-a}; goal {at-c}. Action indices in order:
      0 (move a b)  1 (move b a)  2 (move b c)  3 (move c b)
      4 (get-key): at-a -> key        5 (unlock): key -> open
      6 (switch-on): -> light (needs not light)
    """
    atoms = ["at-a", "at-b", "at-c", "key", "open", "light"]
    actions = [
        ("(move a b)", ["at-a"], ["at-b"], ["at-a"]),
        ("(move b a)", ["at-b"], ["at-a"], ["at-b"]),
        ("(move b c)", ["at-b"], ["at-c"], ["at-b"]),
        ("(move c b)", ["at-c"], ["at-b"], ["at-c"]),
        ("(get-key)", ["at-a"], ["key"], []),
        ("(unlock)", ["key"], ["open"], []),
        ("(switch-on)", [], ["light"], [], ["light"]),
    ]
    return task_from_sets(atoms, actions, ["at-a"], ["at-c"], name="rooms")


def names(task, plan):
    return [task.action_names[a] for a in plan]


def idx(task, *steps):
    return [task.action_index(s) for s in steps]


def test_cycle_of_repeated_states_is_cut():
    task = rooms()
    plan = idx(task, "(move a b)", "(move b a)", "(move a b)", "(move b c)", "(move c b)", "(move b c)")
    assert validate_plan(task, plan).ok
    assert names(task, remove_cycles(task, plan)) == ["(move a b)", "(move b c)"]
    result = shorten_plan(task, plan)
    assert names(task, result.plan) == ["(move a b)", "(move b c)"]
    assert (result.length_before, result.length_after) == (6, 2)
    assert result.removed_by_cycles == 4 and result.removed_by_elimination == 0


def test_plan_stops_at_its_first_goal_state():
    task = rooms()
    plan = idx(task, "(move a b)", "(move b c)", "(switch-on)")  # the goal holds after step 2
    assert names(task, remove_cycles(task, plan)) == ["(move a b)", "(move b c)"]


def test_redundant_action_is_eliminated():
    # switch-on changes the state (light), so no state repeats; only action elimination removes it.
    task = rooms()
    plan = idx(task, "(switch-on)", "(move a b)", "(move b c)")
    assert remove_cycles(task, plan) == plan
    assert names(task, eliminate_actions(task, plan)) == ["(move a b)", "(move b c)"]
    result = shorten_plan(task, plan)
    assert names(task, result.plan) == ["(move a b)", "(move b c)"]
    assert result.removed_by_cycles == 0 and result.removed_by_elimination == 1


def test_elimination_removes_the_actions_that_depended_on_the_removed_one():
    # Removing get-key makes unlock inapplicable: both go in one step (Nakhost & Mueller, Alg. 1).
    # Removing unlock alone would also work; the algorithm tries get-key first and drops both.
    task = rooms()
    plan = idx(task, "(get-key)", "(unlock)", "(move a b)", "(move b c)")
    assert names(task, eliminate_actions(task, plan)) == ["(move a b)", "(move b c)"]


def test_needed_actions_stay():
    task = rooms()
    plan = idx(task, "(move a b)", "(move b c)")
    result = shorten_plan(task, plan)
    assert list(result.plan) == plan and result.length_after == 2


def test_a_goal_that_needs_the_dependent_chain_keeps_it():
    # Same task with goal {at-c, open}: get-key and unlock are now needed; the light is not.
    base = rooms()
    task = task_from_sets(base.atoms, [
        (n, base.state_atoms(base.pre_pos[i]), base.state_atoms(base.add[i]), base.state_atoms(base.delete[i]),
         base.state_atoms(base.pre_neg[i])) for i, n in enumerate(base.action_names)],
        ["at-a"], ["at-c", "open"])
    plan = idx(task, "(switch-on)", "(get-key)", "(move a b)", "(move b a)", "(unlock)", "(move a b)", "(move b c)")
    result = shorten_plan(task, plan)
    assert names(task, result.plan) == ["(get-key)", "(unlock)", "(move a b)", "(move b c)"]


def test_shortened_plan_uses_only_kept_actions():
    # Action reduction: only the input's actions can appear, so a kept-only plan stays kept-only.
    task = rooms()
    feasible = np.ones(task.num_actions, dtype=bool)
    feasible[task.action_index("(move c b)")] = False
    plan = idx(task, "(switch-on)", "(move a b)", "(move b a)", "(move a b)", "(move b c)")
    result = shorten_plan(task, plan, feasible)
    assert set(result.plan) <= set(plan)
    assert validate_plan(task, list(result.plan), feasible).ok


def test_invalid_input_plan_is_refused():
    task = rooms()
    with pytest.raises(ValueError, match="needs a valid plan"):
        shorten_plan(task, idx(task, "(move b c)"))
    feasible = np.ones(task.num_actions, dtype=bool)
    feasible[task.action_index("(move a b)")] = False
    with pytest.raises(ValueError, match="kinematically infeasible"):
        shorten_plan(task, idx(task, "(move a b)", "(move b c)"), feasible)


def test_empty_plan_when_goal_holds_initially():
    task = task_from_sets(["p"], [("(noop)", [], [], [])], ["p"], ["p"])
    result = shorten_plan(task, [0, 0])
    assert result.plan == () and result.removed_by_cycles == 2


@pytest.fixture
def gripper_files(tmp_path):
    d, p = tmp_path / "domain.pddl", tmp_path / "problem.pddl"
    d.write_text(GRIPPER_DOMAIN)
    p.write_text(GRIPPER_2)
    return d, p


def test_planner_reports_both_lengths(gripper_files):
    from jaxpne.pddl.grounding import load_task
    from jaxpne.planning.planner import plan_task
    from jaxpne.search import SearchConfig

    task = load_task(*gripper_files)
    plain = plan_task(task, SearchConfig(beta=5), engine="reference")
    short = plan_task(task, SearchConfig(beta=5), engine="reference", shorten=True)
    assert plain.shortening is None and plain.plan == list(plain.result.plan)
    assert short.result.plan == plain.result.plan  # the search itself is untouched
    assert short.shortening.length_before == plain.result.L
    assert len(short.plan) < plain.result.L and validate_plan(task, short.plan).ok
    d = short.to_dict()
    assert d["L"] == len(short.plan) and d["shortening"]["L_search"] == plain.result.L
    assert d["shortening"]["search_plan_names"] == plain.result.plan_names
    assert f"L={len(short.plan)} (search {plain.result.L};" in short.figures_line()


def test_cli_shorten_flag(gripper_files, capsys):
    import json

    from jaxpne.cli import main

    d, p = (str(x) for x in gripper_files)
    assert main(["plan", d, p, "--engine", "reference", "--json", "--mode", "paper"]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert "shortening" not in plain
    assert main(["plan", d, p, "--engine", "reference", "--json", "--mode", "paper", "--shorten"]) == 0
    short = json.loads(capsys.readouterr().out)
    assert short["shortening"]["L_search"] == plain["L"] > short["L"] == len(short["plan_names"])
    assert main(["plan", d, p, "--engine", "reference", "--mode", "paper", "--no-shorten"]) == 0
    assert "(search " not in capsys.readouterr().out


def test_robust_mode_shortens_by_default_and_no_shorten_turns_it_off(tmp_path, capsys):
    """The robust and dual presets turn shortening on; --no-shorten overrides it; the paper mode leaves it off."""
    import json

    from jaxpne.cli import main
    from jaxpne.problems.generators import write_problem

    domain, problem = write_problem("gripper", tmp_path, seed=1)
    runs = {}
    for flags in (["--mode", "robust"], ["--mode", "robust", "--no-shorten"], ["--mode", "paper"], []):
        assert main(["plan", str(domain), str(problem), "--engine", "reference", "--json", *flags]) == 0
        runs[" ".join(flags)] = json.loads(capsys.readouterr().out)
    robust = runs["--mode robust"]
    assert "shortening" in robust and robust["L"] == robust["shortening"]["L_shortened"]
    assert robust["L"] <= robust["shortening"]["L_search"]
    assert "shortening" not in runs["--mode robust --no-shorten"]
    assert "shortening" not in runs["--mode paper"]
    assert "shortening" in runs[""]  # the default mode (dual) shortens as the robust preset does

"""Hostile command lines: bad numbers, task arguments and output paths, in every sub-command.

Each case (``tests/hostile_cases.py``) checks the exit code, that no traceback is printed, and the
words of the message (the parameter named, what is wrong). In-process through ``jaxpne.cli.main``.
"""

import pytest

from hostile_cases import NUMBER_CASES, OUTPUT_CASES, TASK_CASES, build_inputs, check_case, run_in_process

CASES = NUMBER_CASES + TASK_CASES + OUTPUT_CASES


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return build_inputs(tmp_path_factory.mktemp("hostile"))


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_command_line(case, inputs, capsys, monkeypatch):
    code, output = run_in_process(case, inputs, capsys, monkeypatch)
    check_case(case, inputs, code, output)


def test_refused_bearings_writes_nothing(tmp_path, capsys):
    from jaxpne.cli import main

    out = tmp_path / "out"
    assert main(["bearings", "0", "--out", str(out)]) == 2
    assert not out.exists()
    assert main(["bearings", "1", "--out", str(out)]) == 0
    # the default reading (the cell's: inspection place of capacity one), and no temporary file left
    assert sorted(p.name for p in out.iterdir()) == ["bearing-b1-hi1.pddl", "bearing-domain-hi1.pddl"]


def test_plan_json_holds_names_and_validate_reads_it(tmp_path, inputs, capsys):
    import json

    from jaxpne.cli import main

    assert main(["plan", inputs["domain"], inputs["problem"], "--engine", "reference", "--json"]) == 0
    text = capsys.readouterr().out
    data = json.loads(text)
    assert all(isinstance(s, str) for s in data["plan"]) and data["plan"][-1].startswith("(")
    assert all(isinstance(i, int) for i in data["plan_indices"]) and len(data["plan_indices"]) == len(data["plan"])
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(text)
    assert main(["validate", inputs["domain"], inputs["problem"], str(plan_file)]) == 0
    assert f"valid plan of length {len(data['plan'])}" in capsys.readouterr().out


def test_search_config_refuses_what_the_engines_cannot_run():
    import math

    from jaxpne.core.errors import PlanningInputError
    from jaxpne.search import SearchConfig

    for bad in (dict(c=math.nan), dict(c=math.inf), dict(kappa=math.nan), dict(kappa=-1.0), dict(beta=-1),
                dict(beta=10**10), dict(max_nodes=0), dict(max_nodes=10**12), dict(seed=-1), dict(seed=2**32),
                dict(beta=True), dict(max_nodes=2.5)):
        with pytest.raises(PlanningInputError, match=f"SearchConfig.{next(iter(bad))}"):
            SearchConfig(**bad)
        with pytest.raises(ValueError):  # library callers that catch ValueError keep working
            SearchConfig(**bad)
    SearchConfig(c=0.0, kappa=0.0, beta=0, max_nodes=1, seed=0)


def test_internal_errors_are_reported_as_bugs(monkeypatch, capsys):
    from jaxpne.apps.cmd import main as cli

    def broken(args):
        raise AssertionError("the search returned an invalid plan")

    monkeypatch.setattr(cli, "cmd_ground", broken)
    assert cli.main(["ground", "--bearings", "1"]) == 70
    err = capsys.readouterr().err
    assert "internal error (a bug in jaxpne" in err and "AssertionError" in err and "Traceback" not in err

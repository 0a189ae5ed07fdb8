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


# --- what a failure leaves behind, and what messages echo -----------------------------------------

from hostile_cases import LONG_INPUT_CASES, case  # noqa: E402


@pytest.mark.parametrize("case_id", LONG_INPUT_CASES)
def test_a_huge_input_line_is_not_echoed(case_id, inputs, capsys, monkeypatch):
    (c,) = [c for c in CASES if c.id == case_id]
    code, output = run_in_process(c, inputs, capsys, monkeypatch)
    assert code == 2 and len(output) < 1000, len(output)  # the line itself is 200 KB


def test_a_failed_replay_prints_no_note(inputs, capsys, monkeypatch):
    code, output = run_in_process(case("x", "replay {b1_plan_invalid} --bearings 1", 2), inputs, capsys, monkeypatch)
    assert code == 2 and "not applicable" in output
    assert "note:" not in output and "built its motion" not in output


def _tree(root):
    """Every path under ``root`` with its bytes (``None`` for a folder): what a command left there."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes()) for p in sorted(root.rglob("*"))}


def _fail_after_staging(monkeypatch, module: str, name: str):
    """Make ``module.name`` raise, as a failure in the middle of a command's output would."""
    import importlib

    def broken(*args, **kwargs):
        raise RuntimeError("failed half-way")

    monkeypatch.setattr(importlib.import_module(module), name, broken)


# (id, argv, exit code, setup): each command fails where it would have written its output; the
# folder of its output paths holds files from before (``old.txt``, and the output file itself where
# the command overwrites one) that must come back unchanged, and nothing new.
LEFTOVER_CASES = [
    ("plan-no-plan", "plan {domain} {problem} --engine reference --max-nodes 1 --plan-out {work}/plan.txt", 3, None),
    ("plan-fails-writing", "plan {domain} {problem} --engine reference --plan-out {work}/old.txt", 70,
     ("jaxpne.core.plans", "format_ipc")),
    ("bearings-fails-writing", "bearings 2 --out {work}/new-folder", 70, ("jaxpne.problems.bearing", "bearing_problem")),
    ("generate-bad-size", "generate gripper --out {work}/gen --size balls=0", 2, None),
    ("table-no-bearings", "table --bearings --out {work}", 2, None),
    ("replay-invalid-plan", "replay {b1_plan_invalid} --bearings 1 --html {work}/r.html", 2, None),
    pytest.param("replay-fails-on-the-page", "replay {b1_plan} --bearings 1 --html {work}/old.txt", 70,
                 ("jaxpne.apps.playback.replay", "static_page"), marks=pytest.mark.slow),  # a Meshcat server: 8-30 s
    ("motion-invalid-plan", "motion {b1_plan_invalid} --bearings 1 --out {work}/traj.json", 2, None),
    ("localize-bad-hide", "localize --bearings 2 --hide be9 --out {work}/det.json", 2, None),
    ("tree-second-file-fails", "tree {domain} {problem} --max-nodes 20 --svg {work}/t.svg --png {work}/t.png", 70,
     ("matplotlib.backends.backend_agg", "FigureCanvasAgg.print_png")),
    ("sweep-fails-before-a-row", "sweep {grid} --out {work}/rows/rows.csv --workers 1 --no-progress", 70,
     ("jaxpne.apps.sweep.runner", "_local")),
    ("validate-no-cache", "validate {domain} {problem} {plan_invalid} --no-cache", 4, None),
    ("ground-no-cache", "ground {domain} {problem} --no-cache", 0, None),
]


@pytest.mark.parametrize("case_id,argv,exit_code,breaks", LEFTOVER_CASES,
                         ids=[c.values[0] if hasattr(c, "values") else c[0] for c in LEFTOVER_CASES])
def test_a_failed_command_leaves_nothing(case_id, argv, exit_code, breaks, inputs, tmp_path, capsys, monkeypatch):
    from jaxpne.cli import main

    work = tmp_path / "work"
    work.mkdir()
    (work / "old.txt").write_text("written before the command\n")
    cache = tmp_path / "cache"
    monkeypatch.setenv("JAXPNE_CACHE_DIR", str(cache))  # the cache is an output too: --no-cache writes none
    grid = tmp_path / "grid.toml"
    grid.write_text('timeout_s = 60\nplanners = ["pyperplan"]\n[[problems]]\nset = "reach"\nreading = "reach"\n'
                    'bearings = [1, 1]\n')
    if breaks is not None:
        module, name = breaks
        if "." in name:  # a method: Class.method
            import importlib

            cls, method = name.split(".")
            monkeypatch.setattr(getattr(importlib.import_module(module), cls), method,
                                lambda *a, **k: (_ for _ in ()).throw(RuntimeError("failed half-way")))
        else:
            _fail_after_staging(monkeypatch, module, name)
    before = _tree(work)
    code = main([a.format(**inputs, work=work, grid=grid) for a in argv.split()])
    output = capsys.readouterr()
    assert code == exit_code, output
    assert "Traceback" not in output.out + output.err
    assert _tree(work) == before, sorted(set(_tree(work)) - set(before))
    if "--no-cache" in argv:
        assert not cache.exists() or not any(p.is_file() for p in cache.rglob("*"))


def test_output_files_are_all_or_nothing(tmp_path):
    """The renames of a set come after all its writing; one that cannot be renamed (its name is a
    folder now) takes the set back: nothing of it is left, folders made for it are removed."""
    from jaxpne.core.errors import PlanningInputError
    from jaxpne.core.inputs import OutputFiles, write_output_text

    (tmp_path / "b.txt").mkdir()
    with pytest.raises(PlanningInputError, match="b.txt"):
        with OutputFiles() as files:
            files.write_text(tmp_path / "new" / "a.txt", "a", "--out")
            files.write_text(tmp_path / "b.txt", "b", "--out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.txt"]
    write_output_text(tmp_path / "c.txt", "first", "--out")
    with pytest.raises(KeyboardInterrupt):
        with OutputFiles() as files:
            files.write_text(tmp_path / "c.txt", "second", "--out")
            raise KeyboardInterrupt
    assert (tmp_path / "c.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.txt", "c.txt"]


def _fake_table_rows(monkeypatch):
    """Table rows without running Table I (what is written is under test here, not the rows)."""
    from jaxpne.apps.eval import table1 as table

    def rows(bearings, engine="jax"):
        return [table.Row(b, 6 * b, key, 100 * b, 10 * b, 5 * b, 79, 0.01, 0.5, 100 * b, 6 * b)
                for b in bearings for key, *_ in table.METHODS]

    monkeypatch.setattr(table, "run_rows", rows)
    monkeypatch.setattr(table, "solver_build_time", lambda: 0.0)


def test_table_out_is_all_or_nothing(tmp_path, capsys, monkeypatch):
    from jaxpne.cli import main

    _fake_table_rows(monkeypatch)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.md").write_text("# kept\n\nhand-written prose\n")
    before = _tree(out)
    _fail_after_staging(monkeypatch, "jaxpne.apps.eval.table1", "check_claims")  # after the CSV, plots and table1.md
    assert main(["table", "--bearings", "1", "2", "3", "--out", str(out), "--engine", "reference"]) == 70
    assert _tree(out) == before


@pytest.mark.slow  # two tables' plots (matplotlib): 10-20 s here
def test_table_out_writes_every_file_and_keeps_the_prose(tmp_path, capsys, monkeypatch):
    from jaxpne.cli import main

    _fake_table_rows(monkeypatch)
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.md").write_text("# kept\n\nhand-written prose\n")
    assert main(["table", "--bearings", "1", "2", "3", "--out", str(out), "--engine", "reference"]) == 0
    assert sorted(_tree(out)) == ["results.md", "table1.csv", "table1.md", "table_D_vs_N.png", "table_TL_vs_N.png"]
    doc = (out / "results.md").read_text()
    assert doc.startswith("# kept\n\nhand-written prose\n") and "<!-- BEGIN table1 -->" in doc
    assert "<!-- BEGIN claims -->" in doc


def test_every_command_that_reads_a_cache_takes_no_cache():
    from jaxpne.apps.cmd.main import WRITE_ONLY_COMMANDS, build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    for name, p in sub.choices.items():
        assert ("--no-cache" in p._option_string_actions) == (name not in WRITE_ONLY_COMMANDS), name
    assert parser.parse_args(["plan", "--bearings", "1", "--no-cache"]).no_cache


def test_no_cache_turns_every_cache_off_for_the_command_only(monkeypatch, tmp_path):
    import os

    from jaxpne.core import caches

    from jaxpne.apps.cmd import main as cli
    from jaxpne.search.jax import compile_cache

    monkeypatch.delenv("JAXPNE_NO_CACHE", raising=False)
    seen = {}

    def probe(args):
        seen.update(off=not caches.caches_enabled(), jax=compile_cache.default_cache_dir())
        return 0

    monkeypatch.setattr(cli, "cmd_ground", probe)
    assert cli.main(["ground", "--bearings", "1", "--no-cache"]) == 0
    assert seen == {"off": True, "jax": None} and "JAXPNE_NO_CACHE" not in os.environ
    assert cli.main(["ground", "--bearings", "1"]) == 0
    assert seen["off"] is False and seen["jax"] is not None

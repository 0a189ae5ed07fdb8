"""The sweep runner: grid files, resumable rows, timeouts that kill, the Dask cluster path, and the
small version of the peer comparison. Problems are generated bearing readings (nothing outside the clone)."""

import csv
import os
import time
from pathlib import Path

import pytest

from jaxpne.cli import main as cli_main
from jaxpne.core.errors import PlanningInputError
from jaxpne.apps.eval.peers import run_process
from jaxpne.apps.sweep import OUTCOME_FIELDS, latest_rows, load_grid, read_rows, run_sweep
from jaxpne.apps.sweep.summary import coverage_table, d_vs_n_table, report_text
from jaxpne.core.stats import linear_fit

GRID = """
timeout_s = {timeout}
planners = {planners}
[settings]
max_nodes = [100000]
[[problems]]
set = "reach"
reading = "reach"
bearings = [1, {last}]
"""


def write_grid(tmp_path, planners=("pyperplan",), last=3, timeout=120, name="grid.toml"):
    path = tmp_path / name
    path.write_text(GRID.format(timeout=timeout, planners=list(planners), last=last).replace("'", '"'))
    return path


def outcomes(rows):
    return sorted(tuple(r[k] for k in OUTCOME_FIELDS) for r in rows)


def test_grid_expands_peers_once_and_jaxpne_per_setting(tmp_path):
    path = tmp_path / "g.toml"
    path.write_text(GRID.format(timeout=5, planners='["paper", "pyperplan"]', last=2)
                    .replace("max_nodes = [100000]", "max_nodes = [100000]\nbeta = [3, 5]"))
    grid = load_grid(path)
    keys = [c.key for c in grid.cells()]
    assert keys == ["reach/b01|paper|beta=3,max_nodes=100000", "reach/b01|paper|beta=5,max_nodes=100000",
                    "reach/b01|pyperplan|-", "reach/b02|paper|beta=3,max_nodes=100000",
                    "reach/b02|paper|beta=5,max_nodes=100000", "reach/b02|pyperplan|-"]
    assert [c.key for c in grid.cells(planners=["pyperplan"])] == ["reach/b01|pyperplan|-", "reach/b02|pyperplan|-"]


def test_yaml_grid_reads_like_toml(tmp_path):
    (tmp_path / "g.yaml").write_text("timeout_s: 5\nplanners: [pyperplan]\nproblems:\n"
                                     "  - {set: r, reading: return, bearings: [2, 3]}\n")
    assert [c.key for c in load_grid(tmp_path / "g.yaml").cells()] == ["r/b02|pyperplan|-", "r/b03|pyperplan|-"]


@pytest.mark.parametrize("text, words", [
    ("timeout_s = -1\nplanners = ['x']\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "timeout_s"),
    ("timeout_s = nan\nplanners = ['x']\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "timeout_s"),
    ("planners = []\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "planners"),
    ("planners = ['x']\n[[problems]]\nset='a'\nreading='nope'\nbearings=[1,2]", "unknown reading 'nope'"),
    ("planners = ['x']\n[[problems]]\nset='a'\nreading='reach'\nbearings=[3,2]", "'bearings'"),
    ("planners = ['x']\n[settings]\nbeta=[-1]\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "settings.beta"),
    ("planners = ['x']\n[settings]\nmax_nodes=[0]\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "settings.max_nodes"),
    ("planners = ['x']\n[settings]\nmax_nodes=[1e30]\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "settings.max_nodes"),
    ("planners = ['x']\n[settings]\nwidth=[1]\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "settings.width"),
    ("planners = ['x']\n[[problems]]\nset='a'\nglob='nothing/*.pddl'", "matches no problem file"),
    ("planners = ['x'\n", "invalid TOML"),
    ("planners = ['a b']\n[[problems]]\nset='a'\nreading='reach'\nbearings=[1,2]", "planner name"),
])
def test_bad_grid_is_an_input_error_naming_the_file(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(PlanningInputError) as err:
        load_grid(path)
    assert words in str(err.value) and str(path) in str(err.value)


def test_cli_sweep_bad_grid_exits_2(tmp_path, capsys):
    (tmp_path / "bad.toml").write_bytes(b"\xff\xfe")
    assert cli_main(["sweep", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "rows.csv")]) == 2
    assert "not UTF-8" in capsys.readouterr().err
    assert cli_main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "rows.csv")]) == 2


def test_cli_sweep_bad_arguments_exit_2(tmp_path, capsys):
    grid = str(write_grid(tmp_path, last=1))
    out = str(tmp_path / "rows.csv")
    assert cli_main(["sweep", grid, "--out", out, "--workers", "0"]) == 2  # argparse names --workers
    assert cli_main(["sweep", grid, "--out", out, "--planners", "robst"]) == 2
    assert cli_main(["sweep", grid, "--out", out, "--sets", "ipc"]) == 2
    assert cli_main(["sweep", grid, "--out", str(tmp_path)]) == 2  # a folder, not a rows file
    assert cli_main(["sweep", grid, "--out", out, "--cluster", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    for words in ("--workers", "'robst' is not a planner", "'ipc' is not a problem set", "not a regular file",
                  "cannot reach a Dask scheduler"):
        assert words in err
    assert "Traceback" not in err


def test_interrupted_sweep_resumes_without_redoing_finished_rows(tmp_path):
    grid = load_grid(write_grid(tmp_path, last=4))
    out = tmp_path / "rows.csv"

    def stop_after_two(row, seen=[]):
        seen.append(row["key"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(grid, out, workers=1, progress=False, on_row=stop_after_two)
    first = [r["key"] for r in read_rows(out)]
    assert len(first) == 2
    with out.open("a") as f:  # a row cut short by the interrupt: it is dropped and run again
        f.write("reach/b04|pyperplan|-,reach,b04,4,24,pyper")
    again = run_sweep(grid, out, workers=2, progress=False)
    assert again.skipped == 2 and sorted(again.ran) == sorted(set(c.key for c in grid.cells()) - set(first))
    rows = read_rows(out)
    assert sorted(r["key"] for r in rows) == sorted(c.key for c in grid.cells())  # each key exactly once
    assert all(r["status"] == "solved" for r in rows), rows
    assert run_sweep(grid, out, progress=False).ran == []  # nothing left to do


def test_rows_file_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "rows.csv"
    out.write_text("a,b\n1,2\n")
    with pytest.raises(PlanningInputError, match="columns"):
        run_sweep(load_grid(write_grid(tmp_path, last=1)), out, progress=False)


def test_run_that_exceeds_its_time_is_killed_and_recorded_as_timeout(tmp_path):
    # 2 ms is less than any Python interpreter start (pyperplan alone can finish in 50 ms on an idle
    # machine): the planner cannot finish, whatever the load.
    grid = load_grid(write_grid(tmp_path, planners=("pyperplan", "paper"), last=1, timeout=0.002))
    out = tmp_path / "rows.csv"
    start = time.perf_counter()
    run_sweep(grid, out, workers=2, progress=False)
    rows = read_rows(out)
    assert {r["status"] for r in rows} == {"timeout"} and len(rows) == 2
    assert all(0.002 <= float(r["wall_s"]) < 5 for r in rows)
    assert time.perf_counter() - start < 30


def test_redo_reruns_timeouts_and_the_last_row_counts(tmp_path):
    out = tmp_path / "rows.csv"
    run_sweep(load_grid(write_grid(tmp_path, last=1, timeout=0.002, name="short.toml")), out, progress=False)
    assert [r["status"] for r in read_rows(out)] == ["timeout"]
    grid = load_grid(write_grid(tmp_path, last=1, name="long.toml"))
    assert run_sweep(grid, out, progress=False).ran == []  # a timeout row is finished ...
    assert len(run_sweep(grid, out, progress=False, redo=("timeout",)).ran) == 1  # ... unless redone
    rows = read_rows(out)
    assert [r["status"] for r in rows] == ["timeout", "solved"]
    assert [r["status"] for r in latest_rows(rows)] == ["solved"]


def _state(pid: int) -> str | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return None


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to see the grandchild")
def test_timeout_kills_the_whole_process_group(tmp_path):
    # The planner's own child (as Fast Downward's search is) must die with it.
    run = run_process(["bash", "-c", "sleep 60 & echo $!; wait"], tmp_path, 0.5)
    assert run.timed_out
    pid = int(run.stdout.split()[0])
    for _ in range(50):
        if _state(pid) in (None, "Z"):
            break
        time.sleep(0.1)
    assert _state(pid) in (None, "Z"), f"grandchild {pid} still running"


def test_dask_cluster_rows_equal_local_rows(tmp_path):
    distributed = pytest.importorskip("distributed")
    grid = load_grid(write_grid(tmp_path, planners=("pyperplan",), last=2))
    local, remote = tmp_path / "local.csv", tmp_path / "cluster.csv"
    run_sweep(grid, local, workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  worker_class=distributed.Nanny) as cluster:
        outcome = run_sweep(grid, remote, cluster=cluster.scheduler_address, progress=False)
    assert len(outcome.ran) == 2
    assert outcomes(read_rows(remote)) == outcomes(read_rows(local))
    assert all(r["status"] == "solved" and r["plan_sha1"] for r in read_rows(remote))


def test_linear_fit_on_hand_made_points():
    slope, intercept, r2 = linear_fit([6, 12, 18, 24], [10, 20, 30, 40])
    assert slope == pytest.approx(10 / 6) and intercept == pytest.approx(0, abs=1e-9) and r2 == pytest.approx(1)
    assert linear_fit([6, 12, 18], [1, 100, 1])[2] == pytest.approx(0, abs=1e-9)
    assert linear_fit([6, 12], [1, 2], min_points=3) is None  # the sweep's D-against-N needs three bearings
    assert linear_fit([6, 12], [1, 2]) == pytest.approx((1 / 6, 0, 1))
    assert linear_fit([6, 6, 6], [1, 2, 3]) is None  # no line through one N


def test_small_comparison_two_problems_two_planners(tmp_path):
    """The comparison in small: the paper mode and pyperplan on reach b = 1, 2, through the CLI."""
    path = write_grid(tmp_path, planners=("paper", "pyperplan"), last=2)
    out = tmp_path / "rows.csv"
    assert cli_main(["sweep", str(path), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    rows = read_rows(out)
    assert len(rows) == 4 and all(r["status"] == "solved" for r in rows), rows
    by = {(r["planner"], r["b"]): r for r in rows}
    # Every reach plan for one bearing needs at least: pick, 3 faces at cam1, handover, top at cam2,
    # place for inspection, pick it again, hand back, discard = 10 steps (docs/bearing-domain.md).
    assert all(int(r["L"]) >= 10 for r in rows)
    assert int(by[("paper", "1")]["D"]) > 0 and float(by[("paper", "1")]["search_s"]) > 0
    assert by[("pyperplan", "1")]["D"] == "" and by[("pyperplan", "1")]["N"] == "6"
    header, table = coverage_table(rows)
    assert [line[:3] for line in table] == [["reach", "paper", "2/2"], ["reach", "pyperplan", "2/2"]]
    _, fits = d_vs_n_table(rows)
    assert fits[0][:3] == ["reach", "paper", "2 of 2 (max 2)"] and fits[0][-1] is None  # 2 points: no fit
    assert "| reach | paper | 2/2 |" in report_text(rows)
    with out.open() as f:
        assert next(csv.reader(f))[0] == "key"


def test_jaxpne_child_runs_this_checkout(tmp_path, monkeypatch):
    from jaxpne.apps.sweep.planners import _child_env

    monkeypatch.setenv("PYTHONPATH", "/elsewhere")
    env = _child_env()
    root = str(Path(__file__).resolve().parent.parent)
    assert env["PYTHONPATH"].split(os.pathsep) == [root, "/elsewhere"]


def test_compare_script_reports_from_rows(tmp_path):
    """scripts/compare_peers.py --report-only on rows of the small comparison: section and plots."""
    import importlib.util

    script = Path(__file__).resolve().parent.parent / "scripts" / "compare_peers.py"
    spec = importlib.util.spec_from_file_location("compare_peers", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    rows = tmp_path / "rows.csv"
    grid = load_grid(write_grid(tmp_path, planners=("pyperplan",), last=3))
    run_sweep(grid, rows, workers=2, progress=False)
    results = tmp_path / "docs" / "results.md"
    results.parent.mkdir()
    results.write_text("# Results\n\nhand-written prose\n")
    assert module.main(["--report-only", "--rows", str(rows), "--results", str(results)]) == 0
    text = results.read_text()
    assert "hand-written prose" in text and "<!-- BEGIN comparison -->" in text
    assert "| reach | pyperplan | 3/3 |" in text
    assert (results.parent / "compare_D_vs_N.png").stat().st_size > 0
    assert (results.parent / "compare_wall_vs_N.png").stat().st_size > 0


def test_jaxpne_input_error_is_an_error_row(tmp_path):
    """A jaxpne mode the CLI does not know is passed on as --mode and comes back as an error row."""
    from jaxpne.apps.sweep.grid import Cell, ProblemSpec
    from jaxpne.apps.sweep.planners import jaxpne_command, run_cell

    spec = ProblemSpec("reach", "b01", reading="reach", bearings=1)
    cell = Cell(spec, "no-such-mode", (("max_nodes", 1000), ("prune_repeated_states", True)), 120)
    cmd = jaxpne_command(cell, Path("d.pddl"), Path("p.pddl"), Path("x.plan"))
    assert cmd[cmd.index("--mode") + 1] == "no-such-mode" and "--prune-repeated-states" in cmd and "--no-ar" in cmd
    from jaxpne.search.presets import DEFAULT_MODE, MODES

    for mode in MODES:  # the command line's default runs without the flag (an older checkout may lack it)
        cmd = jaxpne_command(Cell(spec, mode), Path("d"), Path("p"), Path("x"))
        assert ("--mode" in cmd) == (mode != DEFAULT_MODE) and (mode in cmd) == (mode != DEFAULT_MODE)
    row = run_cell(cell)
    assert row["status"] == "error" and "exit 2" in row["note"], row


def test_the_comparison_grid_covers_every_set_reading_and_mode():
    """data/grids/compare.toml, read as data (no ../shared needed): the 30 and the 48, every reading at
    b = 1..16, the free-placement ones also at 24 and 32, both jaxpne modes and the four peers."""
    import tomllib

    from jaxpne.problems.domains.readings import FREE_PLACEMENT, READINGS
    from jaxpne.search.presets import MODES
    from jaxpne.apps.sweep import PEERS

    grid = tomllib.loads((Path(__file__).resolve().parent.parent / "data/grids/compare.toml").read_text())
    # the paper's mode and the width-based one (the default, or one flag away), beside the four peers
    assert set(grid["planners"]) == {"paper", "robust"} | set(PEERS) and set(grid["planners"]) & set(MODES)
    assert grid["timeout_s"] == 30 and grid["settings"]["max_nodes"] == [1_000_000]
    globs = {g for e in grid["problems"] if "glob" in e for g in e["glob"]}
    assert {"../../../shared/benchmarks/*/*.pddl", "../../../shared/benchmarks-wide/*/*.pddl"} <= globs
    counts = {}
    for e in grid["problems"]:
        if "reading" in e:
            first, last = e["bearings"]
            counts.setdefault(e["reading"], set()).update(range(first, last + 1))
            assert not e.get("action_reduction", False)
    assert set(counts) == set(READINGS)
    for reading, bs in counts.items():
        assert bs == set(range(1, 17)) | ({24, 32} if reading in FREE_PLACEMENT else set()), reading

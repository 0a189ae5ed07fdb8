"""The command line: set-up commands, sizes, validation and exit codes."""

import json
import subprocess
import sys
from pathlib import Path

from jaxpne.cli import main
from jaxpne.core.errors import EXIT_BAD_INPUT, EXIT_INVALID_PLAN, EXIT_OK
from helpers import BEARING1_PLAN

DATA = Path(__file__).parent / "data"


def test_bearings_writes_files(tmp_path):
    # the default is the cell's reading (the inspection place holds one bearing); --reading paper the paper's
    assert main(["bearings", "3", "--out", str(tmp_path)]) == EXIT_OK
    assert "(hi-clear)" in (tmp_path / "bearing-domain-hi1.pddl").read_text()
    text = (tmp_path / "bearing-b3-hi1.pddl").read_text()
    assert "(on be3 t1-s2)" in text and "(on be2 t2-s1)" in text and "(hi-clear)" in text
    assert main(["bearings", "3", "--out", str(tmp_path), "--reading", "paper"]) == EXIT_OK
    assert "hi-clear" not in (tmp_path / "bearing-domain.pddl").read_text()
    assert "hi-clear" not in (tmp_path / "bearing-b3.pddl").read_text()


def test_the_default_bearing_task_is_the_cell_reading_and_table_i_keeps_the_papers(capsys):
    # --bearings B: one bearing on the inspection place at a time (place-hi-* needs (hi-clear));
    # --reading paper: the paper's, which jaxpne table runs
    from jaxpne.problems.bearing import READINGS, TABLE_I_READING

    assert main(["ground", "--bearings", "2", "--json"]) == EXIT_OK
    cell = json.loads(capsys.readouterr().out)
    assert main(["ground", "--bearings", "2", "--json", "--reading", "paper"]) == EXIT_OK
    paper = json.loads(capsys.readouterr().out)
    assert cell["atoms"] == paper["atoms"] + 1  # (hi-clear)
    assert READINGS[TABLE_I_READING] is False  # tests/test_table.py: its numbers, node for node


def test_ground_json_on_bearing_task(capsys):
    assert main(["ground", "--bearings", "2", "--json"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert summary["goal_atoms"] == 12 and summary["action_schemas"] == 17
    assert summary["largest_branching"] >= summary["applicable_initially"] > 0


def test_validate_exit_codes(tmp_path, capsys):
    main(["bearings", "1", "--out", str(tmp_path), "--reading", "paper"])
    d, p = tmp_path / "bearing-domain.pddl", tmp_path / "bearing-b1.pddl"
    good, bad = tmp_path / "good.ipc", tmp_path / "bad.ipc"
    good.write_text("\n".join(BEARING1_PLAN))
    bad.write_text("\n".join(BEARING1_PLAN[1:]))
    assert main(["validate", str(d), str(p), str(good)]) == EXIT_OK
    assert main(["validate", str(d), str(p), str(bad)]) == EXIT_INVALID_PLAN
    out = capsys.readouterr().out
    assert "INVALID: step 1: (present-bottom-top r1 be1 cam1) is not applicable" in out


def test_bad_input_exit_code_and_message(tmp_path):
    bad = tmp_path / "d.pddl"
    bad.write_text((DATA / "mini-domain.pddl").read_text().replace("(handempty))\n", "(handempty)\n", 1))
    proc = subprocess.run([sys.executable, "-m", "jaxpne.cli", "ground", str(bad), str(DATA / "mini-problem.pddl")],
                          capture_output=True, text=True)
    assert proc.returncode == EXIT_BAD_INPUT
    assert f"{bad}:" in proc.stderr and "syntax error" in proc.stderr and "Traceback" not in proc.stderr


def test_progress_lines_only_for_a_phase_past_its_delay(capsys):
    import time

    from jaxpne.apps.cmd.task_args import Progress

    with Progress("grounding", after_s=2.0, every_s=0.1) as progress:
        progress("parsing")  # a fast run: nothing
    assert capsys.readouterr().err == ""
    with Progress("grounding", after_s=0.2, every_s=0.2) as progress:
        progress("parsing the problem")
        time.sleep(0.9)  # one long call (a parse): the line is repeated while it runs
    err = capsys.readouterr().err.splitlines()
    assert len(err) >= 2 and all(line.startswith("jaxpne: grounding (") and line.endswith("parsing the problem")
                                 for line in err), err
    time.sleep(0.4)
    assert capsys.readouterr().err == ""  # stopped with its block

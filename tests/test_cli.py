"""The command line: set-up commands, sizes, validation and exit codes."""

import json
import subprocess
import sys
from pathlib import Path

from jaxpne.cli import main
from jaxpne.errors import EXIT_BAD_INPUT, EXIT_INVALID_PLAN, EXIT_OK
from test_plans import BEARING1_PLAN

DATA = Path(__file__).parent / "data"


def test_bearings_writes_files(tmp_path):
    assert main(["bearings", "3", "--out", str(tmp_path)]) == EXIT_OK
    assert (tmp_path / "bearing-domain.pddl").is_file()
    text = (tmp_path / "bearing-b3.pddl").read_text()
    assert "(on be3 t1-s2)" in text and "(on be2 t2-s1)" in text


def test_ground_json_on_bearing_task(capsys):
    assert main(["ground", "--bearings", "2", "--json"]) == EXIT_OK
    summary = json.loads(capsys.readouterr().out)
    assert summary["goal_atoms"] == 12 and summary["action_schemas"] == 17
    assert summary["largest_branching"] >= summary["applicable_initially"] > 0


def test_validate_exit_codes(tmp_path, capsys):
    main(["bearings", "1", "--out", str(tmp_path)])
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

    from jaxpne.cli_task import Progress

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

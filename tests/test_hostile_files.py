"""Hostile input files (PDDL, plans, scenes) in every sub-command that reads one, and the cases that
need a real process: exit codes, SIGTERM cleanup, the live viewer's server dying with jaxpne."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hostile_cases import (DETECTION_CASES, FILE_CASES, SCENE_CASES, build_inputs, check_case, resolve,
                           run_in_process)

CASES = FILE_CASES + SCENE_CASES + DETECTION_CASES
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    return build_inputs(tmp_path_factory.mktemp("hostile-files"))


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_file(case, inputs, capsys, monkeypatch):
    code, output = run_in_process(case, inputs, capsys, monkeypatch)
    check_case(case, inputs, code, output)


def _jaxpne(*argv, env=None):
    env = dict(env or os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.Popen([sys.executable, "-m", "jaxpne.cli", *argv], cwd=ROOT, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


SUBPROCESS_CASES = [c for c in CASES if c.id in (
    "ground-domain-latin1", "validate-plan-folder", "ik-scene-bad-toml", "ground-duplicate-action",
    "plan-detections-string", "plan-detections-out-of-reach")]


@pytest.mark.parametrize("case", SUBPROCESS_CASES, ids=[c.id for c in SUBPROCESS_CASES])
def test_exit_codes_of_a_real_process(case, inputs):
    proc = _jaxpne(*resolve(case, inputs))
    out, err = proc.communicate(timeout=120)
    check_case(case, inputs, proc.returncode, out + err)


def test_argument_errors_exit_2_in_a_real_process():
    proc = _jaxpne("plan", "--c", "nan")
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "--c" in err and "Traceback" not in err


def test_sigterm_removes_the_temporary_folder(tmp_path):
    # the bearing task grounds through a temporary problem file; SIGTERM during the run must unwind it
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = _jaxpne("ground", "--bearings", "60", "--branching-states", "0", env=dict(os.environ, TMPDIR=str(tmp)))
    deadline = time.monotonic() + 60
    while not any(tmp.iterdir()) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert any(tmp.iterdir()), "the run made no temporary folder to test with"
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM
    assert list(tmp.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, pytest.param(signal.SIGINT, marks=pytest.mark.slow)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_during_the_xla_compile_stops_at_once(sig):
    """XLA's compile is one C++ call of several seconds; a signal during it must not wait for it
    (before: 24.6 s), nor abort in XLA's threads at shutdown (exit 134, "terminate called")."""
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAXPNE_COMPILE_CACHE")}
    env.update(JAX_LOG_COMPILES="1", JAX_PLATFORMS="cpu")  # JAX logs each compile's phases on stderr
    proc = _jaxpne("plan", "--bearings", "2", "--engine", "jax", "--mode", "robust", "--no-ar", env=env)
    seen, deadline = [], time.monotonic() + 240
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        seen.append(line)
        if "MLIR module conversion" in line:  # the next step is XLA's compile
            break
    assert any("MLIR module conversion" in line for line in seen), "".join(seen)[-2000:]
    time.sleep(0.5)
    proc.send_signal(sig)
    _, rest = proc.communicate(timeout=120)
    err = "".join(seen) + rest
    assert "Finished XLA compilation" not in err  # it did not wait for the compile to end
    assert "terminate called" not in err and "Traceback" not in err
    assert proc.returncode == (128 + signal.SIGTERM if sig == signal.SIGTERM else 130), err[-2000:]


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        out += [int(x) for x in (task / "children").read_text().split()]
    return out


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_live_viewer_server_dies_with_a_killed_jaxpne(inputs):
    proc = _jaxpne("replay", inputs["b1_plan"], "--bearings", "1", "--live")
    deadline = time.monotonic() + 120
    line = ""
    while "live viewer at" not in line and time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            pytest.fail(f"replay --live ended early: {proc.stderr.read()}")
    children = _children(proc.pid)
    assert children, "no server child found"
    proc.kill()
    proc.wait(timeout=30)
    deadline = time.monotonic() + 20
    while any(Path(f"/proc/{c}").exists() and "Z" not in Path(f"/proc/{c}/stat").read_text().split()[2]
              for c in children) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = [c for c in children if Path(f"/proc/{c}").exists()
             and Path(f"/proc/{c}/stat").read_text().split()[2] != "Z"]
    assert alive == [], f"server child(ren) {alive} outlived the killed jaxpne"

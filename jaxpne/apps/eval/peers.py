"""Peer planners on the same PDDL: Fast Downward (``up-fast-downward``), LAPKT (BFWS, SIW) and pyperplan.

Each runs as a whole subprocess in a scratch folder, so its wall time includes its own parsing and
grounding, as a user would see it. A run that exceeds its time is killed with its whole process
group (Fast Downward and LAPKT start their own children) and reported as a timeout. Install them
with the ``peers`` extra; LAPKT's default grounder (tarski) also needs Debian's ``gringo``.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from jaxpne.core.plans import parse_plan_text

# LAPKT front-end planner names (lapkt_cmd.py sub-commands) of the planners compared.
LAPKT_PLANNERS = {"bfws": "BFWS", "siw": "SIW_Planner"}


@dataclass
class PeerResult:
    planner: str
    solved: bool
    wall_s: float
    plan: list[str] = field(default_factory=list)  # canonical "(name args)" steps
    note: str = ""
    timed_out: bool = False

    @property
    def length(self) -> int | None:
        return len(self.plan) if self.solved else None


@dataclass
class ProcessRun:
    returncode: int | None  # None: killed at the timeout
    stdout: str
    stderr: str
    wall_s: float

    @property
    def timed_out(self) -> bool:
        return self.returncode is None


def run_process(cmd: list[str], cwd: str | Path, timeout_s: float, env: dict | None = None) -> ProcessRun:
    """Run ``cmd`` as its own process group; beyond ``timeout_s`` kill the whole group.

    Always with ``PYTHONHASHSEED=0``: pyperplan and the Python translators iterate over sets of
    strings, so with another hash seed (random by default; Dask's workers set their own) the same run
    returns a different, equally long plan.
    """
    env = dict(os.environ if env is None else env)
    env["PYTHONHASHSEED"] = "0"
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
        return ProcessRun(proc.returncode, out, err, time.perf_counter() - start)
    except subprocess.TimeoutExpired:
        wall = time.perf_counter() - start
        _kill_group(proc)
        out, err = proc.communicate()
        return ProcessRun(None, out, err, wall)
    except BaseException:  # interrupted (Ctrl-C, a cancelled sweep): leave no planner running
        _kill_group(proc)
        raise


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # the group this run started, and only it
    except ProcessLookupError:
        pass


def fast_downward_script() -> Path | None:
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        return None
    script = Path(spec.submodule_search_locations[0]) / "downward" / "fast-downward.py"
    return script if script.is_file() else None


def lapkt_script() -> Path | None:
    """``lapkt_cmd.py``, the command-line front end the ``lapkt`` wheel installs beside the interpreter."""
    if importlib.util.find_spec("lapkt") is None:
        return None
    for folder in (Path(sys.executable).parent, *(Path(p) for p in os.environ.get("PATH", "").split(os.pathsep))):
        if (folder / "lapkt_cmd.py").is_file():
            return folder / "lapkt_cmd.py"
    return None


def _run(planner: str, cmd: list[str], workdir: Path, plan_file: Path, timeout_s: float,
         success_marker: str | None = None) -> PeerResult:
    run = run_process(cmd, workdir, timeout_s)
    if run.timed_out:
        return PeerResult(planner, False, run.wall_s, note=f"timeout after {timeout_s:g} s", timed_out=True)
    failed = success_marker is not None and success_marker not in run.stdout
    if failed or not plan_file.is_file():
        tail = (run.stdout + run.stderr).strip().splitlines()[-1:] or [""]
        return PeerResult(planner, False, run.wall_s, note=f"no plan (exit {run.returncode}): {tail[0][:120]}")
    steps = [name for name, _ in parse_plan_text(plan_file.read_text(), str(plan_file))]
    return PeerResult(planner, True, run.wall_s, steps)


def run_fast_downward(domain: str | Path, problem: str | Path, alias: str = "lama-first",
                      timeout_s: float = 300.0) -> PeerResult:
    script = fast_downward_script()
    name = f"fd-{alias}"
    if script is None:
        return PeerResult(name, False, 0.0, note="up-fast-downward not installed (pip install -e '.[peers]')")
    with tempfile.TemporaryDirectory(prefix="jaxpne-fd-") as tmp:
        work = Path(tmp)
        cmd = [sys.executable, str(script), "--alias", alias, str(Path(domain).resolve()),
               str(Path(problem).resolve())]
        return _run(name, cmd, work, work / "sas_plan", timeout_s)


def run_lapkt(domain: str | Path, problem: str | Path, planner: str = "bfws",
              timeout_s: float = 300.0) -> PeerResult:
    """LAPKT's BFWS (its default DUAL-BFWS) or SIW, through the ``lapkt_cmd.py`` front end."""
    if planner not in LAPKT_PLANNERS:
        raise ValueError(f"unknown LAPKT planner {planner!r} (known: {', '.join(LAPKT_PLANNERS)})")
    script = lapkt_script()
    if script is None:
        return PeerResult(planner, False, 0.0, note="lapkt not installed (pip install -e '.[peers]')")
    if shutil.which("gringo") is None:
        return PeerResult(planner, False, 0.0, note="gringo not installed (apt-get install gringo)")
    with tempfile.TemporaryDirectory(prefix="jaxpne-lapkt-") as tmp:
        work = Path(tmp)
        cmd = [sys.executable, str(script), LAPKT_PLANNERS[planner], "-d", str(Path(domain).resolve()),
               "-p", str(Path(problem).resolve()), "--plan_file", "plan.ipc"]
        # LAPKT may leave a plan file behind after a failed search; only its exit line says it solved.
        return _run(planner, cmd, work, work / "plan.ipc", timeout_s, "PLANNER_EXIT_CODE: SUCCESS")


def run_pyperplan(domain: str | Path, problem: str | Path, search: str = "gbf", heuristic: str = "hff",
                  timeout_s: float = 300.0) -> PeerResult:
    name = f"pyperplan-{search}-{heuristic}"
    if importlib.util.find_spec("pyperplan") is None:
        return PeerResult(name, False, 0.0, note="pyperplan not installed (pip install -e '.[peers]')")
    with tempfile.TemporaryDirectory(prefix="jaxpne-pyperplan-") as tmp:
        work = Path(tmp)
        d, p = work / "domain.pddl", work / "problem.pddl"
        shutil.copy(domain, d)
        shutil.copy(problem, p)
        cmd = [sys.executable, "-m", "pyperplan", "-s", search, "-H", heuristic, str(d), str(p)]
        return _run(name, cmd, work, work / "problem.pddl.soln", timeout_s)

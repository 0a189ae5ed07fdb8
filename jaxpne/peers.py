"""Peer planners on the same PDDL: Fast Downward (``up-fast-downward``) and pyperplan.

Both run as subprocesses in a scratch folder, so their wall time includes their own parsing and
grounding, as a user would see it. Install them with the ``peers`` extra.
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from jaxpne.plans import parse_plan_text


@dataclass
class PeerResult:
    planner: str
    solved: bool
    wall_s: float
    plan: list[str] = field(default_factory=list)  # canonical "(name args)" steps
    note: str = ""

    @property
    def length(self) -> int | None:
        return len(self.plan) if self.solved else None


def fast_downward_script() -> Path | None:
    spec = importlib.util.find_spec("up_fast_downward")
    if spec is None or not spec.submodule_search_locations:
        return None
    script = Path(spec.submodule_search_locations[0]) / "downward" / "fast-downward.py"
    return script if script.is_file() else None


def _run(planner: str, cmd: list[str], workdir: Path, plan_file: Path, timeout_s: float) -> PeerResult:
    start = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return PeerResult(planner, False, time.perf_counter() - start, note=f"timeout after {timeout_s:.0f} s")
    wall = time.perf_counter() - start
    if not plan_file.is_file():
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-1:] or [""]
        return PeerResult(planner, False, wall, note=f"no plan (exit {proc.returncode}): {tail[0][:120]}")
    steps = [name for name, _ in parse_plan_text(plan_file.read_text(), str(plan_file))]
    return PeerResult(planner, True, wall, steps)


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

"""One cell of a sweep: materialize the problem, run one planner as a whole process, validate, make a row.

Every planner, jaxpne included, runs as its own process with the cell's timeout (killed with its
process group beyond it, then recorded as a ``timeout`` row), so ``wall_s`` is what a user waits
for: interpreter start, parsing, grounding, compilation and search. jaxpne's own search time is
``search_s`` (and its JIT compile time ``compile_s``), read from its JSON output.

Every plan, whoever found it, is replayed by :func:`jaxpne.validate.validate_plan` on jaxpne's
grounding of the same files before the row says ``solved``.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import sys
import tempfile
from pathlib import Path

from jaxpne.search.config import DEFAULT_MODE  # a cell of this mode runs `jaxpne plan` without --mode

PEERS = ("fd-lama-first", "bfws", "siw", "pyperplan")
# jaxpne settings a grid may set: name -> type; each becomes the CLI flag --name-with-dashes.
JAXPNE_SETTINGS = {"beta": int, "c": float, "kappa": float, "max_nodes": int, "seed": int,
                   "prune_repeated": bool, "sigma_per_schema": bool, "anytime": bool}
# A cell of the CLI's default mode (DEFAULT_MODE) runs without --mode; any other, the paper's included, with it.

ROW_FIELDS = ["key", "set", "problem", "b", "N", "planner", "settings", "status", "L", "D", "wall_s",
              "search_s", "compile_s", "timeout_s", "plan_sha1", "note", "host"]
# The columns that must agree between two runs of the same cell (times and host may not).
OUTCOME_FIELDS = ["key", "set", "problem", "b", "N", "planner", "settings", "status", "L", "D", "plan_sha1"]


def materialize(spec, out_dir: Path) -> tuple[Path, Path]:
    """(domain, problem) files of a problem spec; generated readings are written into ``out_dir``."""
    if spec.reading is None:
        return Path(spec.domain), Path(spec.problem)
    from jaxpne.domains.readings import write_reading

    return write_reading(spec.reading, spec.bearings, out_dir)


def jaxpne_command(cell, domain: Path, problem: Path, plan_out: Path) -> list[str]:
    cmd = [sys.executable, "-m", "jaxpne.cli", "plan", str(domain), str(problem), "--json",
           "--plan-out", str(plan_out)]
    if cell.planner != DEFAULT_MODE:
        cmd += ["--mode", cell.planner]
    for key, value in cell.settings:
        flag = "--" + key.replace("_", "-")
        if JAXPNE_SETTINGS[key] is bool:
            cmd += [flag] if value else []
        else:
            cmd += [flag, str(value)]
    if cell.problem.reading is not None and not cell.problem.action_reduction:
        cmd.append("--no-ar")
    return cmd


def _child_env() -> dict:
    """The environment of a jaxpne child: this process's jaxpne first on the path (a checkout, not
    whatever is installed), so the child runs the same code as the sweep."""
    import jaxpne

    env = dict(os.environ)
    root = str(Path(jaxpne.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def _run_jaxpne(cell, domain: Path, problem: Path, work: Path) -> dict:
    from jaxpne.errors import EXIT_NO_PLAN
    from jaxpne.peers import run_process

    plan_out = work / "jaxpne.plan"
    run = run_process(jaxpne_command(cell, domain, problem, plan_out), work, cell.timeout_s, _child_env())
    out = {"wall_s": run.wall_s}
    if run.timed_out:
        return out | {"status": "timeout", "note": f"killed after {cell.timeout_s:g} s"}
    try:
        data = json.loads(run.stdout)
    except json.JSONDecodeError:  # no search result: an input error (2), or "no plan" proved before searching (3)
        tail = (run.stderr.strip().splitlines() or [""])[-1]
        status = "no_plan" if run.returncode == EXIT_NO_PLAN else "error"
        return out | {"status": status, "note": f"exit {run.returncode}: {tail[:160]}"}
    out |= {"D": data.get("D"), "search_s": data.get("T_L"), "compile_s": data.get("compile_time_s")}
    if run.returncode == 0 and plan_out.is_file():
        out["plan_file"] = plan_out
    else:
        out |= {"status": "no_plan", "note": str(data.get("reason", f"exit {run.returncode}"))}
    return out


def _run_peer(cell, domain: Path, problem: Path) -> dict:
    from jaxpne import peers

    if cell.planner == "fd-lama-first":
        r = peers.run_fast_downward(domain, problem, "lama-first", cell.timeout_s)
    elif cell.planner == "pyperplan":
        r = peers.run_pyperplan(domain, problem, timeout_s=cell.timeout_s)
    else:
        r = peers.run_lapkt(domain, problem, cell.planner, cell.timeout_s)
    out = {"wall_s": r.wall_s}
    if r.timed_out:
        return out | {"status": "timeout", "note": r.note}
    if not r.solved:
        return out | {"status": "no_plan" if r.wall_s > 0 else "error", "note": r.note}
    return out | {"steps": r.plan}


def _validate(task, out: dict) -> dict:
    from jaxpne.errors import PlanningInputError
    from jaxpne.plans import read_plan
    from jaxpne.task import canonical_action_name
    from jaxpne.validate import validate_plan

    try:
        if "plan_file" in out:
            plan = read_plan(task, out.pop("plan_file"))
        else:
            plan = [task.action_index(canonical_action_name(s)) for s in out.pop("steps")]
    except (PlanningInputError, KeyError) as e:
        return out | {"status": "invalid_plan", "note": f"plan names an unknown action: {e}"[:200]}
    check = validate_plan(task, plan)
    if not check.ok:
        return out | {"status": "invalid_plan", "note": check.message[:200]}
    text = "\n".join(task.action_names[a] for a in plan)
    return out | {"status": "solved", "L": len(plan), "plan_sha1": hashlib.sha1(text.encode()).hexdigest()[:12]}


def run_cell(cell) -> dict:
    """Run one cell and return its row (a dict over :data:`ROW_FIELDS`). Never raises for a planner's
    failure: that is a row with status ``error``, ``no_plan``, ``timeout`` or ``invalid_plan``."""
    from jaxpne.errors import JaxpneError
    from jaxpne.grounding import load_task

    spec = cell.problem
    row = dict.fromkeys(ROW_FIELDS, "")
    row |= {"key": cell.key, "set": spec.set, "problem": spec.name, "b": spec.bearings or "",
            "planner": cell.planner, "settings": cell.settings_label, "timeout_s": cell.timeout_s,
            "host": socket.gethostname()}
    with tempfile.TemporaryDirectory(prefix="jaxpne-sweep-") as tmp:
        work = Path(tmp)
        domain, problem = materialize(spec, work)
        try:
            task = load_task(domain, problem)
        except JaxpneError as e:  # jaxpne cannot ground it: no plan can be validated either
            return row | {"status": "error", "note": f"grounding: {e}"[:200]}
        row["N"] = task.num_subgoals
        out = _run_peer(cell, domain, problem) if cell.planner in PEERS else _run_jaxpne(cell, domain, problem, work)
        if "plan_file" in out or "steps" in out:
            out = _validate(task, out)
    for k in ("wall_s", "search_s", "compile_s"):
        if isinstance(out.get(k), float):
            out[k] = round(out[k], 4)
    return row | {k: ("" if v is None else v) for k, v in out.items()}

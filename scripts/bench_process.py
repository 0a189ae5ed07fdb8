#!/usr/bin/env python
"""Whole-process wall time of ``jaxpne plan`` beside Fast Downward (lama-first) on the same PDDL files.

    python scripts/bench_process.py                          # bearing b = 8, 10 rounds
    python scripts/bench_process.py --rounds 20 --baseline-src /path/to/older/checkout
    python scripts/bench_process.py --phases --rounds 5 --baseline-src ...  # phases inside the process
    python scripts/bench_search.py --sections process        # the same, as a section of the benchmark
    python scripts/bench_process.py --problems D1 P1 D2 P2 --mode robust --rounds 3 --baseline-src ...

Every round runs each command once, in turn (alternating, so that a change of the machine's load
hits every command alike); the table gives the median, the quartiles and the extremes over the
rounds, the ratio of medians to Fast Downward, the CPU seconds (user + system, the process and the
children it waits for: on a loaded machine the steadier figure) and the load average before and
after. Commands:

- ``jaxpne plan`` with the ground task not cached (its entry deleted before each run, so the run
  parses, grounds and stores it: a first run on these files) and cached (the entry from the run
  before: a repeated run on unchanged files). Both read the IK table from its cache, as every run
  after the first on a machine does.
- ``--baseline-src DIR``: ``jaxpne plan`` of another checkout (e.g. the code before a change).
- ``fast-downward.py --alias lama-first`` (``up-fast-downward``, as :mod:`jaxpne.apps.eval.peers` runs it).
- ``jaxpne plan --help`` and ``jaxpne plan`` on a missing file (exit 2): start-up alone.

``--problems``: the given PDDL files instead of the bearing task, each as a first run on new files
(``JAXPNE_TASK_CACHE=0``), with an empty cache folder (``JAXPNE_CACHE_DIR`` new for every run: no
compiled search, no parser tables) and with a warm one (the folder the warm-up round filled), for
this checkout and ``--baseline-src``, beside Fast Downward; the table adds D, L and the engine that
finished (from ``--json``).

All children run without ``PYTHONDONTWRITEBYTECODE`` (a warm-up round writes the bytecode caches,
as an installed package has them; Fast Downward's translator ships its own).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def quartiles(values):
    q = statistics.quantiles(values, n=4, method="inclusive") if len(values) > 1 else [values[0]] * 3
    return q[0], q[1], q[2]


def commands_for(domain: str, problem: str, tmp: str, baseline_src: str | None):
    """name -> (argv, PYTHONPATH, expected exit code, entry to delete first or None)."""
    from jaxpne.pddl import task_cache
    from jaxpne.apps.eval.peers import fast_downward_script

    # the paper's mode, as these rows were measured before the default became --mode dual
    cli = [sys.executable, "-m", "jaxpne.cli", "plan", "--mode", "paper"]
    entry = task_cache.entry_path(task_cache.task_key(
        domain, Path(domain).read_bytes(), problem, Path(problem).read_bytes()))
    out = {
        "jaxpne plan (ground task not cached)": (cli + [domain, problem], str(REPO), 0, entry),
        "jaxpne plan (ground task cached)": (cli + [domain, problem], str(REPO), 0, None),
    }
    if baseline_src:
        out[f"jaxpne plan, checkout {baseline_src}"] = (cli + [domain, problem], baseline_src, 0, None)
    script = fast_downward_script()
    if script is not None:
        out["fast-downward --alias lama-first"] = ([sys.executable, str(script), "--alias", "lama-first",
                                                    domain, problem], str(REPO), 0, None)
    out["jaxpne plan --help"] = (cli + ["--help"], str(REPO), 0, None)
    out["jaxpne plan (missing file, exit 2)"] = (cli + [str(Path(tmp) / "missing.pddl"), problem], str(REPO), 2, None)
    return out


def run_rounds(b: int, rounds: int, baseline_src: str | None = None) -> dict:
    from jaxpne.problems.bearing import write_bearing_task

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory(prefix="jaxpne-process-") as tmp:
        domain, problem = (str(p) for p in write_bearing_task(b, tmp))
        commands = commands_for(domain, problem, tmp, baseline_src)
        walls = {name: [] for name in commands}
        cpus = {name: [] for name in commands}
        load_before = os.getloadavg()
        for r in range(rounds + 1):  # round 0: warm-up (bytecode, IK table, page cache), not counted
            for name, (argv, src, want, entry) in commands.items():
                if entry is not None:
                    entry.unlink(missing_ok=True)
                usage = resource.getrusage(resource.RUSAGE_CHILDREN)
                start = time.perf_counter()
                proc = subprocess.run(argv, cwd=tmp, env={**env, "PYTHONPATH": src}, capture_output=True)
                wall = time.perf_counter() - start
                after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the process and the children it waited for
                cpu = (after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime)
                if proc.returncode != want:
                    raise RuntimeError(f"{name}: exit {proc.returncode}: {proc.stderr.decode()[-400:]}")
                if r:
                    walls[name].append(wall)
                    cpus[name].append(cpu)
        load_after = os.getloadavg()
    return {"b": b, "rounds": rounds, "walls": walls, "cpus": cpus, "load_before": load_before, "load_after": load_after}


def print_table(out: dict) -> None:
    walls = out["walls"]
    fd_name = "fast-downward --alias lama-first"
    fd = statistics.median(walls[fd_name]) if fd_name in walls else None
    lb, la = out["load_before"], out["load_after"]
    print(f"\n### Whole process, bearing b = {out['b']} from PDDL files ({out['rounds']} alternating rounds; "
          f"load average before {lb[0]:.1f} / {lb[1]:.1f} / {lb[2]:.1f}, after {la[0]:.1f} / {la[1]:.1f} / {la[2]:.1f})\n")
    cpus = out["cpus"]
    fd_cpu = statistics.median(cpus[fd_name]) if fd_name in cpus else None
    print("| command | median wall (s) | quartiles (s) | min - max (s) | median / Fast Downward's | "
          "median CPU (s) | CPU / Fast Downward's |")
    print("|---|---|---|---|---|---|---|")
    for name, w in walls.items():
        med, cpu = statistics.median(w), statistics.median(cpus[name])
        q1, _, q3 = quartiles(w)
        ratio, cpu_ratio = (f"{med / fd:.2f}", f"{cpu / fd_cpu:.2f}") if fd else ("", "")
        print(f"| `{name}` | {med:.3f} | {q1:.3f} - {q3:.3f} | {min(w):.3f} - {max(w):.3f} | {ratio} | "
              f"{cpu:.3f} | {cpu_ratio} |")
    if fd:
        for name in ("jaxpne plan (ground task not cached)", "jaxpne plan (ground task cached)"):
            paired = [a / f for a, f in zip(walls[name], walls[fd_name])]
            print(f"\n{name}: median of the per-round ratios to Fast Downward {statistics.median(paired):.2f} "
                  f"(rounds: {', '.join(f'{x:.2f}' for x in paired)}; target <= 1)")


def problem_commands(domain: str, problem: str, mode: str, baseline_src: str | None, warm_dirs: dict):
    """name -> (argv, PYTHONPATH, cache folder or None = a new empty one per run) for ``--problems``."""
    from jaxpne.apps.eval.peers import fast_downward_script

    cli = [sys.executable, "-m", "jaxpne.cli", "plan", domain, problem, "--mode", mode, "--json"]
    out = {}
    for label, src in [("this checkout", str(REPO))] + ([("baseline", baseline_src)] if baseline_src else []):
        out[f"jaxpne, {label}, empty cache"] = (cli, src, None)
        out[f"jaxpne, {label}, warm cache"] = (cli, src, warm_dirs[src])
    script = fast_downward_script()
    if script is not None:
        out["fast-downward --alias lama-first"] = ([sys.executable, str(script), "--alias", "lama-first",
                                                    domain, problem], str(REPO), None)
    return out


def run_problem_rounds(pairs: list[tuple[str, str]], mode: str, rounds: int, baseline_src: str | None) -> list:
    """Alternating rounds over every problem and command; round 0 fills the warm caches (not counted)."""
    import json

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["JAXPNE_TASK_CACHE"] = "0"  # every run parses and grounds: a first run on new files
    with tempfile.TemporaryDirectory(prefix="jaxpne-problems-") as tmp:
        srcs = [str(REPO)] + ([baseline_src] if baseline_src else [])
        warm_dirs = {src: str(Path(tmp) / f"warm-{i}") for i, src in enumerate(srcs)}
        runs = []
        for domain, problem in pairs:
            commands = problem_commands(domain, problem, mode, baseline_src, warm_dirs)
            runs.append(dict(problem=problem, commands=commands, walls={n: [] for n in commands},
                             cpus={n: [] for n in commands}, result={}, loads=[]))
        for r in range(rounds + 1):
            for run in runs:
                run["loads"].append(os.getloadavg()[0])
                for name, (argv, src, cache) in run["commands"].items():
                    if r == 0 and cache is None:
                        continue  # the warm-up round only fills the warm folders
                    empty = tempfile.mkdtemp(dir=tmp) if cache is None else cache
                    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
                    start = time.perf_counter()
                    proc = subprocess.run(argv, cwd=tmp, capture_output=True, text=True,
                                          env={**env, "PYTHONPATH": src, "JAXPNE_CACHE_DIR": empty})
                    wall = time.perf_counter() - start
                    after = resource.getrusage(resource.RUSAGE_CHILDREN)
                    if proc.returncode != 0:
                        raise RuntimeError(f"{name} on {run['problem']}: exit {proc.returncode}: {proc.stderr[-400:]}")
                    if name.startswith("jaxpne"):
                        out = json.loads(proc.stdout)
                        run["result"][name] = (out["D"], out["L"], out["engine"])
                    if r:
                        run["walls"][name].append(wall)
                        run["cpus"][name].append((after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime))
    return runs


def print_problem_table(runs: list, mode: str, rounds: int) -> None:
    fd_name = "fast-downward --alias lama-first"
    print(f"\n### Whole process, `jaxpne plan D P --mode {mode} --json`, first run on new files "
          f"(median of {rounds} alternating rounds)\n")
    print("| problem | command | D, L, engine | median wall (s) | min - max (s) | median CPU (s) | "
          "/ this checkout's (wall) | / Fast Downward's (wall) |")
    print("|---|---|---|---|---|---|---|---|")
    for run in runs:
        walls, cpus = run["walls"], run["cpus"]
        fd = statistics.median(walls[fd_name]) if fd_name in walls else None
        problem = Path(run["problem"]).name
        for name, w in walls.items():
            med = statistics.median(w)
            mine = statistics.median(walls[name.replace("baseline", "this checkout")])
            d_l = ", ".join(str(x) for x in run["result"].get(name, ())) or "-"
            print(f"| {problem} | `{name}` | {d_l} | {med:.2f} | {min(w):.2f} - {max(w):.2f} | "
                  f"{statistics.median(cpus[name]):.2f} | {med / mine:.2f} | {f'{med / fd:.1f}' if fd else '-'} |")
        print(f"| {problem} | load average (1 min) at each round | | "
              f"{', '.join(f'{x:.1f}' for x in run['loads'])} | | | | |")


# In-process phases of what `jaxpne plan DOMAIN PROBLEM` runs (argv: domain, problem, cold | warm),
# printed as one JSON line of seconds per phase; works on older checkouts (no task cache: cold only).
PHASES_SNIPPET = """
import json, sys, time
marks = [time.perf_counter()]
def mark(name):
    marks.append(time.perf_counter()); out[name] = marks[-1] - marks[-2]
out = {}
import numpy; mark("import numpy")
from jaxpne.apps.cmd import main as cli
from jaxpne.planning.planner import PlanOutcome
from jaxpne.search import SearchConfig, run_search
from jaxpne.planning.kinematic_reduction import bearing_reduction, scene_covers
mark("CLI, planner, search and kinematics imports")
cli.arg_types.load_scene_checked(None); mark("scene file")
domain, problem, mode = sys.argv[1:4]
if mode == "warm":
    from jaxpne.pddl import task_cache
    task, hit = task_cache.cached_task(domain, problem, 2_000_000)
    assert hit, "no cached ground task"
    mark("ground task from the cache")
else:
    from jaxpne.pddl.grounding import ground
    from jaxpne.pddl.frontend import load_lifted
    mark("PDDL parser imports")
    lifted = load_lifted(domain, problem); mark("parse")
    task = ground(lifted); mark("grounding")
scene_covers(task, None); reduction, _ = bearing_reduction(task); mark("action reduction")
result = run_search(task, SearchConfig.for_mode("paper"), reduction=reduction,
                    engine="auto")
mark("search + plan validation")
PlanOutcome(task, result, reduction, None, True, None).human_report(); mark("report")
out["total in-process"] = marks[-1] - marks[0]
out["D, L"] = [result.D, result.L]
print(json.dumps(out))
"""


def run_phases(b: int, rounds: int, baseline_src: str | None = None) -> dict:
    """Median seconds per phase: this checkout cold (parse + ground) and warm (task cache), and the
    baseline checkout cold, in alternating rounds."""
    import json

    from jaxpne.problems.bearing import write_bearing_task

    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    runs = {"after, not cached": (str(REPO), "cold"), "after, cached": (str(REPO), "warm")}
    if baseline_src:
        runs = {"before": (baseline_src, "cold"), **runs}
    with tempfile.TemporaryDirectory(prefix="jaxpne-phases-") as tmp:
        domain, problem = (str(p) for p in write_bearing_task(b, tmp))
        subprocess.run([sys.executable, "-m", "jaxpne.cli", "plan", domain, problem, "--mode", "paper"], cwd=tmp,
                       env={**env, "PYTHONPATH": str(REPO)}, capture_output=True, check=True)  # fills the cache
        found = {name: [] for name in runs}
        for _ in range(rounds):
            for name, (src, mode) in runs.items():
                proc = subprocess.run([sys.executable, "-c", PHASES_SNIPPET, domain, problem, mode], cwd=tmp,
                                      env={**env, "PYTHONPATH": src}, capture_output=True, text=True, check=True)
                found[name].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    load = os.getloadavg()
    phases = [k for k in dict.fromkeys(k for rows in found.values() for row in rows for k in row)
              if k not in ("D, L", "total in-process")] + ["total in-process"]
    print(f"\n### In-process phases of `jaxpne plan`, bearing b = {b} (median of {rounds} alternating runs, "
          f"load average {load[0]:.1f})\n")
    print("| phase | " + " | ".join(runs) + " |")
    print("|---|" + "---|" * len(runs))
    for phase in phases:
        cells = [f"{statistics.median(r[phase] for r in found[n]):.3f}" if phase in found[n][0] else "-" for n in runs]
        print(f"| {phase} | " + " | ".join(cells) + " |")
    print("| D, L | " + " | ".join(str(found[n][0]["D, L"]) for n in runs) + " |")
    return found


# Per-node cost of both engines in one process (argv: domain or "bearing:B", problem, mode, nodes):
# the NumPy engine, `import jax`, then the JAX engine twice as `--engine auto` would run it (the first
# call traces and compiles, the second only searches); one JSON line of seconds.
ENGINES_SNIPPET = """
import json, sys, time
from jaxpne.search import SearchConfig, numpy_engine
domain, problem, mode, nodes = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
if domain.startswith("bearing:"):
    from jaxpne.problems.bearing import bearing_task
    task = bearing_task(int(domain.split(":")[1]))
else:
    from jaxpne.pddl.grounding import ground
    from jaxpne.pddl.frontend import load_lifted
    task = ground(load_lifted(domain, problem))
config = SearchConfig.for_mode(mode, max_nodes=nodes)
out = {}
def timed(name, run):
    cpu, wall = time.process_time(), time.perf_counter()
    result = run()
    out[name] = {"wall": time.perf_counter() - wall, "cpu": time.process_time() - cpu}
    return result
out["D"] = timed("numpy", lambda: numpy_engine.search(task, config)).D
timed("import jax", lambda: __import__("jax"))
from jaxpne.search.jax import host as jax_search
for call in ("JAX, first call", "JAX, second call"):
    (result,) = timed(call, lambda: jax_search.run_jax(task, [config], None, walk_from=0))
    out[call].update(search=result.search_time_s, compile=result.compile_time_s, D=result.D)
print(json.dumps(out))
"""


def engine_costs(pairs: list[tuple[str, str]], mode: str, nodes: int) -> None:
    for domain, problem in pairs:
        load = os.getloadavg()[0]
        proc = subprocess.run([sys.executable, "-c", ENGINES_SNIPPET, domain, problem, mode, str(nodes)],
                              capture_output=True, text=True, check=True, env={**os.environ, "PYTHONPATH": str(REPO)})
        print(f"{domain if domain.startswith('bearing:') else Path(problem).name} ({mode}, load before {load:.1f}, after {os.getloadavg()[0]:.1f}): "
              f"{proc.stdout.strip().splitlines()[-1]}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--b", type=int, default=8, help="bearings of the task (default 8)")
    parser.add_argument("--rounds", type=int, default=10, help="alternating rounds counted (default 10)")
    parser.add_argument("--baseline-src", default=None, help="also time `jaxpne plan` of this checkout")
    parser.add_argument("--phases", action="store_true",
                        help="time the phases inside the process instead (parse, grounding, AR, search...)")
    parser.add_argument("--problems", nargs="+", metavar="FILE", default=None,
                        help="DOMAIN PROBLEM pairs to time instead of the bearing task (see the docstring)")
    parser.add_argument("--mode", choices=("paper", "robust"), default="robust", help="with --problems (default robust)")
    parser.add_argument("--engine-costs", type=int, metavar="NODES", default=None,
                        help="with --problems (a DOMAIN of bearing:B builds bearing_task(B)): per-node cost "
                             "of both engines up to NODES nodes, one process each, instead of the CLI")
    args = parser.parse_args(argv)
    if args.engine_costs is not None and (args.engine_costs < 1 or not args.problems):
        parser.error("--engine-costs takes a positive node count and --problems")
    if args.problems:
        if len(args.problems) % 2:
            parser.error("--problems takes DOMAIN PROBLEM pairs")
        pairs = list(zip(args.problems[::2], args.problems[1::2]))
        for domain, problem in pairs:
            built = args.engine_costs and domain.startswith("bearing:")  # no files: the problem is ignored
            for path in () if built else (domain, problem):
                if not Path(path).is_file():
                    parser.error(f"--problems: no such file: {path}")
        if args.engine_costs:
            engine_costs(pairs, args.mode, args.engine_costs)
        else:
            print_problem_table(run_problem_rounds(pairs, args.mode, args.rounds, args.baseline_src), args.mode,
                                args.rounds)
    elif args.phases:
        run_phases(args.b, args.rounds, args.baseline_src)
    else:
        print_table(run_rounds(args.b, args.rounds, args.baseline_src))


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    main()

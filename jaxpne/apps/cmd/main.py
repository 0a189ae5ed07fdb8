"""The ``jaxpne`` command line. Each sub-command is a thin layer over a library function.

Exit codes (see :mod:`jaxpne.core.errors`): 0 ok, 2 bad input (file, bytes, number, path), 3 no plan
found, 4 invalid plan, 70 internal error (a bug), 130 interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading

from jaxpne.apps.cmd import arg_types, plan_cmd, stochastic_cmd
from jaxpne.apps.cmd.task_args import add_reading_arg, add_task_args, task_from_args
from jaxpne.problems.domains.readings import READINGS as FURTHER_READINGS
from jaxpne.search.presets import ENGINES
from jaxpne.core.errors import (EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_INVALID_PLAN, EXIT_OK,
                           InternalError, JaxpneError, PlanningInputError)
from jaxpne.core.inputs import check_output_dir, check_single_stdin
from jaxpne.search.jax.compile_cache import COMPILE_CACHE_ENV
from jaxpne.apps.cmd.localize_cmd import add_detections_arg
from jaxpne.apps.cmd.localize_cmd import add_parser as add_localize_parser
from jaxpne.apps.cmd.cell_cmd import add_parser as add_cell_parser


def cmd_bearings(args) -> int:
    from jaxpne.problems.bearing import reading_capacity_one, write_bearing_task
    from jaxpne.problems.domains.readings import write_reading

    check_output_dir(args.out, "--out")
    try:
        if args.reading in FURTHER_READINGS:  # planned without action reduction (docs/bearing-domain.md)
            domain, problem = write_reading(args.reading, args.num_bearings, args.out)
        else:
            domain, problem = write_bearing_task(args.num_bearings, args.out, reading_capacity_one(args.reading))
    except OSError as err:
        raise PlanningInputError(f"--out: cannot write: {err.strerror}", str(args.out)) from None
    print(f"wrote {domain}\nwrote {problem}")
    return EXIT_OK


def cmd_export(args) -> int:
    """The task a planner gets (AR-reduced, with the level's place conditions) as grounded PDDL, for peers."""
    from jaxpne.pddl.ground_writer import write_grounded_pddl
    from jaxpne.planning.kinematic_reduction import reduced_task, scene_covers

    check_output_dir(args.out, "--out")
    task = task_from_args(args, arg_types.load_scene_checked(args.scene))  # --bearings within the scene's tables
    keep = None
    if not args.no_ar and (args.bearings is not None or scene_covers(task, args.scene)):
        task, reduction = reduced_task(task, args.bearings, args.scene, args.ar)
        keep = reduction.feasible_actions
    domain, problem = write_grounded_pddl(task, args.out, keep=keep)
    kept = int(keep.sum()) if keep is not None else task.num_actions
    print(f"wrote {domain}\nwrote {problem}\n{kept} of {task.num_actions} ground actions"
          + (f" (AR level {args.ar})" if keep is not None else " (no AR)"))
    return EXIT_OK


def cmd_generate(args) -> int:
    from jaxpne.problems.generators import parse_sizes, write_problem

    domain, problem = write_problem(args.domain, args.out, seed=args.seed, **parse_sizes(args.size))
    print(f"wrote {domain}\nwrote {problem}")
    return EXIT_OK


def cmd_ground(args) -> int:
    from jaxpne.core.stats import task_summary

    summary = task_summary(task_from_args(args), args.branching_states)
    if args.json:
        import json

        print(json.dumps(summary, indent=2))
        return EXIT_OK
    print(f"task {summary['task']}: {summary['atoms']} atoms ({summary['words']} words of 32 bits), "
          f"{summary['ground_actions']} ground actions of {summary['action_schemas']} schemas, "
          f"{summary['goal_atoms']} goal atoms")
    print(f"applicable in the initial state: {summary['applicable_initially']}; largest branching seen: "
          f"{summary['largest_branching']} (over the first {summary['states_explored_for_branching']} "
          "states of a breadth-first exploration)")
    if summary["goal_true_initially"]:
        print("note: the goal already holds in the initial state (the plan is empty)")
    return EXIT_OK


def cmd_validate(args) -> int:
    from jaxpne.core.plans import read_plan
    from jaxpne.core.validate import validate_plan

    check_single_stdin((args.domain, args.problem, args.plan), ("DOMAIN", "PROBLEM", "PLAN"))
    args.bearings = None
    task = task_from_args(args)
    result = validate_plan(task, read_plan(task, args.plan))
    print(("valid: " if result.ok else "INVALID: ") + result.message)
    return EXIT_OK if result.ok else EXIT_INVALID_PLAN


def cmd_ik(args) -> int:
    from kinematics.ik.feasibility_report import print_feasibility

    scene = arg_types.load_scene_checked(args.scene)
    arg_types.check_bearings(args.bearings, scene)
    return print_feasibility(num_bearings=args.bearings, scene_file=args.scene, use_cache=not args.no_cache)


def cmd_table(args) -> int:
    from jaxpne.apps.eval.table1 import main as table_main

    scene = arg_types.load_scene_checked(None)
    for b in args.bearings:
        arg_types.check_bearings(b, scene)
    check_output_dir(args.out, "--out")
    return table_main(args)


def cmd_replay(args) -> int:
    from jaxpne.apps.cmd.replay_cmd import replay_main

    return replay_main(args)


def cmd_sweep(args) -> int:
    from jaxpne.apps.sweep import load_grid, run_sweep

    grid = load_grid(args.grid)
    try:
        outcome = run_sweep(grid, args.out, cluster=args.cluster, workers=args.workers, planners=args.planners,
                            sets=args.sets, progress=not args.no_progress, redo=tuple(args.redo))
    except KeyboardInterrupt:
        print(f"jaxpne: interrupted; the finished rows are in {args.out}, run the same command to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"{args.out}: {len(outcome.ran)} run(s) done now, {outcome.skipped} already there, "
          f"{outcome.total} cell(s) in the grid")
    return EXIT_OK


def cmd_motion(args) -> int:
    from jaxpne.apps.cmd.motion_cmd import motion_main

    return motion_main(args)


def build_parser() -> argparse.ArgumentParser:
    from jaxpne import __version__

    parser = argparse.ArgumentParser(prog="jaxpne", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"jaxpne {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("bearings", help="write the bearing-inspection domain and problem for B bearings")
    p.add_argument("num_bearings", type=arg_types.pddl_bearings, metavar="B")
    p.add_argument("--out", default=".", help="output folder (default: current folder)")
    add_reading_arg(p, further=tuple(r for r in FURTHER_READINGS if r != "default"))
    p.set_defaults(func=cmd_bearings)

    p = sub.add_parser("export", help="write the task a planner gets (AR-reduced, the collision level's "
                                      "conditions as negative preconditions) as grounded PDDL for other planners")
    add_task_args(p)
    p.add_argument("--out", required=True, help="folder for domain.pddl and problem.pddl")
    p.add_argument("--scene", default=None)
    p.add_argument("--no-ar", action="store_true", help="no action reduction (every ground action)")
    stochastic_cmd.add_ar_arg(p)
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("generate", help="write a seeded instance of a classic STRIPS domain (jaxpne.problems.generators)")
    p.add_argument("domain", help="blocksworld, gripper, logistics, miconic or visitall")
    p.add_argument("--out", default=".", help="output folder (default: current folder)")
    p.add_argument("--size", action="append", default=[], metavar="NAME=N",
                   help="a size parameter, repeatable (e.g. --size balls=6); unnamed sizes keep their defaults")
    p.add_argument("--seed", type=arg_types.seed, default=0, help="random seed of the instance (default 0)")
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("ground", help="ground a task and print its size")
    add_task_args(p, arg_types.pddl_bearings)
    p.add_argument("--json", action="store_true")
    p.add_argument("--branching-states", type=arg_types.branching_states, default=2000,
                   help="states explored breadth-first to find the largest branching (default 2000)")
    p.set_defaults(func=cmd_ground)

    p = sub.add_parser("validate", help="replay a plan (IPC or JSON) and report the first failure")
    p.add_argument("domain")
    p.add_argument("problem")
    p.add_argument("plan", help="IPC plan file or jaxpne plan --json output ('-': standard input)")
    p.add_argument("--max-ground-actions", type=arg_types.ground_actions, default=2_000_000, metavar="N")
    p.set_defaults(func=cmd_validate)

    plan_cmd.add_parser(sub)

    p = sub.add_parser("ik", help="batched IK feasibility of all global actions of the bearing cell")
    p.add_argument("--bearings", type=arg_types.bearings, default=9, metavar="B")
    p.add_argument("--scene", default=None)
    p.add_argument("--no-cache", action="store_true", help="solve again even if cached")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("table", help="reproduce the paper's Table I (on the paper's reading of the bearing task, "
                                     "--reading paper: any number of bearings on the inspection table)")
    p.add_argument("--bearings", type=arg_types.bearings, nargs="*", default=list(range(1, 10)))
    p.add_argument("--out", default="docs", help="folder for CSV, markdown and plots (default docs)")
    p.add_argument("--engine", choices=ENGINES, default="jax")
    p.set_defaults(func=cmd_table)

    p = sub.add_parser("replay", help="play a plan back in Meshcat (HTML file or live viewer)")
    p.add_argument("plan", help="jaxpne plan --json output, or an IPC plan file (with --bearings); '-': stdin")
    p.add_argument("--bearings", type=arg_types.bearings, default=None, metavar="B")
    p.add_argument("--html", default=None, help="write a self-contained HTML file")
    p.add_argument("--live", action="store_true", help="serve the live viewer until Ctrl-C")
    p.add_argument("--scene", default=None)
    p.add_argument("--fps", type=arg_types.fps, default=30, help=f"frames per second, 1 to {arg_types.MAX_FPS}")
    p.add_argument("--traj", default=None, help="jaxpne motion output: the arms follow the planned paths")
    add_detections_arg(p)
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("sweep", help="run a grid of problems x settings x planners into a rows CSV (resumable)")
    p.add_argument("grid", help="grid file (TOML or YAML, docs/sweep.md)")
    p.add_argument("--out", required=True, help="rows CSV; finished rows in it are not run again")
    p.add_argument("--cluster", default=None, metavar="ADDRESS", help="Dask scheduler address (default: local)")
    p.add_argument("--workers", type=arg_types.integer(1, 4096, "a number of worker processes"), default=None,
                   help="local processes (default: the number of cores)")
    p.add_argument("--planners", nargs="+", default=None, help="run only these planners of the grid")
    p.add_argument("--sets", nargs="+", default=None, help="run only these problem sets of the grid")
    p.add_argument("--redo", nargs="+", default=[], metavar="STATUS",
                   choices=("timeout", "error", "no_plan", "invalid_plan", "solved"),
                   help="run again the cells whose last row has one of these statuses (e.g. timeout)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("motion", help="collision-free timed joint trajectories for every step of a plan")
    p.add_argument("plan", help="jaxpne plan --json output, or an IPC plan file (with --bearings); '-': stdin")
    p.add_argument("--bearings", type=arg_types.bearings, default=None, metavar="B")
    p.add_argument("--scene", default=None)
    p.add_argument("--out", default=None, help="write the trajectories here (JSON, docs/motion.md)")
    p.add_argument("--seed", type=arg_types.seed, default=0, help="OMPL seed (default 0)")
    p.add_argument("--planner", choices=("rrtconnect", "rrt", "rrt-goal", "bitrrt", "prm"), default="rrtconnect")
    p.add_argument("--resolution-deg", type=arg_types.real(0.05, 5.0), default=0.5,
                   help="largest joint change between checked configurations, 0.05 to 5 (default 0.5)")
    add_detections_arg(p)
    p.set_defaults(func=cmd_motion)

    add_localize_parser(sub)
    add_cell_parser(sub)

    stochastic_cmd.add_parsers(sub, add_task_args, task_from_args)  # execute, tree
    for name, p in sub.choices.items():
        if name not in WRITE_ONLY_COMMANDS and "--no-cache" not in p._option_string_actions:
            p.add_argument("--no-cache", action="store_true",
                           help="read and write no cache (ground tasks, IK, parser tables, compiled searches)")
        if name not in WRITE_ONLY_COMMANDS:
            p.add_argument("--compile-cache", action="store_true",
                           help="keep compiled JAX searches in the cache folder and load them in later runs "
                                "(off by default: they are compiled code, XLA executables, where the other "
                                "caches hold data; same as JAXPNE_COMPILE_CACHE=1)")
    return parser


WRITE_ONLY_COMMANDS = ("bearings", "generate")  # they read no input that a cache could keep


@contextlib.contextmanager
def _env_for_command(settings: dict[str, bool]):
    """``--no-cache`` (``JAXPNE_NO_CACHE=1``) and ``--compile-cache`` (``JAXPNE_COMPILE_CACHE=1``):
    the variable set for this command (the child processes of a sweep and the kinematics side read
    them too), restored afterwards."""
    previous = {name: os.environ.get(name) for name, on in settings.items() if on}
    for name in previous:
        os.environ[name] = "1"
    try:
        yield
    finally:
        for name, value in previous.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _raise_system_exit(signum, frame):
    raise SystemExit(128 + signum)


@contextlib.contextmanager
def _sigterm_unwinds():
    """SIGTERM raises ``SystemExit``, so ``finally`` blocks run (temporary folders, server children)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_system_exit)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:  # argparse: --help (0) or a bad argument (2, message printed)
        return e.code if isinstance(e.code, int) else EXIT_BAD_INPUT
    try:
        code = _dispatch(args)
    except SystemExit as e:  # SIGTERM (_sigterm_unwinds), after the finally blocks ran
        _exit_now_if_work_abandoned(e.code)
        raise
    _exit_now_if_work_abandoned(code)
    return code


def _exit_now_if_work_abandoned(code) -> None:
    """A signal stopped the wait for a JAX compile or search that cannot be stopped
    (``jaxpne.search.jax.host.interruptible``): end the process now, since the interpreter's shutdown
    would abort inside that thread. Nothing to do when JAX never ran."""
    host = sys.modules.get("jaxpne.search.jax.host")
    if host is not None and host.abandoned_work():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code if isinstance(code, int) else EXIT_INTERRUPTED)


def _dispatch(args) -> int:
    with _sigterm_unwinds(), _env_for_command({"JAXPNE_NO_CACHE": getattr(args, "no_cache", False),
                                                 COMPILE_CACHE_ENV: getattr(args, "compile_cache", False)}):
        try:
            return args.func(args)
        except JaxpneError as e:
            print(f"jaxpne: error: {e}", file=sys.stderr)
            return e.exit_code
        except KeyboardInterrupt:
            print("jaxpne: interrupted", file=sys.stderr)
            return EXIT_INTERRUPTED
        except MemoryError:
            print("jaxpne: error: out of memory; try a smaller --max-nodes or a smaller task", file=sys.stderr)
            return EXIT_BAD_INPUT
        except Exception as e:  # noqa: BLE001 - anything else is a bug: say so, no traceback unless asked
            err = InternalError(f"{type(e).__name__}: {e}")
            print(f"jaxpne: error: {err}", file=sys.stderr)
            if os.environ.get("JAXPNE_TRACEBACK"):
                import traceback

                traceback.print_exc()
            else:
                print("jaxpne: (set JAXPNE_TRACEBACK=1 to print where it happened)", file=sys.stderr)
            return err.exit_code


if __name__ == "__main__":
    sys.exit(main())
